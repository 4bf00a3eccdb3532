"""The ``analysis`` section of ``report.json`` and ``report.md``: what the paper leaves open.

Coupled stability (passivity), saturation, and, as the spec configures them, order
reduction, the sampled controller and parameter tolerances (see
:mod:`sea_hinf.analysis.assessment`).
"""

from __future__ import annotations

from sea_hinf.analysis.assessment import Assessment
from sea_hinf.analysis.discretization import SamplingResult
from sea_hinf.analysis.passivity import PassivityResult
from sea_hinf.analysis.reduction import ReductionResult
from sea_hinf.analysis.saturation import SaturationResult
from sea_hinf.analysis.timing import required_loop_rate
from sea_hinf.analysis.uncertainty import Perturbation, UncertaintyResult
from sea_hinf.outputs.report import metrics_document

ANALYSIS_PLOTS = {
    "passivity.png": "Re Y(jw) of the admittance F_ext -> link velocity (>= 0: passive)",
    "saturation.png": "Step with the motor force clipped at max_force against the linear one",
    "sampled.png": "Step with the discretized controller in the sampled loop",
}
REDUCED_FILE = "reduced_controller.json"
DISCRETE_FILE = "discrete_controller.json"
HEADER_FILE = "controller.h"


def analysis_document(analysis: Assessment, plots: bool = True) -> dict:
    """Return the analyses as plain data (JSON-safe: an infinite norm is None)."""
    files = [REDUCED_FILE] if analysis.reduction is not None else []
    if analysis.sampling is not None:
        files.append(DISCRETE_FILE)
    return {
        "passivity": {
            "hinf": passivity_document(analysis.passivity),
            "baseline": passivity_document(analysis.baseline_passivity)
            if analysis.baseline_passivity is not None
            else None,
        },
        "saturation": _saturation(analysis.saturation),
        "reduction": _reduction(analysis.reduction) if analysis.reduction else None,
        "sampling": _sampling(analysis.sampling) if analysis.sampling else None,
        "uncertainty": _uncertainty(analysis.uncertainty) if analysis.uncertainty else None,
        "files": files,
        "plots": [
            name
            for name in ANALYSIS_PLOTS
            if plots and (name != "sampled.png" or _has_sampled_step(analysis))
        ],
    }


def _has_sampled_step(analysis: Assessment) -> bool:
    return analysis.sampling is not None and analysis.sampling.response is not None


def passivity_document(result: PassivityResult) -> dict:
    """Return a passivity verdict as plain data."""
    return {
        "passive": result.passive,
        "stable": result.stable,
        "min_real": result.min_real,
        "at_frequency_rad_s": result.at_frequency,
        "crossings_rad_s": list(result.crossings),
        "negative_bands_rad_s": [list(band) for band in result.negative_bands],
        "method": result.method,
    }


def _saturation(result: SaturationResult) -> dict:
    return {
        "max_force_N": result.max_force,
        "saturated": result.saturated,
        "saturated_time_s": result.saturated_time,
        "first_saturation_s": result.first_saturation,
        "last_saturation_s": result.last_saturation,
        "peak_command_N": result.peak_command,
        "tracking_error_increase": result.degradation,
        "clipped": metrics_document(result.clipped),
        "linear": metrics_document(result.linear),
    }


def _reduction(result: ReductionResult) -> dict:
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
                "fastest_pole_rad_s": row.fastest_pole,
                "required_loop_rate_Hz": required_loop_rate(row.controller.poles()),
                "max_tracking_error": row.metrics.max_tracking_error if row.metrics else None,
                "peak_force_N": row.metrics.peak_force if row.metrics else None,
            }
            for row in result.orders
        ],
    }


def _sampling(result: SamplingResult) -> dict:
    return {
        "rate_Hz": result.rate_hz,
        "method": result.method,
        "controller_order": result.controller.order,
        "stable": result.stable,
        "spectral_radius": result.spectral_radius,
        "required_rate_Hz": result.required_rate_hz,
        "too_slow": result.too_slow,
        "warning": result.warning,
        "simulated_duration_s": result.simulated_duration,
        "step": metrics_document(result.metrics) if result.metrics else None,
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


def _uncertainty(result: UncertaintyResult) -> dict:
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
        "worst_peak_force_N": result.worst_peak_force,
    }


def analysis_markdown(doc: dict) -> list[str]:
    """Return the report.md lines of the analysis section."""
    lines = ["## Beyond the paper", ""]
    lines += _passivity_lines(doc["passivity"])
    lines += _saturation_lines(doc["saturation"])
    if doc["reduction"]:
        lines += _reduction_lines(doc["reduction"])
    if doc["sampling"]:
        lines += _sampling_lines(doc["sampling"])
    if doc["uncertainty"]:
        lines += _uncertainty_lines(doc["uncertainty"])
    if doc["files"]:
        lines += ["Files: " + ", ".join(f"`{name}`" for name in doc["files"]) + ".", ""]
    for name in doc["plots"]:
        lines += [f"![{ANALYSIS_PLOTS[name]}]({name})", ""]
    return lines


def _verdict(p: dict) -> str:
    if p["passive"]:
        return (
            f"**passive** (min Re Y = {p['min_real']:.3g} (m/s)/N at "
            f"{p['at_frequency_rad_s']:.4g} rad/s)"
        )
    if not p["stable"]:
        return "**not passive**: unstable"
    bands = ", ".join(f"{lo:.4g} to {hi:.4g}" for lo, hi in p["negative_bands_rad_s"])
    return (
        f"**not passive**: Re Y < 0 for w in [{bands}] rad/s, minimum "
        f"{p['min_real']:.3g} (m/s)/N at {p['at_frequency_rad_s']:.4g} rad/s"
    )


def _passivity_lines(doc: dict) -> list[str]:
    lines = ["### Coupled stability (passivity of F_ext -> link velocity)", ""]
    lines.append(f"- H-infinity: {_verdict(doc['hinf'])}.")
    baseline = doc["baseline"]
    lines.append(
        f"- passivity-based baseline: {_verdict(baseline)}."
        if baseline
        else "- passivity-based baseline: not available for this target."
    )
    return [*lines, "", f"Method: {doc['hinf']['method']}.", ""]


def _saturation_lines(doc: dict) -> list[str]:
    clipped, linear = doc["clipped"], doc["linear"]
    if doc["saturated"]:
        head = (
            f"The motor force saturates at {doc['max_force_N']:g} N for "
            f"{doc['saturated_time_s'] * 1e3:.3g} ms in total (first at "
            f"{doc['first_saturation_s'] * 1e3:.3g} ms, last until "
            f"{doc['last_saturation_s'] * 1e3:.3g} ms; the controller asks for up to "
            f"{doc['peak_command_N']:.4g} N)."
        )
    else:
        head = f"The motor force stays within {doc['max_force_N']:g} N: no saturation."
    return [
        "### Saturation (motor force clipped at max_force)",
        "",
        head,
        "",
        "| metric | linear | clipped |",
        "|---|---|---|",
        f"| max tracking error | {linear['max_tracking_error'] * 100:.3g} % | "
        f"{clipped['max_tracking_error'] * 100:.3g} % |",
        f"| overshoot | {linear['overshoot'] * 100:.3g} % | {clipped['overshoot'] * 100:.3g} % |",
        f"| settling time | {_ms(linear['settling_time_s'])} | {_ms(clipped['settling_time_s'])} |",
        f"| peak motor force | {linear['peak_force_N']:.4g} N | {clipped['peak_force_N']:.4g} N |",
        "",
    ]


def _reduction_lines(doc: dict) -> list[str]:
    lines = [
        "### Order reduction",
        "",
        f"Selected order **{doc['selected_order']}**"
        + (f" (smallest with norm within {doc['tolerance']:g} x full)" if doc["tolerance"] else "")
        + f". {doc['method']}; unstable poles kept: {doc['unstable_poles_kept']}.",
        "",
        "| order | stable | norm | / full | F_ext -> z norm | max tracking error | "
        "peak force | loop rate needed |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in doc["orders"]:
        if row["stable"]:
            lines.append(
                f"| {row['order']} | yes | {row['norm']:.4g} | {row['norm_ratio']:.3g} | "
                f"{row['noise_free_norm']:.4g} | {row['max_tracking_error'] * 100:.3g} % | "
                f"{row['peak_force_N']:.3g} N | {row['required_loop_rate_Hz']:.3g} Hz |"
            )
        else:
            lines.append(f"| {row['order']} | NO | - | - | - | - | - | - |")
    return [*lines, ""]


def _sampling_lines(doc: dict) -> list[str]:
    lines = [
        "### Sampled controller",
        "",
        f"Order-{doc['controller_order']} controller discretized by {doc['method']} at "
        f"{doc['rate_Hz']:.6g} Hz, closed around the zero-order-hold sampled SEA: "
        + ("**stable**" if doc["stable"] else "**UNSTABLE**")
        + f" (spectral radius {doc['spectral_radius']:.8g}). The controller's fastest pole "
        f"needs {doc['required_rate_Hz']:.4g} Hz.",
        "",
    ]
    if doc["warning"]:
        lines += [f"**Warning**: {doc['warning']}", ""]
    step = doc["step"]
    if step:
        lines += [
            f"Sampled step: max tracking error {step['max_tracking_error'] * 100:.3g} %, "
            f"overshoot {step['overshoot'] * 100:.3g} %, peak force {step['peak_force_N']:.4g} N.",
            "",
        ]
    return lines


def _uncertainty_lines(doc: dict) -> list[str]:
    tolerances = ", ".join(f"{name} +-{tol * 100:g} %" for name, tol in doc["tolerances"].items())
    worst_norm = (
        "infinite (unstable case)" if doc["worst_norm"] is None else f"{doc['worst_norm']:.4g}"
    )
    lines = [
        "### Parameter uncertainty",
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
            f"| max tracking error | {doc['worst_tracking_error'] * 100:.3g} % | "
            f"{_factors(doc['worst_tracking_case'])} |"
        )
        lines.append(f"| peak motor force | {doc['worst_peak_force_N']:.4g} N | |")
    return [*lines, ""]


def _factors(case: dict | None) -> str:
    if not case or not case["factors"]:
        return "nominal"
    return ", ".join(f"{name} x{f:.3g}" for name, f in case["factors"].items())


def _ms(seconds: float | None) -> str:
    return "not settled" if seconds is None else f"{seconds * 1e3:.4g} ms"
