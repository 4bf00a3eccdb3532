"""The fixed plot layout: every label, tick label and title lies inside its figure.

Oracle: matplotlib's own bounding box of what it drew (``Figure.get_tightbbox``, what
``tight_layout`` fits into the figure)."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from sea_hinf.outputs.plot_layout import place_axes
from sea_hinf.outputs.plots import _subplots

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
    fig, axes = _subplots(rows, cols, figsize=size, sharex="col", squeeze=False)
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
