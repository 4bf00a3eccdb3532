"""PNG plots; with :mod:`~sea_hinf.outputs.plot_layout` and :mod:`~sea_hinf.outputs.text_cache`,
the only importers of matplotlib.

Colours and line styles are fixed per role (desired model, H-infinity, baseline) so the
same curve looks the same in every command's output.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
from matplotlib import ticker
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from sea_hinf.outputs.plot_layout import draw_ticks, place_axes
from sea_hinf.outputs.png import write_png
from sea_hinf.outputs.text_cache import CachingCanvas

STYLES = {
    "desired": {"color": "black", "linestyle": "--", "linewidth": 1.6},
    "hinf": {"color": "tab:blue", "linestyle": "-", "linewidth": 1.8},
    "baseline": {"color": "tab:orange", "linestyle": "-", "linewidth": 1.5},
    "limit": {"color": "tab:red", "linestyle": ":", "linewidth": 1.2},
    "extra": {"color": "tab:green", "linestyle": "-.", "linewidth": 1.4},
    "passive": {"color": "tab:purple", "linestyle": "-", "linewidth": 1.6},
    "rate": {"color": "tab:cyan", "linestyle": "--", "linewidth": 1.6},  # the loop that runs
    "rate_baseline": {"color": "tab:brown", "linestyle": "--", "linewidth": 1.4},
}
TITLE_CHARS_PER_INCH = 13
"""Characters of an 11-point title that fit in an inch of figure (DejaVu Sans, about)."""
MARKERS = (".", "o", "s", "^", "v", "D", "x", "+")
"""Markers that tell apart curves of one role (one per setting of a 2-D sweep)."""
DPI = 120
GRID_ALPHA = 0.3
"""Opacity of the major grid of every plot (:func:`~.plot_layout.draw_ticks` draws it)."""
WIDE_LEGEND = 3.0
"""Inches added right of :func:`plot_panels`'s axes for a legend of more than 4 curves."""
FORCE_ZOOM = 0.02
"""Seconds shown in the zoom column of force plots: a force step's peak comes in the first
2 ms or so, a sliver on the full run's axis."""
WIDE_LOG_RANGE = 100.0
"""A log axis spanning at least this ratio gets plain decade labels and no minor ticks."""
NARROW_LOG_RANGE = 1e3
"""A log magnitude axis of :func:`plot_frequency` spanning less than this ratio is labelled at
1, 2 and 5 times each decade: with decade labels alone a rotary design's 150 and 400 N m/rad
could not be read off."""
NO_LIMIT_STRIP = 0.12
"""Share of the boundary plot's height above the data where "no limit found" is marked."""
_SUPERSCRIPTS = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


@dataclass(frozen=True)
class Trace:
    """One curve: x and y values, a legend label and a role from :data:`STYLES`."""

    x: np.ndarray
    y: np.ndarray
    label: str
    role: str


@dataclass(frozen=True)
class Panel:
    """A second time panel below the main one (e.g. the tracking error, the motor force).

    ``limits`` draws horizontal lines on it (e.g. +-max_force).
    """

    ylabel: str
    traces: Sequence[Trace]
    limits: Sequence[float] = ()


def plot_time(
    traces: Sequence[Trace],
    ylabel: str,
    title: str,
    path: Path,
    limits: Sequence[float] = (),
    lower: Panel | None = None,
    zoom: float | None = None,
) -> Path:
    """Plot time responses (time in ms); ``limits`` draws horizontal lines (e.g. +-max_force).

    ``lower`` adds a panel below sharing the time axis, e.g. the error q - q_des, which
    shows what the main panel hides when the response lies on the desired one. ``zoom``
    (s) adds a right-hand column of the same panels over the first ``zoom`` seconds, where
    a force step's decisive peak is otherwise a sliver.
    """
    rows = [Panel(ylabel, traces, limits)] + ([lower] if lower is not None else [])
    cols = 2 if zoom else 1
    fig, axes = new_figure(
        len(rows), cols, figsize=(6.4 + 3.6 * (cols - 1), 3.2 + 2.2 * (len(rows) - 1)),
        sharex="col", squeeze=False,
    )  # fmt: skip
    for r, panel in enumerate(rows):
        for c in range(cols):
            ax = axes[r][c]
            for trace in panel.traces:
                ax.plot(trace.x * 1e3, trace.y, label=trace.label, **STYLES[trace.role])
            for i, value in enumerate(panel.limits):
                ax.axhline(value, label="actuator limit" if i == 0 else None, **STYLES["limit"])
            if c:
                _zoom_to(ax, panel.traces, zoom, panel.limits)
        axes[r][0].set_ylabel(panel.ylabel)
        if panel.traces:
            axes[r][0].legend(fontsize=7)
    for c in range(cols):
        axes[-1][c].set_xlabel("time (ms)")
    if zoom:
        axes[0][1].set_title(f"first {zoom * 1e3:g} ms", fontsize=9)
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)


def _zoom_to(ax: Axes, traces: Sequence[Trace], zoom: float, limits: Sequence[float]) -> None:
    """Show the first ``zoom`` seconds, the y range fitted to what the curves do there."""
    ax.set_xlim(0.0, zoom * 1e3)
    shown = [t.y[t.x <= zoom] for t in traces]
    values = np.concatenate([y[np.isfinite(y)] for y in shown] + [np.zeros(1)])
    low, high = float(values.min()), float(values.max())
    for limit in limits:  # the limit lines stay in view when they are near the curves
        if low - 0.5 * (high - low) <= limit <= high + 0.5 * (high - low):
            low, high = min(low, limit), max(high, limit)
    pad = 0.06 * (high - low or 1.0)
    ax.set_ylim(low - pad, high + pad)


def plot_frequency(
    traces: Sequence[Trace],
    ylabel: str,
    title: str,
    path: Path,
    hlines: Sequence[tuple[float, str]] = (),
    phase: Sequence[Trace] = (),
) -> Path:
    """Plot magnitudes against frequency (log-log); optional phase traces below."""
    rows = 2 if phase else 1
    fig, axes = new_figure(rows, 1, figsize=(6.4, 4.0 + 1.6 * (rows - 1)), sharex=True)
    axes = np.atleast_1d(axes)
    for trace in traces:
        axes[0].loglog(trace.x, trace.y, label=trace.label, **STYLES[trace.role])
    for value, label in hlines:
        axes[0].axhline(value, label=label, **STYLES["limit"])
    low, high = axes[0].get_ylim()
    if high < NARROW_LOG_RANGE * low:  # two decades: 1, 2 and 5 labelled, so values can be read
        log_ticks(axes[0].yaxis, "y")
    axes[0].set_ylabel(ylabel)
    axes[0].set_title(title, fontsize=10)
    axes[0].legend(fontsize=8)
    for trace in phase:
        axes[1].semilogx(trace.x, trace.y, label=trace.label, **STYLES[trace.role])
    if phase:
        axes[1].set_ylabel("phase (deg)")
    axes[-1].set_xlabel("frequency (rad/s)")
    return save_figure(fig, path)


def plot_grid(
    panels: Sequence[tuple[str, Sequence[Trace]]],
    ylabel: str,
    title: str,
    path: Path,
    limits: Sequence[Sequence[float]] = (),
) -> Path:
    """Plot several time-response panels side by side (the comparison summary).

    When every panel names its curves alike, one legend goes on the panel with the most
    curves (it names every role); when the labels differ (e.g. each carries its case's
    peak), every panel gets its own. ``limits`` holds each panel's horizontal lines (e.g.
    its case's +-max_force).
    """
    fig, axes = new_figure(1, len(panels), figsize=(4.2 * len(panels), 3.8), squeeze=False)
    for k, (ax, (panel_title, traces)) in enumerate(zip(axes[0], panels, strict=True)):
        for trace in traces:
            ax.plot(trace.x * 1e3, trace.y, label=trace.label, **STYLES[trace.role])
        for i, value in enumerate(limits[k] if limits else ()):
            ax.axhline(value, label="actuator limit" if i == 0 else None, **STYLES["limit"])
        ax.set_title(panel_title, fontsize=9)
        ax.set_xlabel("time (ms)")
    axes[0][0].set_ylabel(ylabel)
    labels = [{t.label: t.role for t in traces} for _, traces in panels]
    roles = [{role: label for label, role in names.items()} for names in labels]
    # with limit lines, the legend sits just below the upper one (it crossed the 22 N line)
    place = {"loc": "upper right", "bbox_to_anchor": (1.0, 0.92)} if limits else {}
    if all(r.items() <= max(roles, key=len).items() for r in roles):
        fullest = max(range(len(panels)), key=lambda i: len(panels[i][1]))  # first on a tie
        axes[0][fullest].legend(fontsize=8, **place)
    else:
        for ax in axes[0]:
            ax.legend(fontsize=7, **place)
    # A one-case comparison is one panel wide: wrap the title to the figure, not past it.
    fig.suptitle(textwrap.fill(title, int(TITLE_CHARS_PER_INCH * 4.2 * len(panels))), fontsize=11)
    return save_figure(fig, path)


def plot_signed_frequency(
    traces: Sequence[Trace],
    ylabel: str,
    title: str,
    path: Path,
    markers: Sequence[tuple[float, float, str]] = (),
    threshold: float = 0.0,
    legend: str = "upper right",
) -> Path:
    """Plot a signed quantity against log frequency (e.g. Re Y(jw)), zero line drawn.

    ``threshold > 0`` uses a symmetric-log y axis, linear within ``+-threshold``, so that a
    small negative dip stays visible next to large positive values. The linear band is
    shaded and the axis label says so: a curve bends where it crosses the band's edge,
    which is the axis's doing, not the response's. Every trace is drawn over the
    frequencies all of them share, so that no curve seems to end early. ``markers`` are
    ``(x, y, label)`` points, e.g. the minimum. ``legend``: its place, where no curve is
    (upper right suits Re Y, which has decayed there).
    """
    fig, ax = new_figure(figsize=(6.4, 4.0))
    low = max(float(np.min(t.x)) for t in traces)
    high = min(float(np.max(t.x)) for t in traces)
    for trace in traces:
        shown = (trace.x >= low) & (trace.x <= high)
        ax.semilogx(trace.x[shown], trace.y[shown], label=trace.label, **STYLES[trace.role])
    ax.axhline(0.0, **STYLES["limit"])
    for x, y, label in markers:
        ax.plot([x], [y], "v", color="tab:red", markersize=7, label=label)
    if threshold > 0:
        ax.set_yscale("symlog", linthresh=threshold)
        # Decade labels inside the linear band would overprint the 0 label.
        limits = ax.get_ylim()
        ticks = [t for t in ax.get_yticks() if t == 0 or abs(t) >= 10 * threshold]
        ax.yaxis.set_major_locator(ticker.FixedLocator(ticks))  # set_yticks makes Tick objects
        ax.set_ylim(limits)
        ax.axhspan(-threshold, threshold, color="grey", alpha=0.12, linewidth=0)
        ylabel += f"\nsymlog axis: linear within ±{threshold:.1e} (shaded)"
    ax.set_xlabel("frequency (rad/s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc=legend)
    return save_figure(fig, path)


def plot_panels(
    panels: Sequence[tuple[str, Sequence[Trace], bool]],
    xlabel: str,
    title: str,
    path: Path,
    vlines: Sequence[tuple[float, str]] = (),
    log_x: bool = False,
) -> Path:
    """Plot stacked panels over a shared x axis (e.g. a parameter sweep).

    Each panel is ``(ylabel, traces, log_y)``; ``vlines`` marks x values on every panel.
    ``log_x``: a log x axis, for values spaced a ratio apart (a ``:log`` sweep range), so
    that the points are evenly spaced as they were chosen.
    Curves of the same role (a 2-D sweep: one per setting of the other parameters) keep
    the role's colour and differ by marker. A log axis is labelled at 1, 2 and 5 times
    each decade in plain numbers, so that a bound such as 15 % can be read off it.
    """
    wide = max(len(traces) for _, traces, _ in panels) + len(vlines) > 4  # legend lines
    fig, axes = new_figure(
        len(panels), 1, figsize=(6.4 + WIDE_LEGEND * wide, 2.4 * len(panels)), sharex=True
    )
    for ax, (ylabel, traces, log_y) in zip(np.atleast_1d(axes), panels, strict=True):
        seen: dict[str, int] = {}
        for trace in traces:
            n = seen[trace.role] = seen.get(trace.role, -1) + 1
            marker = "" if trace.role == "limit" else MARKERS[n % len(MARKERS)]
            ax.plot(trace.x, trace.y, marker=marker, label=trace.label, **STYLES[trace.role])
        for value, label in vlines:
            ax.axvline(value, label=label, color="grey", linestyle="--", linewidth=1.0)
        if log_y:
            log_ticks(ax.yaxis, "y")
        ax.set_ylabel(ylabel)
        if wide:
            ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
        else:
            ax.legend(fontsize=7)
    top = np.atleast_1d(axes)
    if log_x:
        log_ticks(top[-1].xaxis, "x")  # sharex: one axis sets them all
    top[0].set_title(title, fontsize=10)
    top[-1].set_xlabel(xlabel)
    return save_figure(fig, path, legend_width=WIDE_LEGEND * wide)


def log_ticks(axis, which: str) -> None:
    """Make ``axis`` logarithmic, labelled at 1, 2 and 5 times each decade, plain numbers."""
    getattr(axis.axes, f"set_{which}scale")("log")
    axis.set_major_locator(ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_locator(ticker.NullLocator())


def plot_boundary(
    traces: Sequence[Trace],
    box: tuple[float, float, float],
    labels: tuple[str, str],
    title: str,
    path: Path,
) -> Path:
    """Plot stability boundaries ``y(x)`` (stable below) and the class box to check.

    ``box = (x_low, x_high, y_high)`` is shaded; points with ``y = inf`` (no boundary) are
    drawn as upward triangles at the top of the axis. The x axis is symmetric-log, so that
    ``x = 0`` (no added mass) sits beside a log range; a class of one mass is a column at
    that mass, its only tick (a band of no width would not show, and the axis would reach
    negative masses).
    """
    fig, ax = new_figure(figsize=(6.4, 4.0))
    finite = [y for t in traces for y in t.y if np.isfinite(y) and y > 0]
    top = max([box[2] * 10, *finite]) * 3
    one = box[0] == box[1]
    half = 0.05  # the column's half width (the axis's unit), a tenth of the axis, for one mass
    ax.fill_between(
        [box[0] - half, box[1] + half] if one else [box[0], box[1]],
        [0, 0],
        [box[2], box[2]],
        color="tab:green",
        alpha=0.12,
        label="environment class (must be stable)",
    )
    for i, trace in enumerate(traces):
        y = np.where(np.isfinite(trace.y), trace.y, np.nan)
        ax.plot(trace.x, y, marker=".", label=trace.label, **STYLES[trace.role])
        unbounded = ~np.isfinite(trace.y)
        if np.any(unbounded):  # one row of triangles per curve in a strip above the data,
            # in axes coordinates: at heights on the log axis they read as walls (3e7, 5e7 N/m)
            row = np.full(int(unbounded.sum()), 1.0 - (i + 1) * NO_LIMIT_STRIP / (len(traces) + 1))
            ax.plot(trace.x[unbounded], row, "^", color=STYLES[trace.role]["color"], markersize=6,
                    transform=ax.get_xaxis_transform())  # fmt: skip
    if one:
        ax.set_xlim(box[0] - 10 * half, box[0] + 10 * half)
        ax.xaxis.set_major_locator(ticker.FixedLocator([box[0]]))
    else:
        positive = [x for t in traces for x in t.x if x > 0]
        ax.set_xscale("symlog", linthresh=min(positive) if positive else 1.0)
    ax.set_yscale("log")
    low = min([box[2] / 1e3, *finite]) / 2
    if any(not np.all(np.isfinite(t.y)) for t in traces):  # room for the strip, ticks below it
        ax.set_ylim(low, low * (top / low) ** (1.0 / (1.0 - NO_LIMIT_STRIP)))
        decades = 10.0 ** np.arange(np.ceil(np.log10(low)), np.floor(np.log10(top)) + 1)
        ax.yaxis.set_major_locator(ticker.FixedLocator(decades))
        ax.axhline(top, color="0.5", linewidth=0.6, linestyle=":")
    else:
        ax.set_ylim(low, top)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def new_figure(*args, **kwargs) -> tuple[Figure, np.ndarray]:
    """``plt.subplots`` without pyplot (no figure manager to close), at the PNG's resolution.

    Titles sit at the top of their axes (``axes.titley``): no axes here has tick labels on
    top, and matplotlib's automatic title placement measures every x tick label to find out.
    """
    fig = Figure(figsize=kwargs.pop("figsize"), dpi=DPI)
    with matplotlib.rc_context({"axes.titley": 1.0}):
        return fig, fig.subplots(*args, **kwargs)


def save_figure(fig: Figure, path: Path, legend_width: float = 0.0) -> Path:
    """Lay out ``fig`` (:func:`~sea_hinf.outputs.plot_layout.place_axes`), write an RGB PNG.

    ``legend_width`` (inches) is kept free right of the axes for legends placed outside.
    Why not ``savefig``: it writes RGBA through Pillow; the figures are opaque, so RGB
    (:func:`~sea_hinf.outputs.png.write_png`) looks the same and encodes several times faster.
    The canvas draws text from the process's caches
    (:class:`~sea_hinf.outputs.text_cache.CachingCanvas`): the figures share most strings.
    """
    for ax in fig.axes:
        _plain_log_axis(ax.xaxis, ax.get_xlim())
        _plain_log_axis(ax.yaxis, ax.get_ylim())
    canvas = CachingCanvas(fig)
    place_axes(fig, canvas.get_renderer(), legend_width)
    draw_ticks(fig, canvas.get_renderer(), GRID_ALPHA)
    canvas.draw()
    return write_png(path, np.asarray(canvas.buffer_rgba())[..., :3], DPI)


def _plain_log_axis(axis: matplotlib.axis.Axis, limits: tuple[float, float]) -> None:
    """Label a wide log axis's decades as 10³ (Unicode) and drop its minor ticks.

    Why: matplotlib's default log labels are mathtext, whose parser costs about half a
    second per process, and the unlabelled minor ticks (8 per decade) were most of the
    plotting time of ``seahinf synth`` (benchmarks/). Narrow log axes keep the defaults,
    which label minor ticks when there are too few decades.
    """
    if not isinstance(axis.get_major_formatter(), ticker.LogFormatter):
        return  # a linear axis, or the plot chose its own labels (plot_panels)
    if axis.get_scale() == "symlog":  # labels at signed decades and 0: keep the minor ticks
        axis.set_major_formatter(ticker.FuncFormatter(_decade_label))
        return
    low, high = sorted(abs(v) for v in limits)
    if low <= 0 or high / low < WIDE_LOG_RANGE:
        return
    axis.set_major_formatter(ticker.FuncFormatter(_decade_label))
    axis.set_minor_locator(ticker.NullLocator())


def _decade_label(value: float, _position: int | None = None) -> str:
    exponent = np.log10(abs(value)) if value else 0.5
    if value and abs(exponent - round(exponent)) < 1e-9:
        return ("−" if value < 0 else "") + "10" + str(round(exponent)).translate(_SUPERSCRIPTS)
    return f"{value:g}"


def plot_columns(columns: Sequence[tuple[str, Sequence[Panel]]], title: str, path: Path) -> Path:
    """Plot side-by-side columns of time panels (time in ms), each column with its own title.

    The columns share the time axis and the rows their meaning, but not their y scales:
    e.g. one controller family per column, whose forces may differ by orders of magnitude.
    """
    rows = max(len(panels) for _, panels in columns)
    fig, axes = new_figure(
        rows, len(columns), figsize=(4.4 * len(columns), 2.4 * rows), sharex=True, squeeze=False
    )
    for c, (heading, panels) in enumerate(columns):
        for r, panel in enumerate(panels):
            ax = axes[r][c]
            for trace in panel.traces:
                ax.plot(trace.x * 1e3, trace.y, label=trace.label, **STYLES[trace.role])
            for i, value in enumerate(panel.limits):
                ax.axhline(value, label="actuator limit" if i == 0 else None, **STYLES["limit"])
            ax.set_ylabel(panel.ylabel)
            ax.legend(fontsize=7)
        axes[0][c].set_title(heading, fontsize=9)
        axes[-1][c].set_xlabel("time (ms)")
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)
