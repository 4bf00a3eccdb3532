"""The plots of ``seahinf compare``: per case (the paper's Figs. 5 to 8) and side by side."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sea_hinf.quantities import Units
from sea_hinf.results import Comparison

if TYPE_CHECKING:  # type names only: plots import matplotlib, which loads slowly
    from sea_hinf.loop import Evaluation
    from sea_hinf.outputs.plots import Trace

HINF_LABEL = "H-infinity"
BASELINE_LABEL = "passivity-based [17]"
PASSIVE_LABEL = "passive design"


def write_case_plots(comparison: Comparison, folder: Path) -> None:
    """Write compare_step.png (Figs. 5-7) and compare_force.png (Fig. 8) of one case."""
    from sea_hinf.outputs.plots import FORCE_ZOOM, Panel, plot_time

    spec = comparison.spec
    units, limit = spec.units, spec.sea.max_force
    step = f"{units.force.show(spec.simulation.step, 3)} step in F_ext, "
    positions = position_traces(comparison)
    plot_time(
        positions,
        _position_label(units),
        step + panel_title(comparison),
        folder / "compare_step.png",
        lower=Panel(f"error q - q_des ({units.position.display_unit})", error_traces(positions)),
    )
    plot_time(
        force_traces(comparison),
        _force_label(units),
        f"Motor {units.force_word}, " + panel_title(comparison),
        folder / "compare_force.png",
        limits=(limit, -limit),
        zoom=FORCE_ZOOM,
    )


def write_summary_plots(comparisons: Sequence[Comparison], folder: Path) -> None:
    """Write summary.png (link position) and summary_force.png (motor force), all cases.

    The axes take the first case's units (a comparison of mixed actuator kinds says so in
    each panel's title, which names the case).
    """
    from sea_hinf.outputs.plots import plot_grid

    units = comparisons[0].spec.units
    step = ", ".join(
        sorted({c.spec.units.force.show(c.spec.simulation.step, 3) for c in comparisons})
    )
    plot_grid(
        [(panel_title(c), position_traces(c)) for c in comparisons],
        _position_label(units),
        f"Link {units.position_word} under a {step} step in F_ext: desired model, H-infinity"
        + (", passive design" if any(c.passive_asked for c in comparisons) else "")
        + " and passivity-based control (paper Figs. 5-7)",
        folder / "summary.png",
    )
    plot_grid(
        [(panel_title(c), force_traces(c)) for c in comparisons],
        _force_label(units),
        f"Motor {units.force_word} under a {step} step in F_ext (paper Fig. 8)",
        folder / "summary_force.png",
        limits=[(c.spec.sea.max_force, -c.spec.sea.max_force) for c in comparisons],
    )


def _position_label(units: Units) -> str:
    return f"link {units.position_word} q ({units.position.display_unit})"


def _force_label(units: Units) -> str:
    return f"motor {units.force_word} u ({units.force.unit})"


def case_title(comparison: Comparison) -> str:
    """Return the name and the target, as plot titles name it."""
    return f"{comparison.spec.name}: P_des = {comparison.spec.target.label()}"


def panel_title(comparison: Comparison) -> str:
    """Return :func:`case_title`, noting a controller that is missing from the panel."""
    notes = [
        f"{label}: {reason}"
        for label, error, reason in (
            (HINF_LABEL, comparison.hinf_error, "design failed"),
            (BASELINE_LABEL, comparison.baseline_error, "cannot render this target"),
            (PASSIVE_LABEL, comparison.passive_error, "design failed"),
        )
        if error is not None
    ]
    return "\n".join([case_title(comparison), *notes])


def position_traces(comparison: Comparison) -> list[Trace]:
    """Return desired, H-infinity, baseline and passive link positions (display units), those
    that exist."""
    from sea_hinf.outputs.plots import Trace

    matched = comparison.spec.target.matched_signal  # velocity for a zero-stiffness target
    scale = comparison.spec.units.signal(matched).scale
    traces = []
    sides = _sides(comparison)
    if sides:
        first = sides[0][2]
        q_des = first.desired_response.outputs[:, 0]
        traces.append(Trace(first.response.time, q_des * scale, "desired model", "desired"))
    for label, role, evaluation in sides:
        q = evaluation.response.signal(matched)
        traces.append(Trace(evaluation.response.time, q * scale, label, role))
    return traces


def error_traces(positions: Sequence[Trace]) -> list[Trace]:
    """Return q - q_des of each controller, from :func:`position_traces` (same time grid)."""
    from sea_hinf.outputs.plots import Trace

    if not positions:
        return []
    desired, *controllers = positions
    return [
        Trace(t.x, t.y - np.interp(t.x, desired.x, desired.y), t.label, t.role) for t in controllers
    ]


def force_traces(comparison: Comparison) -> list[Trace]:
    """Return the motor force of each controller, labelled with its peak and share."""
    from sea_hinf.outputs.plots import Trace

    force = comparison.spec.units.force
    max_force = comparison.spec.sea.max_force
    traces = []
    for label, role, evaluation in _sides(comparison):
        m = evaluation.metrics
        share = f"{m.force_ratio * 100:.0f} % of {force.show(max_force, 3)}"
        text = f"{label} (peak {force.show(m.peak_force, 3)}, {share})"
        traces.append(Trace(evaluation.response.time, evaluation.response.signal("u"), text, role))
    return traces


def _sides(comparison: Comparison) -> list[tuple[str, str, Evaluation]]:
    sides = []
    if comparison.design is not None:
        sides.append((HINF_LABEL, "hinf", comparison.design.evaluation))
    if comparison.baseline is not None:
        sides.append((BASELINE_LABEL, "baseline", comparison.baseline.evaluation))
    if comparison.passive is not None:
        sides.append((PASSIVE_LABEL, "passive", comparison.passive.evaluation))
    return sides
