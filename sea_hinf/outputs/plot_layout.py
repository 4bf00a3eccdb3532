"""The layout of the plots: margins set from the text around the axes, and the ticks.

Why not matplotlib's ``tight_layout``: it lays out every tick and measures every text to
find the margins, then ``savefig`` does it all again; that was a third of the plotting time
of ``seahinf synth`` (benchmarks/process_bench.py). Here a margin is the lines of its labels
and titles plus the widest tick label counted in characters; only the titles, which may be
wider than their axes, are measured. Then :func:`draw_ticks` draws every axis's ticks, tick
labels and grid as a few artists, where matplotlib would place them. Called by
:mod:`sea_hinf.outputs.plots` (with it and :mod:`~sea_hinf.outputs.text_cache`, the only
importers of matplotlib) on figures made of one grid of axes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import matplotlib as mpl
import numpy as np
from matplotlib import lines, ticker
from matplotlib.collections import LineCollection
from matplotlib.text import Text

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.axis import Axis
    from matplotlib.backend_bases import RendererBase
    from matplotlib.figure import Figure
    from matplotlib.transforms import Bbox

MARGIN = 0.08
"""Inches of white space at each edge of the figure and between texts."""
LINE_HEIGHT = 0.19
"""Inches per line of 10-point text (labels, titles)."""
CHAR_WIDTH = 0.088
"""Inches per character of a 10-point tick label (a DejaVu Sans digit is 0.64 em): raise it
if a font with wider digits is configured."""
TICK_SPACE = 0.12
"""Inches taken by a tick mark and its label's padding."""
OUTSIDE = {"out": 1.0, "inout": 0.5, "in": 0.0}
"""Share of a tick mark's length outside its axes, per ``xtick.direction`` (matplotlib's)."""
MARKS = {  # the tick mark markers of matplotlib's XTick and YTick, per direction
    "x": {"out": lines.TICKDOWN, "in": lines.TICKUP, "inout": "|"},
    "y": {"out": lines.TICKLEFT, "in": lines.TICKRIGHT, "inout": "_"},
}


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


def draw_ticks(fig: Figure, renderer: RendererBase, grid_alpha: float) -> None:
    """Draw the ticks, tick labels and major grid of ``fig``'s axes as a few artists.

    In place of matplotlib's ticks, which are switched off (``NullLocator``): an axis gets
    a line of tick marks per size (major, minor), a collection of grid lines and a text per
    label, at matplotlib's locations, with its labels, rcParams and transforms, and its axis
    label goes where matplotlib puts it (``labelpad`` beyond the tick labels). Why:
    matplotlib makes a ``Tick`` (three lines, two texts) for every location, also those
    outside the view, and measures every tick label twice per draw; that was half of the
    plotting time of ``seahinf synth`` (benchmarks/process_bench.py). Call it after
    :func:`place_axes`, as the ticks depend on the axes' final sizes and limits. An x axis
    whose labels need an offset (e.g. ``1e3``, which matplotlib puts below its tick labels)
    keeps matplotlib's ticks; every axis gets the grid, alpha ``grid_alpha``.
    """
    located = [(axis, _locate(axis)) for ax in fig.axes for axis in (ax.xaxis, ax.yaxis)]
    for axis, ticks in located:
        _draw_grid(axis, ticks["major"][0], grid_alpha)
    mine = [(a, ticks) for a, ticks in located if a.axis_name == "y" or not _offset(a)]
    for axis, _ in mine:  # all located first: shared axes share their locators
        axis.set_major_locator(ticker.NullLocator())
        axis.set_minor_locator(ticker.NullLocator())
    for axis, ticks in mine:
        texts = [text for which in ticks for text in _draw_marks(axis, which, *ticks[which])]
        _place_label(axis, [text.get_window_extent(renderer) for text in texts], ticks)


def _locate(axis: Axis) -> dict[str, tuple[np.ndarray, list[str]]]:
    """The locations inside the view and the labels of ``axis``'s major and minor ticks.

    As matplotlib does: every location is formatted (a formatter may look at them all),
    then those outside the view limits (to 1e-10 of the span, on the axis's scale) dropped.
    """
    scale = axis.get_transform()
    low, high = sorted(scale.transform(axis.get_view_interval()))
    slack = 1e-10 * (high - low)
    ticks = {}
    for which, locations, formatter in (
        ("major", axis.get_majorticklocs(), axis.get_major_formatter()),
        ("minor", axis.get_minorticklocs(), axis.get_minor_formatter()),
    ):
        locations = np.asarray(locations, dtype=float)
        labels = formatter.format_ticks(locations)
        with np.errstate(invalid="ignore", divide="ignore"):
            at = scale.transform(locations)
        shown = (at >= low - slack) & (at <= high + slack)
        ticks[which] = (locations[shown], [t for t, s in zip(labels, shown, strict=True) if s])
    return ticks


def _offset(axis: Axis) -> str:
    """The offset or scale text of ``axis``'s labels (e.g. ``1e3``); '' without one."""
    return axis.get_major_formatter().get_offset()


def _rc(axis: Axis, which: str, key: str) -> object:
    """The rcParam ``xtick.<which>.<key>`` of ``axis`` (``ytick`` for a y axis)."""
    return mpl.rcParams[f"{axis.axis_name}tick.{which}.{key}"]


def _draw_marks(axis: Axis, which: str, locations: np.ndarray, labels: list[str]) -> list[Text]:
    """Draw the tick marks and labels of one size of ``axis``; return the labels drawn.

    Tick marks (pointing out, ``xtick.direction``'s default) and labels lie outside the
    axes: they are the figure's artists, so that a legend placed at its ``best`` location
    does not weigh them (it did not weigh matplotlib's ticks either).
    """
    ax, fig, name = axis.axes, axis.get_figure(), axis.axis_name
    side = "bottom" if name == "x" else "left"
    shown = axis.get_tick_params(which)
    direction = mpl.rcParams[f"{name}tick.direction"]
    size = _rc(axis, which, "size")
    color = mpl.rcParams[f"{name}tick.color"]
    if shown.get(side, True) and len(locations):
        at = (locations, np.zeros(len(locations)))
        mark = lines.Line2D(
            *(at if name == "x" else at[::-1]),
            transform=getattr(ax, f"get_{name}axis_transform")("tick1"),
            linestyle="none",
            marker=MARKS[name][direction],
            markersize=size,
            markeredgewidth=_rc(axis, which, "width"),
            color=color,
            markeredgecolor=color,
            zorder=axis.get_zorder(),
        )
        fig.add_artist(mark)
    if not shown.get(f"label{side}", True):
        return []
    pad = _rc(axis, which, "pad") + size * OUTSIDE[direction]
    transform, va, ha = getattr(ax, f"get_{name}axis_text1_transform")(pad)
    label_color = mpl.rcParams[f"{name}tick.labelcolor"]
    texts = []
    for location, label in zip(locations, labels, strict=True):
        text = Text(
            *((location, 0.0) if name == "x" else (0.0, location)),
            label,
            transform=transform,
            verticalalignment=va,
            horizontalalignment=ha,
            fontsize=mpl.rcParams[f"{name}tick.labelsize"],
            color=color if label_color == "inherit" else label_color,
        )
        fig.add_artist(text)
        texts.append(text)
    return texts


def _place_label(
    axis: Axis, boxes: list[Bbox], ticks: dict[str, tuple[np.ndarray, list[str]]]
) -> None:
    """Put ``axis``'s label ``labelpad`` beyond its tick labels ``boxes`` and marks, as
    matplotlib does (``XAxis._update_label_position``); ``ticks`` from :func:`_locate`."""
    ax, dpi = axis.axes, axis.get_figure().dpi
    direction = mpl.rcParams[f"{axis.axis_name}tick.direction"]
    drawn = bool(len(ticks["major"][0]))  # matplotlib counts the marks only when drawn
    marks = _rc(axis, "major", "size") * OUTSIDE[direction] * dpi / 72 * drawn
    pad = axis.labelpad * dpi / 72
    x, y = axis.label.get_position()
    if axis.axis_name == "x":
        y = min([ax.bbox.y0 - marks, *(box.y0 for box in boxes)]) - pad
    else:
        x = min([ax.bbox.x0 - marks, *(box.x0 for box in boxes)]) - pad
    axis.set_label_coords(x, y, transform=axis.label.get_transform())


def _draw_grid(axis: Axis, locations: np.ndarray, alpha: float) -> None:
    """Draw ``axis``'s grid lines at its major ``locations``, under the curves."""
    ax = axis.axes
    ends = np.zeros((len(locations), 2, 2))
    along, across = (0, 1) if axis.axis_name == "x" else (1, 0)
    ends[:, :, along] = locations[:, None]
    ends[:, 1, across] = 1.0
    grid = LineCollection(
        ends,
        transform=getattr(ax, f"get_{axis.axis_name}axis_transform")("grid"),
        colors=mpl.rcParams["grid.color"],
        linewidths=mpl.rcParams["grid.linewidth"],
        linestyles=mpl.rcParams["grid.linestyle"],
        alpha=alpha,
        zorder=axis.get_zorder(),
    )
    ax.add_collection(grid, autolim=False)
