"""Coupled stability and margins in ``report.json``, ``report.md`` and ``comparison.*``.

``report.json`` carries ``coupled_stability``: the delivered loop's verdict for the spec's
environment class (``stable``, the class, the worst environment and its growth rate, the
stiffest wall survived per environment mass) with the baseline's beside it,
``margins`` of both loops broken at the motor force, and, with a control rate,
``passivity_at_rate``: the admittance of the loop that runs, passive or not.
"""

from __future__ import annotations

import math

import numpy as np

from sea_hinf.analysis.coupled import CoupledStability
from sea_hinf.analysis.margins import Margins
from sea_hinf.analysis.rate_coupling import RateCoupling
from sea_hinf.analysis.sampled_passivity import SampledPassivity
from sea_hinf.outputs.documents import duration, frequency, number, rate, spectral_radius
from sea_hinf.quantities import Units

TABLE_ROWS = 7
"""Environment masses shown in report.md's boundary table (report.json has them all)."""


def coupled_document(result: CoupledStability, units: Units) -> dict:
    """Return one loop's coupled-stability verdict as plain data (``inf`` limits as null)."""
    env, worst, limits = result.environment, result.worst, result.limits()
    return {
        "stable": result.stable,
        "environment": {
            "mass": list(env.mass),
            "damping": list(env.damping),
            "stiffness": list(env.stiffness),
        },
        "worst": {"mass": worst.mass, "damping": worst.damping, "stiffness": worst.stiffness},
        "growth_rate": result.growth_rate,
        "boundary": [
            {
                "mass": float(mass),
                "stiffest_wall_undamped": _finite(limits[i, 0]),
                "stiffest_wall_most_damped": _finite(limits[i, -1]),
            }
            for i, mass in enumerate(result.masses)
        ],
        "dampings": [float(d) for d in result.dampings],
        "issue_grid": {"unstable": result.grid_unstable, "environments": result.grid_size},
        "method": result.method,
        "units": {
            "mass": units.mass.unit,
            "damping": units.damping.unit,
            "stiffness": units.stiffness.unit,
            "growth_rate": "1/s",
        },
    }


def rate_coupling_document(result: RateCoupling, units: Units) -> dict:
    """Return the discrete loop's verdict against the class at its rate, as plain data."""
    worst = result.worst
    return {
        "stable": result.stable,
        "time_domain": "sampled",
        "rate": result.rate_hz,
        "computation_delay": result.delay,
        "environments": result.environments,
        "unstable": result.unstable,
        "worst": {"mass": worst.mass, "damping": worst.damping, "stiffness": worst.stiffness},
        "spectral_radius": result.radius,
        "boundary": [
            {"mass": m, "damping": b, "stiffest_wall": _finite(wall)}
            | ({"proven_up_to": _finite(result.certified[i])} if result.certified else {})
            for i, (m, b, wall) in enumerate(result.walls)
        ],
        "stiffness_between_samples": "proven" if result.certified else "sampled",
        "unproven": [
            {"mass": m, "damping": b, "proven_up_to": end} for m, b, end in result.unproven
        ],
        "method": result.method,
        "units": {
            "mass": units.mass.unit,
            "damping": units.damping.unit,
            "stiffness": units.stiffness.unit,
            "rate": "Hz",
        },
    }


def rate_coupling_markdown(doc: dict, units: Units, name: str) -> list[str]:
    """Return the report.md lines of the coupled stability at the rate."""
    worst, stiff = doc["worst"], units.stiffness.unit
    where = (
        f"m = {number(worst['mass'])} {units.mass.unit}, b = {number(worst['damping'])} "
        f"{units.damping.unit}, k = {number(worst['stiffness'])} {stiff}"
    )
    proven = doc["stiffness_between_samples"] == "proven"
    radius = spectral_radius(doc["spectral_radius"])
    if doc["stable"]:
        verdict = (
            f"**stable** against all {doc['environments']} sampled environments of the class "
            f"(largest spectral radius {radius})"
        )
        verdict += "; every stiffness between them proven stable" if proven else ""
    elif doc["unproven"]:
        first = doc["unproven"][0]
        line = (
            f"m = {number(first['mass'])} {units.mass.unit}, "
            f"b = {number(first['damping'])} {units.damping.unit}"
        )
        verdict = (
            f"**in doubt**: stable against all {doc['environments']} sampled environments, but "
            f"not proven between the sampled stiffnesses on {len(doc['unproven'])} line(s) of "
            f"constant mass and damping (first: {line}, proven up to "
            f"{number(first['proven_up_to'])} {stiff})"
        )
    else:
        verdict = (
            f"**UNSTABLE** against {doc['unstable']} of the {doc['environments']} sampled "
            f"environments; worst at {where}, spectral radius {radius}"
        )
    undamped = [row for row in doc["boundary"] if row["damping"] == min(
        r["damping"] for r in doc["boundary"])]  # fmt: skip
    shown = undamped[:: max(1, len(undamped) // TABLE_ROWS)]
    lines = [
        "### Coupled stability at the loop rate",
        "",
        f"- {name} at {rate(doc['rate'])} with {doc['computation_delay']} sample(s) of "
        f"delay: {verdict}.",
        *([_baseline_at_rate(doc["baseline"], units)] if doc.get("baseline") else []),
        "",
        f"Stiffest wall survived at the least damping of the class, {stiff} (none: no wall of "
        "the class destabilizes it):",
        "",
        *(
            _proven_table(shown, units)
            if proven
            else [
                f"| environment mass ({units.mass.unit}) | stiffest wall |",
                "|---|---|",
                *(f"| {number(row['mass'])} | {_wall(row['stiffest_wall'])} |" for row in shown),
            ]
        ),
        "",
        f"Method: {doc['method']}"
        + (
            "."
            if proven
            else " (sampled, not proven between the samples; "
            "environment.certify_stiffness proves them)."
        ),
        "",
    ]
    return lines


def _proven_table(rows: list[dict], units: Units) -> list[str]:
    """The walls with what the certificate proved below each (every stiffness up to it)."""
    return [
        f"| environment mass ({units.mass.unit}) | stiffest wall | every stiffness proven up to |",
        "|---|---|---|",
        *(f"| {number(row['mass'])} | {_wall(row['stiffest_wall'])} | "
          f"{_proven(row['proven_up_to'])} |" for row in rows),
    ]  # fmt: skip


def _proven(end: float | None) -> str:
    """A line's proven end: ``all`` when proven up to the class's stiffest (``None``)."""
    return "all of the class" if end is None else number(end)


def _baseline_at_rate(doc: dict, units: Units) -> str:
    """The baseline's verdict at the same rate and delay, one bullet."""
    worst = doc["worst"]
    if doc["stable"]:
        largest = spectral_radius(doc["spectral_radius"])
        return (f"- The passivity-based baseline [17], its static gains at the same rate and "
                f"delay: **stable** against all {doc['environments']} sampled environments "
                f"(largest spectral radius {largest}).")  # fmt: skip
    if doc["unproven"]:
        return (
            f"- The passivity-based baseline [17], its static gains at the same rate and "
            f"delay: **in doubt**: stable against all {doc['environments']} sampled "
            f"environments, not proven between the sampled stiffnesses on "
            f"{len(doc['unproven'])} line(s)."
        )
    return (
        f"- The passivity-based baseline [17], its static gains at the same rate and delay: "
        f"**UNSTABLE** against {doc['unstable']} of the {doc['environments']} sampled "
        f"environments; worst at m = {number(worst['mass'])} {units.mass.unit}, "
        f"b = {number(worst['damping'])} {units.damping.unit}, "
        f"k = {number(worst['stiffness'])} {units.stiffness.unit}, spectral radius "
        f"{spectral_radius(doc['spectral_radius'])}."
    )


def margins_document(result: Margins) -> dict:
    """Return the margins as plain data (an infinite margin as null)."""
    return {
        "closed_loop_stable": result.closed_loop_stable,
        "gain_margin_db": _finite(result.gain_margin_db),
        "gain_margin_frequency": _finite(result.gain_margin_frequency),
        "lower_gain_margin_db": _finite(result.lower_gain_margin_db),
        "phase_margin_deg": _finite(result.phase_margin),
        "phase_margin_frequency": _finite(result.phase_margin_frequency),
        "delay_margin": _finite(result.delay_margin),
        "gain_crossovers": list(result.gain_crossovers),
        "method": result.method,
        "units": {"frequencies": "rad/s", "delay_margin": "s"},
    }


def coupled_markdown(hinf: dict, baseline: dict | None, units: Units, name: str) -> list[str]:
    """Return the report.md lines: verdicts, the stiffest wall per mass, the worst contact."""
    env = hinf["environment"]
    stiff, mass, damp = units.stiffness.unit, units.mass.unit, units.damping.unit
    lines = [
        "### Coupled stability against passive environments",
        "",
        f"Environment class: mass {_range(env['mass'])} {mass}, damping "
        f"{_range(env['damping'])} {damp}, stiffness {_range(env['stiffness'])} {stiff}.",
        "",
        f"- {name}: {_verdict(hinf, units)}",
        f"- passivity-based baseline: {_verdict(baseline, units)}"
        if baseline
        else "- passivity-based baseline: not available for this target.",
        "",
        f"Stiffest wall survived, {stiff} (none: stable up to 100 x the class's stiffest):",
        "",
        f"| environment mass ({mass}) | {name}, undamped | {name}, "
        f"{number(hinf['dampings'][-1])} {damp} | baseline, undamped |",
        "|---|---|---|---|",
    ]
    base_rows = baseline["boundary"] if baseline else [None] * len(hinf["boundary"])
    shown = sorted(set(np.linspace(0, len(base_rows) - 1, TABLE_ROWS).round().astype(int)))
    for i in shown:
        row, base = hinf["boundary"][i], base_rows[i]
        lines.append(
            f"| {number(row['mass'])} | {_wall(row['stiffest_wall_undamped'])} | "
            f"{_wall(row['stiffest_wall_most_damped'])} | "
            f"{_wall(base['stiffest_wall_undamped']) if base else '-'} |"
        )
    note = f"(every mass in `report.json`, {len(base_rows)} in all)"
    return [*lines, "", note, "", f"Method: {hinf['method']}.", ""]


def sampled_margins_document(result: Margins, sample_time: float, delay: int) -> dict:
    """Return the sampled loop's margins as plain data, the delay margin also in samples."""
    document = margins_document(result)
    samples = None if document["delay_margin"] is None else result.delay_margin / sample_time
    return {**document, "time_domain": "sampled", "rate": 1.0 / sample_time,
            "computation_delay": delay, "delay_margin_samples": samples}  # fmt: skip


def margins_markdown(
    hinf: dict, baseline: dict | None, name: str, at_rate: bool = False
) -> list[str]:
    """Return the report.md table of gain, phase and delay margins at the motor force.

    ``at_rate``: the margins of the sampled loop (their rate and delay in the title, the
    delay margin also in samples)."""
    title = "### Margins (loop broken at the motor force)"
    if at_rate:
        title = (f"### Margins at the loop rate ({rate(hinf['rate'])}, "
                 f"{hinf['computation_delay']} sample(s) of delay, loop broken at the "
                 "commanded motor force)")  # fmt: skip
    lines = [
        title,
        "",
        "| controller | gain margin | phase margin | delay margin |",
        "|---|---|---|---|",
        _margin_row(name, hinf),
    ]
    if baseline:
        lines.append(_margin_row("passivity-based baseline", baseline))
    return [*lines, ""]


def _margin_row(label: str, doc: dict) -> str:
    gain = (
        "infinite (no phase crossover)"
        if doc["gain_margin_db"] is None
        else f"{number(doc['gain_margin_db'], 3)} dB at {frequency(doc['gain_margin_frequency'])}"
    )
    phase = (
        "no crossover"
        if doc["phase_margin_deg"] is None
        else (
            f"{number(doc['phase_margin_deg'], 3)} deg at "
            f"{frequency(doc['phase_margin_frequency'])}"
        )
    )
    delay = (
        "infinite (no gain crossover)"
        if doc["delay_margin"] is None
        else duration(doc["delay_margin"])
    )
    if doc.get("delay_margin_samples") is not None:
        delay += f" ({number(doc['delay_margin_samples'], 3)} samples)"
    if not doc["closed_loop_stable"]:
        label += " (**unstable loop**: no margin applies)"
    return f"| {label} | {gain} | {phase} | {delay} |"


def _verdict(doc: dict, units: Units) -> str:
    worst = doc["worst"]
    where = (
        f"m = {number(worst['mass'])} {units.mass.unit}, b = {number(worst['damping'])} "
        f"{units.damping.unit}, k = {number(worst['stiffness'])} {units.stiffness.unit}"
    )
    grid = doc["issue_grid"]
    if doc["stable"]:
        decay = number(-doc["growth_rate"], 3)
        return f"**stable** against the whole class (slowest decay {decay} 1/s)."
    return (
        f"**UNSTABLE** in the class: worst at {where}, growing at "
        f"{number(doc['growth_rate'], 3)} 1/s "
        f"({grid['unstable']} of the {grid['environments']} environments of the reference grid "
        "are unstable)."
    )


def _range(bounds: list[float]) -> str:
    return f"{number(bounds[0])} to {number(bounds[1])}"


def _wall(limit: float | None) -> str:
    return "none" if limit is None else number(limit)


def _finite(amount: float) -> float | None:
    return None if math.isinf(amount) or math.isnan(amount) else float(amount)


def sampled_passivity_document(result: SampledPassivity, units: Units) -> dict:
    """Return the sampled admittance's passivity verdict as plain data."""
    return {
        "passive": result.passive,
        "stable": result.stable,
        "time_domain": "sampled",
        "rate": result.rate_hz,
        "computation_delay": result.delay,
        "min_real": result.min_real if result.stable else None,
        "worst_force_frequency": result.at_frequency if result.stable else None,
        "negative_bands": [list(band) for band in result.negative_bands],
        "sub_samples": result.sub_samples,
        "method": result.method,
        "units": {"min_real": units.admittance.unit, "frequency": "rad/s", "rate": "Hz"},
    }


def sampled_passivity_markdown(hinf: dict, baseline: dict | None, name: str) -> list[str]:
    """Return the report.md lines of the passivity of the loop that runs."""
    lines = [
        f"### Passivity at the loop rate ({rate(hinf['rate'])}, {hinf['computation_delay']} "
        "sample(s) of delay)",
        "",
        f"- {name}: {_passivity_verdict(hinf)}.",
    ]
    if baseline:
        lines.append("- The passivity-based baseline [17], its static gains at the same rate "
                     f"and delay: {_passivity_verdict(baseline)}.")  # fmt: skip
    return [*lines, "", f"Method: {hinf['method']}.", ""]


def _passivity_verdict(doc: dict) -> str:
    if not doc["stable"]:
        return "**not passive**: the loop is unstable"
    resolution = f"resolved at T/{doc['sub_samples']}"
    if doc["passive"]:
        return f"**passive** (no force history {resolution} draws energy)"
    return (
        f"**not passive**: a force history {resolution} draws energy, min eig He G = "
        f"{number(doc['min_real'], 3)} {doc['units']['min_real']} (the sampled min Re Y), "
        "strongest at "
        f"{frequency(doc['worst_force_frequency'])}"
    )
