"""Margins of the plots, set from the text around their axes without drawing the ticks.

Why not matplotlib's ``tight_layout``: it lays out every tick and measures every text to
find the margins, then ``savefig`` does it all again; that was a third of the plotting time
of ``seahinf synth`` (benchmarks/process_bench.py). Here a margin is the lines of its labels
and titles plus the widest tick label counted in characters; only the titles, which may be
wider than their axes, are measured. Called by :mod:`sea_hinf.outputs.plots` (which alone
imports matplotlib) on figures made of one grid of axes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.axis import Axis
    from matplotlib.backend_bases import RendererBase
    from matplotlib.figure import Figure

MARGIN = 0.08
"""Inches of white space at each edge of the figure and between texts."""
LINE_HEIGHT = 0.19
"""Inches per line of 10-point text (labels, titles)."""
CHAR_WIDTH = 0.088
"""Inches per character of a 10-point tick label (a DejaVu Sans digit is 0.64 em): raise it
if a font with wider digits is configured."""
TICK_SPACE = 0.12
"""Inches taken by a tick mark and its label's padding."""


def place_axes(fig: Figure, renderer: RendererBase, legend_width: float = 0.0) -> None:
    """Set ``fig``'s subplot margins and gaps so that every label and title fits.

    ``legend_width`` (inches) is kept free right of the axes for legends placed outside
    them. Twice, because the ticks (hence the tick labels' widths) depend on the axes'
    sizes.
    """
    for _ in range(2):
        _place_once(fig, renderer, legend_width)


def _place_once(fig: Figure, renderer: RendererBase, legend_width: float) -> None:
    grid = fig.axes[0].get_subplotspec().get_gridspec()
    rows, cols = grid.get_geometry()
    cells = {}
    for ax in fig.axes:
        spec = ax.get_subplotspec()
        cells[spec.rowspan.start, spec.colspan.start] = ax
    width, height = fig.get_size_inches()
    column = {c: [ax for (_, k), ax in cells.items() if k == c] for c in range(cols)}
    left = MARGIN + max(_side(ax) for ax in column[0])
    gap = 2 * MARGIN + max((_side(ax) for (_, c), ax in cells.items() if c), default=0.0)
    overhang = max(_tick_label_width(ax.xaxis) for ax in column[cols - 1])
    right = MARGIN + max(legend_width, overhang / 2)  # the last x label is centred on the edge
    top = MARGIN + max(_head(ax) for (r, _), ax in cells.items() if r == 0)
    if fig.get_suptitle():
        top += (0.5 + len(fig.get_suptitle().splitlines())) * LINE_HEIGHT  # a wrapped one too
    bottom = MARGIN + max(_foot(ax) for (r, _), ax in cells.items() if r == rows - 1)
    inner = [_foot(ax) + _head(cells[r + 1, c]) for (r, c), ax in cells.items() if r < rows - 1]
    vgap = MARGIN + max(inner, default=0.0)
    # A title wider than its axes is centred on them: keep the first and last columns'
    # titles inside the figure. Widening a margin by d moves the column's centre by
    # d (1 - 1/(2 cols)); twice, as widening one side can push the other title out.
    titles = {c: _title_width(cells[0, c], renderer) for c in {0, cols - 1} if (0, c) in cells}
    shift = 1.0 - 0.5 / cols
    for _ in range(2):
        box_w = (width - left - right - gap * (cols - 1)) / cols
        first, last = left + box_w / 2, width - right - box_w / 2  # the columns' centres
        left += max(0.0, MARGIN + titles.get(0, 0.0) / 2 - first) / shift
        right += max(0.0, last + titles.get(cols - 1, 0.0) / 2 + MARGIN - width) / shift
    box_w = (width - left - right - gap * (cols - 1)) / cols
    box_h = (height - top - bottom - vgap * (rows - 1)) / rows
    fig.subplots_adjust(
        left=left / width,
        right=1 - right / width,
        bottom=bottom / height,
        top=1 - top / height,
        wspace=gap / box_w,
        hspace=vgap / box_h,
    )


def _side(ax: Axes) -> float:
    """Inches left of ``ax``: its y tick labels and y label."""
    label = ax.get_ylabel()
    lines = label.count("\n") + 1 if label else 0
    return TICK_SPACE + _tick_label_width(ax.yaxis) + lines * LINE_HEIGHT


def _head(ax: Axes) -> float:
    """Inches above ``ax``: its title and the y axis's offset text (e.g. 1e-3)."""
    title = ax.get_title()
    lines = title.count("\n") + 1 if title else 0
    return (lines + bool(ax.yaxis.get_major_formatter().get_offset())) * LINE_HEIGHT


def _foot(ax: Axes) -> float:
    """Inches below ``ax``: its x tick labels (hidden above a shared axis) and x label."""
    shown = ax.xaxis.get_tick_params().get("labelbottom", True)
    return TICK_SPACE + LINE_HEIGHT * (shown + bool(ax.get_xlabel()))


def _title_width(ax: Axes, renderer: RendererBase) -> float:
    """Width of ``ax``'s title, inches (0 without one)."""
    if not ax.get_title():
        return 0.0
    return ax.title.get_window_extent(renderer).width / ax.figure.dpi


def _tick_label_width(axis: Axis) -> float:
    """Width of ``axis``'s widest major tick label, inches, from its locator and formatter."""
    low, high = sorted(axis.get_view_interval())
    ticks = [t for t in axis.get_major_locator()() if low <= t <= high]
    labels = axis.get_major_formatter().format_ticks(ticks) if ticks else []
    return CHAR_WIDTH * max((len(label) for label in labels), default=1)
