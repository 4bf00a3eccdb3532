"""``compare --rate``: every controller in the sampled loop at one rate, as data and a table.

Reads :class:`sea_hinf.results.RateComparison` (computed by :mod:`sea_hinf.at_rate`); the
comparison's json, csv and md carry it beside the continuous metrics.
"""

from __future__ import annotations

from sea_hinf.outputs.documents import number, rate, spectral_radius
from sea_hinf.quantities import Units
from sea_hinf.results import RateComparison, RateRow


def rate_comparison_document(result: RateComparison, units: Units) -> dict:
    """Return each controller's sampled loop at the rate, as plain data."""
    return {
        "rate": result.rate_hz,
        "computation_delay": result.delay,
        "controllers": [_row_document(row) for row in result.rows],
        "units": {
            "rate": "Hz",
            "mass": units.mass.unit,
            "damping": units.damping.unit,
            "stiffness": units.stiffness.unit,
            "force": units.force.unit,
            "admittance": units.admittance.unit,
        },
    }


def _row_document(row: RateRow) -> dict:
    coupling, metrics = row.coupling, row.metrics
    worst = coupling.worst if coupling is not None else None
    walls = []
    if coupling is not None:  # the stiffest wall of the light, least damped contact
        least = min(b for _, b, _ in coupling.walls)
        walls = [w for m, b, w in coupling.walls if m == 0.0 and b == least]
    return {
        "controller": row.label,
        "available": row.reason is None,
        "reason": row.reason,
        "stable_alone": row.stable,
        "spectral_radius": None if row.reason else row.radius,
        "max_tracking_error": metrics.max_tracking_error if metrics else None,
        "peak_force": metrics.peak_force if metrics else None,
        "coupled_stable": coupling.stable if coupling is not None else False,
        "environments": coupling.environments if coupling is not None else None,
        "unstable_environments": coupling.unstable if coupling is not None else None,
        "worst": None
        if worst is None
        else {"mass": worst.mass, "damping": worst.damping, "stiffness": worst.stiffness},
        "worst_spectral_radius": coupling.radius if coupling is not None else None,
        "stiffest_wall_at_0_mass": walls[0] if walls and walls[0] != float("inf") else None,
        "passive": row.passivity.passive if row.passivity is not None else False,
        "min_real": row.passivity.min_real if row.passivity is not None else None,
        "worst_force_frequency": row.passivity.at_frequency if row.passivity else None,
    }


def render_rate_lines(cases: list[dict]) -> list[str]:
    """Return the comparison.md section of the cases compared at a rate (none without one)."""
    timed = [c for c in cases if c.get("at_rate")]
    if not timed:
        return []
    first = timed[0]["at_rate"]
    lines = [
        f"## At {rate(first['rate'])}, {first['computation_delay']} sample(s) of delay",
        "",
        "Every controller as it runs: the SEA ZOH-sampled, the controller discrete (the "
        "continuous ones discretized with the spec's method, the baseline's static gains as "
        "they are) and applied one computation delay late. Alone: the loop's spectral "
        "radius (stable below 1). Coupled: against the spec's environment class sampled at "
        'the rate (see report.md, "Coupled stability at the loop rate"). Passive: the '
        f"admittance as it runs, lifted (min eig of He G, {first['units']['admittance']}; "
        "see report.md, "
        '"Passivity at the loop rate").',
        "",
        "| case | controller | alone (spectral radius) | max tracking error | coupled-stable at "
        "the rate | unstable environments | worst environment (spectral radius) | passive at "
        "the rate (min eig He G) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for case in timed:
        units = case["at_rate"]["units"]
        for row in case["at_rate"]["controllers"]:
            lines.append(f"| `{case['name']}` | {row['controller']} | {_cells(row, units)} |")
    return [*lines, ""]


def _cells(row: dict, units: dict) -> str:
    if not row["available"]:
        return f"not available: {row['reason']} | - | - | - | - | -"
    alone = f"{'stable' if row['stable_alone'] else '**UNSTABLE**'} ({_radius(row)})"
    if not row["stable_alone"]:
        return f"{alone} | - | **no** (unstable alone) | all | - | **no** (unstable alone)"
    error = f"{number(row['max_tracking_error'] * 100, 3)} %"
    passive = (
        "yes"
        if row["passive"]
        else f"**no** ({number(row['min_real'], 3)} at {number(row['worst_force_frequency'])} "
        "rad/s)"
    )
    if row["coupled_stable"]:
        return f"{alone} | {error} | yes | 0 of {row['environments']} | - | {passive}"
    worst = row["worst"]
    where = (
        f"m = {number(worst['mass'])} {units['mass']}, b = {number(worst['damping'])} "
        f"{units['damping']}, k = {number(worst['stiffness'])} {units['stiffness']} "
        f"({spectral_radius(row['worst_spectral_radius'])})"
    )
    count = f"{row['unstable_environments']} of {row['environments']}"
    return f"{alone} | {error} | **no** | {count} | {where} | {passive}"


def _radius(row: dict) -> str:
    return spectral_radius(row["spectral_radius"])
