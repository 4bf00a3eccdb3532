"""The fixed plot layout: every label, tick label and title lies inside its figure, and the
ticks drawn by ``draw_ticks`` look like matplotlib's.

Oracles: matplotlib's own bounding box of what it drew (``Figure.get_tightbbox``, what
``tight_layout`` fits into the figure), and matplotlib's own ticks on the same figure."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib import ticker
from matplotlib.backends.backend_agg import FigureCanvasAgg

from sea_hinf.outputs.plot_layout import draw_ticks, place_axes
from sea_hinf.outputs.plots import GRID_ALPHA, new_figure

LONG_TITLE = "rotary-harmonic-drive: admittance F_ext -> link velocity (H-infinity NOT passive)"

FIGURES = [  # (rows, cols, figsize, y range, y label, title, suptitle, log y)
    (1, 1, (6.4, 4.0), (0.0, 0.35), "link position (mm)", "short", None, False),
    (1, 1, (6.4, 4.0), (-2.5e-4, 1e-3), "error (mm)\nsecond line", LONG_TITLE, None, False),
    (2, 1, (6.4, 5.4), (1e-7, 1.0), "largest singular value", "two rows", None, True),
    (2, 2, (10.0, 5.4), (-22.0, 22.0), "motor force u (N)", "zoom", "a suptitle", False),
    (1, 2, (8.4, 3.8), (0.0, 0.0025), "link position q (mm)", "panel", "wide suptitle", False),
]


@pytest.mark.parametrize(
    ("rows", "cols", "size", "span", "ylabel", "title", "suptitle", "log"), FIGURES
)
def test_every_text_lies_inside_the_figure(rows, cols, size, span, ylabel, title, suptitle, log):
    fig, axes = new_figure(rows, cols, figsize=size, sharex="col", squeeze=False)
    x = np.linspace(0.0, 300.0, 50)
    for ax in axes.flat:
        ax.plot(x, np.linspace(*span, 50) if not log else np.geomspace(*span, 50))
        if log:
            ax.set_yscale("log")
        ax.set_ylabel(ylabel)
    for ax in axes[-1]:
        ax.set_xlabel("time (ms)")
    axes[0][0].set_title(title, fontsize=10)  # as the plots set it
    if suptitle:
        fig.suptitle(suptitle)
    canvas = FigureCanvasAgg(fig)
    place_axes(fig, canvas.get_renderer())
    canvas.draw()
    # matplotlib's own box around everything drawn (what tight_layout fits), in inches
    drawn = fig.get_tightbbox(canvas.get_renderer())
    width, height = fig.get_size_inches()
    slack = 1.0 / fig.dpi  # a pixel
    assert drawn.x0 >= -slack and drawn.y0 >= -slack
    assert drawn.x1 <= width + slack and drawn.y1 <= height + slack


def _symlog(ax):
    ax.set_yscale("symlog", linthresh=1e-3)


def _narrow_log(ax):  # minor ticks with labels: 3 to 30 is one decade
    ax.set_yscale("log")
    for which in ("major", "minor"):
        getattr(ax.yaxis, f"set_{which}_formatter")(ticker.LogFormatter(labelOnlyBase=False))


def _wide_log(ax):  # decade labels, no minor ticks, as plots.py sets them
    ax.set_xscale("log")
    ax.xaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    ax.xaxis.set_minor_locator(ticker.NullLocator())


TICKED = [  # (rows, x values, y values, axis setup): what the plots' axes look like
    (1, np.linspace(0.0, 300.0, 40), np.linspace(-0.2, 0.35, 40), None),
    (2, np.linspace(0.0, 20.0, 40), np.linspace(-7.0, 22.0, 40), None),  # shared x, hidden labels
    (1, np.geomspace(10.0, 1e4, 40), np.geomspace(3e3, 2e7, 40), _wide_log),
    (1, np.linspace(0.0, 1.0, 40), np.linspace(3.0, 30.0, 40), _narrow_log),
    (1, np.geomspace(10.0, 1e4, 40), np.linspace(-0.01, 5.0, 40), _symlog),
    (1, np.linspace(0.0, 1.0, 40), np.linspace(1000.0, 1000.002, 40), None),  # y offset text
    (1, np.linspace(1000.0, 1000.002, 40), np.linspace(0.0, 1.0, 40), None),  # x offset: mpl's
]


def _render(rows, x, y, setup, mine):
    fig, axes = new_figure(rows, 1, figsize=(4.0, 2.0 + rows), sharex=True, squeeze=False)
    for ax in axes[:, 0]:
        ax.plot(x, y)
        if setup:
            setup(ax)
        ax.set_ylabel("y label")
        if not mine:
            ax.grid(True, alpha=GRID_ALPHA)
    axes[-1][0].set_xlabel("x label")
    canvas = FigureCanvasAgg(fig)
    place_axes(fig, canvas.get_renderer())
    if mine:
        draw_ticks(fig, canvas.get_renderer(), GRID_ALPHA)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba()).copy()


@pytest.mark.parametrize(("rows", "x", "y", "setup"), TICKED)
def test_drawn_ticks_look_like_matplotlibs(rows, x, y, setup):
    """Oracle: the same figure with matplotlib's own ticks, tick labels, grid and axis labels."""
    ours, theirs = (_render(rows, x, y, setup, mine) for mine in (True, False))
    differing = np.any(ours != theirs, axis=-1)
    assert differing.mean() < 1e-4, f"{differing.sum()} pixels differ"


def test_matplotlib_makes_no_ticks_of_its_own():
    """What ``draw_ticks`` saves: matplotlib's Tick objects (7 to 11 per axis without it).

    A ``Tick`` per axis and size is left from the axes' creation (``Axes.clear`` sets the
    grid on its lazily made first tick)."""
    fig, axes = new_figure(2, 1, figsize=(4.0, 4.0), sharex=True, squeeze=False)
    for ax in axes[:, 0]:
        ax.plot(np.linspace(0.0, 300.0, 40), np.linspace(-0.2, 0.35, 40))
    canvas = FigureCanvasAgg(fig)
    place_axes(fig, canvas.get_renderer())
    draw_ticks(fig, canvas.get_renderer(), GRID_ALPHA)
    canvas.draw()
    for ax in axes[:, 0]:
        for axis in (ax.xaxis, ax.yaxis):
            assert len(axis.majorTicks) <= 1 and len(axis.minorTicks) <= 1
