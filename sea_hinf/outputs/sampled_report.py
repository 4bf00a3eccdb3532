"""The report's lines about the controller as it will run: discrete designs and encoders.

:mod:`sea_hinf.outputs.report` calls these for a design of ``implementation.design:
sampled`` (spectral radii instead of real parts of poles, the sample time and the delay)
and, for any design run at a control rate, for the encoders' force noise.
"""

from __future__ import annotations

import dataclasses
import math

from sea_hinf.outputs.analysis_report import HEADER_FILE, REDUCED_FILE
from sea_hinf.outputs.documents import duration, frequency, gain, number, percent, rate, value
from sea_hinf.quantities import Units
from sea_hinf.results import Design


def discrete_verification(design: Design) -> dict:
    """The verification of a discrete design: spectral radii instead of real parts."""
    syn, loop = design.synthesis, design.evaluation.loop
    return {
        "method": "closed loop formed on the unscaled sampled plant; discrete H-infinity norm "
        "(over the unit circle) by SLICOT AB13DD on an equilibrated realization, independent "
        "of SB10DD",
        "time_domain": "discrete",
        "closed_loop_stable": syn.closed_loop.is_stable(),
        "closed_loop_spectral_radius": syn.closed_loop.spectral_radius(),
        "norm": syn.norm,
        "norm_within_gamma": bool(syn.norm <= syn.gamma_design),
        "noise_free_norm": syn.noise_free_norm,
        "physical_loop_stable": loop.is_stable(),
        "physical_loop_spectral_radius": loop.spectral_radius(),
        "physical_loop": "the continuous SEA with ZOH, sampler and computation delay, "
        "closed by the discrete controller; the step is simulated between the samples",
    }


def discrete_controller(design: Design) -> dict:
    """The discrete controller's timing, and what is analyzed in the loop that runs."""
    syn = design.synthesis
    return {
        "order": syn.controller.order,
        "inputs": [n.removeprefix("y_") for n in syn.controller.inputs],
        "outputs": ["u"],
        "time_domain": "discrete",
        "sample_time": syn.sample_time,
        "loop_rate": 1.0 / syn.sample_time,
        "computation_delay": syn.computation_delay,
        "stable": syn.controller.is_stable(),
        "spectral_radius": syn.controller.spectral_radius(),
        "encoder_noise": encoder_noise(design),
        "files": ([REDUCED_FILE] if reduced(design) else [])
        + ([HEADER_FILE] if design.spec.implementation.c_header else []),
        "analyzed_at_rate": "coupled stability, the margins, passivity, saturation, the "
        "spec's uncertainty and a requested reduction, each in the loop that runs",
    }


def reduced(design: Design) -> bool:
    """True when a sampled design runs a reduced controller (below its full order)."""
    reduction = design.rate_reduction
    return reduction is not None and reduction.selected.order < reduction.orders[-1].order


def physical_row(ver: dict) -> str:
    """Return the verification row of the physical loop (spectral radius when sampled)."""
    stable = "yes" if ver["physical_loop_stable"] else "NO"
    if ver.get("time_domain") == "discrete":
        radius = ver["physical_loop_spectral_radius"]
        return f"| sampled physical loop stable (spectral radius) | {stable} ({number(radius)}) |"
    pole = ver["physical_loop_max_real_pole"]
    return f"| physical loop stable (slowest pole) | {stable} (Re = {number(pole)} 1/s) |"


def rcond_row(rcond: dict) -> str:
    if "z_riccati" in rcond:
        return (
            f"| SB10DD rcond (X, Z Riccati) | {rcond['x_riccati']:.3g}, {rcond['z_riccati']:.3g} |"
        )
    return f"| SB10FD rcond (X, Y Riccati) | {rcond['x_riccati']:.3g}, {rcond['y_riccati']:.3g} |"


def timing_sentence(ctl: dict) -> str:
    if ctl.get("time_domain") == "discrete":
        return (
            f"Discrete, run at **{rate(ctl['loop_rate'])}** (sample time "
            f"{duration(ctl['sample_time'])}), u[k] applied {ctl['computation_delay']} "
            f"sample(s) after y[k] is read. Analyzed as it runs: {ctl['analyzed_at_rate']}."
        )
    return (
        f"Fastest pole {frequency(ctl['fastest_pole'])}: run it at "
        f"**{rate(ctl['required_loop_rate'])}** or faster ({ctl['loop_rate_rule']})."
    )


def encoder_noise(design: Design) -> dict | None:
    """The force noise of the encoders' quantization on the controller that will run."""
    noise = design.encoder_noise
    if noise is None:
        return None
    return {
        "sensors": list(noise.sensors),
        "resolution": noise.resolution.tolist(),
        "rms_force": noise.rms_force if math.isfinite(noise.rms_force) else None,
        "unbounded": not math.isfinite(noise.rms_force),
        "force_per_count": noise.force_per_count.tolist(),
        "max_force": design.spec.sea.max_force,
        "meaning": "applied-force noise from quantization (white, uniform on one count) "
        "through the sampled loop; force_per_count is the force step of one count at once",
    }


NOISE_WARNING = 0.1
"""Share of ``max_force`` above which the encoders' RMS force noise is warned about."""


def encoder_lines(doc: dict | None, units: Units) -> list[str]:
    if doc is None:
        return []
    steps = ", ".join(
        f"{value(f, units.force)} per count of {name}"
        for name, f in zip(doc["sensors"], doc["force_per_count"], strict=True)
    )
    if doc["unbounded"]:
        return [
            "",
            f"Encoder quantization: motor {units.force_word} noise **unbounded**: a pole of "
            "the loop that runs lies within 1e-5 of the unit circle and nearly integrates "
            f"the quantization error ({steps}). Bound it with requirements.max_force_noise_rms "
            "(it fails), or make the loop better damped.",
        ]
    lines = [
        "",
        f"Encoder quantization: motor {units.force_word} noise "
        f"{value(doc['rms_force'], units.force)} RMS (max_force "
        f"{value(doc['max_force'], units.force)}); {steps}.",
    ]
    if doc["rms_force"] > NOISE_WARNING * doc["max_force"]:
        lines += [
            "",
            f"**Warning**: the encoders' quantization alone moves the motor "
            f"{units.force_word} by {percent(doc['rms_force'] / doc['max_force'])} of max_force "
            "RMS. Bound it with requirements.max_force_noise_rms, or use finer encoders, a "
            "larger synthesis.sensor_noise (a gentler controller) or a lower control rate.",
        ]
    return lines


ROUTE_LABELS = {
    "discretized": "continuous design, discretized",
    "sampled": "designed at the rate (design: sampled)",
}


def routes_document(design: Design) -> dict | None:
    """Both routes at the control rate, in the same sampled loop (None without a rate)."""
    if not design.routes:
        return None
    impl = design.spec.implementation
    return {
        "rate": impl.control_rate_hz,
        "computation_delay": impl.computation_delay,
        "discretization": impl.discretization,
        "loop": "the continuous SEA with ZOH, sampler and computation delay, closed by the "
        "discrete controller; the step simulated between the samples",
        "routes": {name: dataclasses.asdict(point) for name, point in design.routes},
    }


def route_lines(doc: dict | None, units: Units) -> list[str]:
    """One table row per route (``seahinf sweep --rate`` draws them against the rate)."""
    if doc is None:
        return []
    lines = [
        "",
        f"At {rate(doc['rate'])} with {doc['computation_delay']} sample(s) of delay "
        f"({doc['loop']}; the continuous design by {doc['discretization']}):",
        "",
        "| route | spectral radius | max tracking error | peak force | gamma |",
        "|---|---|---|---|---|",
    ]
    for name, p in doc["routes"].items():
        if not p["available"]:
            lines.append(f"| {ROUTE_LABELS[name]} | unavailable: {p['reason']} | - | - | - |")
            continue
        stable = "" if p["spectral_radius"] < 1.0 else " (UNSTABLE)"
        force = "-" if p["peak_force"] is None else value(p["peak_force"], units.force)
        lines.append(
            f"| {ROUTE_LABELS[name]} | {number(p['spectral_radius'], 5)}{stable} | "
            f"{percent(p['max_tracking_error'])} | {force} | {gain(p['gamma'])} |"
        )
    return lines
