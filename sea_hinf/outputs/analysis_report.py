"""The ``analysis`` section of ``report.json`` and ``report.md``: what the paper leaves open.

Coupled stability (passivity), saturation, and, as the spec configures them, order
reduction, the sampled controller and parameter tolerances (see
:mod:`sea_hinf.analysis.assessment`). Units come from the spec's actuator kind.
"""

from __future__ import annotations

from collections.abc import Callable

from sea_hinf.analysis.assessment import Assessment
from sea_hinf.analysis.discretization import ImplementableRate, SamplingResult
from sea_hinf.analysis.passivity import PassivityResult
from sea_hinf.analysis.reduction import ReductionResult
from sea_hinf.analysis.saturation import SaturationResult
from sea_hinf.analysis.timing import required_loop_rate
from sea_hinf.analysis.uncertainty import Perturbation, UncertaintyResult
from sea_hinf.outputs.documents import (
    duration,
    frequency,
    gain,
    metrics_document,
    number,
    percent,
    rate,
    value,
)
from sea_hinf.quantities import Quantity, Units
from sea_hinf.sampled_plant import SampledLti

ANALYSIS_PLOTS = {
    "passivity.png": "Re Y(jw) of the admittance F_ext -> link velocity (>= 0: passive)",
    "saturation.png": "Step with the motor force clipped at max_force against the linear one",
    "sampled.png": "Step with the discretized controller in the sampled loop",
}
REDUCED_FILE = "reduced_controller.json"
DISCRETE_FILE = "discrete_controller.json"
HEADER_FILE = "controller.h"


def analysis_files(analysis: Assessment, c_header: bool) -> list[str]:
    """Return the controller files the analyses add to the design folder.

    A reduced controller is written only when the selected order is below the full one.
    """
    files = []
    reduction = analysis.reduction
    if reduction is not None and reduction.selected.order < reduction.orders[-1].order:
        files.append(REDUCED_FILE)
    if analysis.sampling is not None:
        files.append(DISCRETE_FILE)
        if c_header:
            files.append(HEADER_FILE)
    return files


def analysis_document(
    analysis: Assessment, units: Units, plots: bool = True, c_header: bool = False
) -> dict:
    """Return the analyses as plain data (JSON-safe: an infinite norm is None)."""
    return {
        "passivity": {
            "hinf": passivity_document(analysis.safety.passivity, units),
            "baseline": passivity_document(analysis.baseline_safety.passivity, units)
            if analysis.baseline_safety is not None
            else None,
        },
        "saturation": saturation_document(analysis.saturation, units),
        "anti_windup": saturation_document(analysis.anti_windup.saturation, units)
        if analysis.anti_windup is not None
        else None,
        "reduction": reduction_document(analysis.reduction, units) if analysis.reduction else None,
        "sampling": _sampling(analysis.sampling, units) if analysis.sampling else None,
        "uncertainty": uncertainty_document(analysis.uncertainty, units)
        if analysis.uncertainty
        else None,
        "files": analysis_files(analysis, c_header),
        "plots": [
            name
            for name in ANALYSIS_PLOTS
            if plots and (name != "sampled.png" or _has_sampled_step(analysis))
        ],
    }


def _has_sampled_step(analysis: Assessment) -> bool:
    return analysis.sampling is not None and analysis.sampling.response is not None


def passivity_document(result: PassivityResult, units: Units) -> dict:
    """Return a passivity verdict as plain data."""
    return {
        "passive": result.passive,
        "stable": result.stable,
        "min_real": result.min_real,
        "at_frequency": result.at_frequency,
        "crossings": list(result.crossings),
        "negative_bands": [list(band) for band in result.negative_bands],
        "method": result.method,
        "units": {"min_real": units.admittance.unit, "frequencies": "rad/s"},
    }


def saturation_document(result: SaturationResult, units: Units) -> dict:
    """The clipped step as plain data; a clipped loop that diverged has no figures (null)."""
    diverged = result.diverged
    return {
        "max_force": result.max_force,
        "saturated": result.saturated,
        "saturated_time": result.saturated_time,
        "first_saturation": result.first_saturation,
        "last_saturation": result.last_saturation,
        "diverged": diverged,
        "peak_command": None if diverged else result.peak_command,
        "tracking_error_increase": None if diverged else result.degradation,
        "clipped": None if diverged else metrics_document(result.clipped, units),
        "linear": metrics_document(result.linear, units),
        "units": {
            "max_force": units.force.unit,
            "peak_command": units.force.unit,
            "times": "s",
        },
    }


def reduction_document(result: ReductionResult, units: Units) -> dict:
    """Return every order tried, the selected one and how, as plain data."""
    discrete = isinstance(result.selected.controller, SampledLti)  # runs at its own rate
    return {
        "method": result.method,
        "hankel_singular_values": list(result.hankel_singular_values),
        "unstable_poles_kept": result.unstable_poles,
        "tolerance": result.tolerance,
        "selected_order": result.selected.order,
        "orders": [
            {
                "order": row.order,
                "stable": row.stable,
                "norm": row.norm,
                "norm_ratio": row.norm_ratio,
                "noise_free_norm": row.noise_free_norm,
                "error_bound": row.error_bound,
                "fastest_pole": row.fastest_pole,
                "required_loop_rate": None
                if discrete
                else required_loop_rate(row.controller.poles()),
                "max_tracking_error": row.metrics.max_tracking_error if row.metrics else None,
                "peak_force": row.metrics.peak_force if row.metrics else None,
            }
            for row in result.orders
        ],
        "units": {
            "fastest_pole": "rad/s",
            "required_loop_rate": "Hz",
            "peak_force": units.force.unit,
        },
    }


def _sampling(result: SamplingResult, units: Units) -> dict:
    return {
        "rate": result.rate_hz,
        "method": result.method,
        "computation_delay": result.delay,
        "controller_order": result.controller.order,
        "stable": result.stable,
        "spectral_radius": result.spectral_radius,
        "required_rate": result.required_rate_hz,
        "too_slow": result.too_slow,
        "warning": result.warning,
        "simulated_duration": result.simulated_duration,
        "step": metrics_document(result.metrics, units) if result.metrics else None,
        "implementable": _implementable(result.implementable),
        "units": {"rate": "Hz", "required_rate": "Hz", "simulated_duration": "s"},
    }


def _implementable(found: ImplementableRate | None) -> dict | None:
    if found is None:
        return None
    return {
        "rate": found.rate_hz,
        "failing_rate": found.failing_hz,
        "computation_delay": found.delay,
        "method": found.method,
        "max_tracking_error": found.max_error,
        "searched_up_to": found.highest_hz,
        "meaning": "slowest rate (bisection) at which the discretized controller, its force "
        "applied computation_delay samples late, keeps the sampled loop stable and its max "
        "tracking error within max_tracking_error",
        "units": {"rate": "Hz", "failing_rate": "Hz", "searched_up_to": "Hz"},
    }


def _case(case: Perturbation | None) -> dict | None:
    if case is None:
        return None
    return {
        "factors": case.factors,
        "corner": case.corner,
        "stable": case.stable,
        "norm": case.norm,
    }


def uncertainty_document(result: UncertaintyResult, units: Units) -> dict:
    stable = [c for c in result.cases if c.stable]
    return {
        "tolerances": result.tolerances,
        "cases": len(result.cases),
        "corners": sum(c.corner for c in result.cases),
        "stable_cases": len(stable),
        "all_stable": result.all_stable,
        "worst_norm": result.worst_norm if result.all_stable else None,
        "worst_norm_case": _case(result.worst_norm_case),
        "worst_tracking_error": result.worst_tracking_error,
        "worst_tracking_case": _case(result.worst_tracking_case),
        "worst_peak_force": result.worst_peak_force,
        "units": {"worst_peak_force": units.force.unit},
    }


def analysis_markdown(doc: dict, units: Units, name: str) -> list[str]:
    """Return the report.md lines of the analysis section (``name``: the delivered controller)."""
    lines = ["## Beyond the paper", ""]
    lines += _passivity_lines(doc["passivity"], units, name)
    lines += saturation_lines(doc["saturation"], units, doc.get("anti_windup"))
    if doc["reduction"]:
        lines += reduction_lines(doc["reduction"], units)
    if doc["sampling"]:
        lines += _sampling_lines(doc["sampling"], units)
    if doc["uncertainty"]:
        lines += uncertainty_lines(doc["uncertainty"], units)
    if doc["files"]:
        lines += ["Files: " + ", ".join(f"`{name}`" for name in doc["files"]) + ".", ""]
    for name in doc["plots"]:
        lines += [f"![{ANALYSIS_PLOTS[name]}]({name})", ""]
    return lines


def _verdict(p: dict, units: Units) -> str:
    minimum = f"{value(p['min_real'], units.admittance, 3)} at {frequency(p['at_frequency'])}"
    if p["passive"]:
        return "**passive** (Re Y(jw) >= 0 at every frequency)"
    if not p["stable"]:
        return "**not passive**: unstable"
    bands = ", ".join(f"{number(lo)} to {number(hi)}" for lo, hi in p["negative_bands"])
    return f"**not passive**: Re Y < 0 for w in [{bands}] rad/s, minimum {minimum}"


def _passivity_lines(doc: dict, units: Units, name: str) -> list[str]:
    lines = ["### Coupled stability (passivity of F_ext -> link velocity)", ""]
    lines.append(f"- {name}: {_verdict(doc['hinf'], units)}.")
    baseline = doc["baseline"]
    lines.append(
        f"- passivity-based baseline: {_verdict(baseline, units)}."
        if baseline
        else "- passivity-based baseline: not available for this target."
    )
    return [*lines, "", f"Method: {doc['hinf']['method']}.", ""]


def saturation_lines(
    doc: dict, units: Units, anti_windup: dict | None = None, where: str = ""
) -> list[str]:
    clipped, linear, force = doc["clipped"], doc["linear"], units.force
    word = units.force_word
    if doc["diverged"]:
        head = (
            f"The motor {word} saturates at {value(doc['max_force'], force)} from "
            f"{duration(doc['first_saturation'])}, and **the clipped loop diverges**: while "
            f"the {word} is clipped the controller runs open loop, and its state grows "
            "without bound (windup)"
            + (
                "; with anti-windup it does not."
                if anti_windup and not anti_windup["diverged"]
                else ". Raise weights.control for a gentler controller, or set "
                "implementation.anti_windup (continuous designs and design: discretize)."
            )
        )
    elif doc["saturated"]:
        head = (
            f"The motor {word} saturates at {value(doc['max_force'], force)} for "
            f"{duration(doc['saturated_time'])} in total (first at "
            f"{duration(doc['first_saturation'])}, last until "
            f"{duration(doc['last_saturation'])}; in the clipped loop the controller's "
            f"command, before the clip, reaches {value(doc['peak_command'], force)})."
        )
    else:
        head = f"The motor {word} stays within {value(doc['max_force'], force)}: no saturation."
    return [
        f"### Saturation (motor {word} clipped at its maximum{where})",
        "",
        head,
        "",
        *_rows(
            ("linear", "clipped") + (("clipped, anti-windup",) if anti_windup else ()),
            [linear, clipped] + ([anti_windup["clipped"]] if anti_windup else []),
            word,
            force,
        ),
        *(
            [
                "Anti-windup (implementation.anti_windup): the controller's state is driven by "
                "the applied force while clipped (observer form; controller.h's seahinf_step "
                "then takes u_applied).",
                "",
            ]
            if anti_windup
            else []
        ),
    ]


def _rows(
    columns: tuple[str, ...], metrics: list[dict | None], word: str, force: Quantity
) -> list[str]:
    """The saturation table: one column per step (linear, clipped, with anti-windup); a step
    that diverged (None) reads "diverges"."""

    def row(name: str, show: Callable[[dict], str]) -> str:
        cells = [show(m) if m is not None else "diverges" for m in metrics]
        return f"| {name} | " + " | ".join(cells) + " |"

    return [
        f"| metric | {' | '.join(columns)} |",
        "|---" * (len(columns) + 1) + "|",
        row("max tracking error", lambda m: percent(m["max_tracking_error"])),
        row("overshoot", lambda m: percent(m["overshoot"])),
        row("settling time", lambda m: duration(m["settling_time"])),
        row(f"peak motor {word}", lambda m: value(m["peak_force"], force)),
        "",
    ]


def reduction_lines(doc: dict, units: Units) -> list[str]:
    """Return the report.md table of every order (a discrete controller's needs no rate)."""
    rated = doc["orders"][-1]["required_loop_rate"] is not None
    lines = [
        "### Order reduction",
        "",
        f"Selected order **{doc['selected_order']}**"
        + (
            f" (smallest with norm within {number(doc['tolerance'])} x full)"
            if doc["tolerance"]
            else ""
        )
        + f". {doc['method']}; unstable poles kept: {doc['unstable_poles_kept']}.",
        "",
        f"| order | stable | norm | / full | F_ext -> z norm | max tracking error | "
        f"peak {units.force_word} |" + (" loop rate needed |" if rated else ""),
        "|---|---|---|---|---|---|---|" + ("---|" if rated else ""),
    ]
    for row in doc["orders"]:
        if row["stable"]:
            lines.append(
                f"| {row['order']} | yes | {gain(row['norm'])} | {number(row['norm_ratio'])} | "
                f"{gain(row['noise_free_norm'])} | {percent(row['max_tracking_error'])} | "
                f"{value(row['peak_force'], units.force)} |"
                + (f" {rate(row['required_loop_rate'])} |" if rated else "")
            )
        else:
            lines.append(f"| {row['order']} | NO | - | - | - | - | - |" + (" - |" if rated else ""))
    return [*lines, ""]


def _sampling_lines(doc: dict, units: Units) -> list[str]:
    lines = [
        "### Sampled controller",
        "",
        f"Order-{doc['controller_order']} controller discretized by {doc['method']} at "
        f"{rate(doc['rate'])}, closed around the zero-order-hold sampled SEA with "
        f"{doc['computation_delay']} sample(s) of computation delay: "
        + ("**stable**" if doc["stable"] else "**UNSTABLE**")
        + f" (spectral radius {doc['spectral_radius']:.8g}). The controller's fastest pole "
        f"needs {rate(doc['required_rate'])}.",
        "",
    ]
    if doc["warning"]:
        lines += [f"**Warning**: {doc['warning']}", ""]
    lines += _implementable_lines(doc.get("implementable"))
    step = doc["step"]
    if step:
        lines += [
            "Sampled step, read at the samples (the table of the loop at its rate reads it "
            f"between them too): max tracking error {percent(step['max_tracking_error'])}, "
            f"overshoot {percent(step['overshoot'])}, peak {units.force_word} "
            f"{value(step['peak_force'], units.force)}.",
            "",
        ]
    return lines


def _implementable_lines(doc: dict | None) -> list[str]:
    if doc is None:
        return []
    where = (
        f"**{rate(doc['rate'])}**" + (f" (fails at {rate(doc['failing_rate'])})"
                                      if doc["failing_rate"] else "")
        if doc["rate"] is not None
        else f"none up to {rate(doc['searched_up_to'])}"
    )  # fmt: skip
    return [
        f"Implementable rate ({doc['method']}, {doc['computation_delay']} sample(s) of "
        f"computation delay, max tracking error within {percent(doc['max_tracking_error'])}): "
        f"{where}.",
        "",
    ]


def uncertainty_lines(doc: dict, units: Units, where: str = "") -> list[str]:
    tolerances = ", ".join(f"{name} +-{percent(tol)}" for name, tol in doc["tolerances"].items())
    worst = doc["worst_norm"]
    worst_norm = "infinite (unstable case)" if worst is None else gain(worst)
    lines = [
        f"### Parameter uncertainty{where}",
        "",
        f"Tolerances: {tolerances or 'none'}; {doc['cases']} actuators "
        f"({doc['corners']} corners of the box, the rest seeded random draws).",
        "",
        "| worst case | value | actuator (factor on nominal) |",
        "|---|---|---|",
        f"| stable | {doc['stable_cases']} of {doc['cases']} | |",
        f"| closed-loop norm (gamma) | {worst_norm} | {_factors(doc['worst_norm_case'])} |",
    ]
    if doc["worst_tracking_error"] is not None:
        lines.append(
            f"| max tracking error | {percent(doc['worst_tracking_error'])} | "
            f"{_factors(doc['worst_tracking_case'])} |"
        )
        lines.append(
            f"| peak motor {units.force_word} | {value(doc['worst_peak_force'], units.force)} | |"
        )
    return [*lines, ""]


def _factors(case: dict | None) -> str:
    if not case or not case["factors"]:
        return "nominal"
    return ", ".join(f"{name} x{number(f, 3)}" for name, f in case["factors"].items())
