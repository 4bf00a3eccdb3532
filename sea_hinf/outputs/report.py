"""``report.json`` (machine-readable) and ``report.md`` (for people) of one design.

The JSON holds no timestamps or timings, so equal specs give byte-identical files.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sea_hinf.analysis.timing import SAMPLES_PER_MODE, fastest_pole, required_loop_rate
from sea_hinf.outputs.analysis_report import (
    analysis_document,
    analysis_markdown,
)
from sea_hinf.outputs.coupled_report import (
    coupled_document,
    coupled_markdown,
    margins_document,
    margins_markdown,
    rate_coupling_document,
    rate_coupling_markdown,
    sampled_margins_document,
)
from sea_hinf.outputs.documents import (
    as_text,
    duration,
    gain,
    metrics_document,
    number,
    percent,
    poles_document,
    value,
)
from sea_hinf.outputs.passive_report import (
    HINF_NAME,
    delivered_name,
    passive_document,
    passive_markdown,
    passive_timing,
)
from sea_hinf.outputs.rate_report import (
    passivity_at_rate_lines,
    rate_analysis_lines,
    rate_documents,
)
from sea_hinf.outputs.sampled_report import (
    discrete_controller,
    discrete_verification,
    encoder_lines,
    encoder_noise,
    physical_row,
    rcond_row,
    route_lines,
    routes_document,
    timing_sentence,
)
from sea_hinf.quantities import Units, units_for
from sea_hinf.results import Design
from sea_hinf.spec_fields import DEFAULT_DRIFT_RATE

PLOTS = {
    "step.png": "Step response of the link position against the desired model (Figs. 5-7)",
    "force.png": "Motor force during the step (Fig. 8)",
    "impedance.png": "Rendered impedance (F_ext over the matched signal) against the desired one",
    "sigma.png": "Largest singular value of the weighted closed loop against gamma",
    "coupled.png": "Stiffest wall survived against environment mass (stable below the curves)",
    "passivity_at_rate.png": "Smallest eigenvalue of He G, the admittance as it runs (>= 0: "
    "passive)",
}
STEP_PLOTS = ("step.png", "force.png")
"""The paper's figures, shown right after the step's metrics."""
FREQUENCY_PLOTS = ("impedance.png", "sigma.png")
VOLATILE = ("passive_timing",)
"""Report keys left out of report.json, which equal specs must reproduce byte for byte."""


def build_report(design: Design, plots: bool = True) -> dict:
    """Return everything a user needs to trust the design, as plain data.

    ``plots=False``: the report lists no plots (they were not written).
    """
    spec, syn, ev = design.spec, design.synthesis, design.evaluation
    controller_poles = design.controller.poles()
    closed_poles = syn.closed_loop.poles()
    physical_poles = ev.loop.poles()
    discrete = syn.sample_time is not None  # z-plane poles: _discrete_verification
    return {
        "name": spec.name,
        "actuator_kind": spec.actuator.kind,
        "units": spec.units.as_map(),
        "spec": spec.echo(),
        "plant": {
            "order": design.plant.system.order,
            "states": list(design.plant.system.states),
            "inputs": list(design.plant.system.inputs),
            "outputs": list(design.plant.system.outputs),
            "sensors": list(design.plant.sensors),
            "sensor_noise": design.plant.noise.tolist(),
            "regularization": "sensor-noise inputs n_i scaled by sensor_noise make D21 "
            "full row rank (the literal problem of the paper is singular)",
        },
        "synthesis": {
            "method": f"gamma bisection on SLICOT {'SB10DD' if discrete else 'SB10FD'}, "
            "state-balanced plant (then with measurements scaled to unit noise where it "
            "failed)",
            "gamma_lower": syn.gamma_lower,
            "gamma_lower_evidence": syn.lower_evidence,
            "gamma_upper": syn.gamma_upper,
            "gamma_upper_evidence": syn.upper_evidence,
            "controller_source": syn.source,
            "gamma_design": syn.gamma_design,
            "backoff": spec.synthesis.backoff,
            "attempts": len(syn.attempts),
            "rcond": syn.rcond,
            "cross_check": None
            if syn.cross_check is None
            else {
                "noise_factor": syn.cross_check.noise_factor,
                "norm": syn.cross_check.norm,
                "consistent_with_lower": syn.cross_check.consistent,
                "meaning": "verified norm, on this plant, of the controller designed for "
                "noise_factor times noisier sensors; it is an upper bound on the optimum, "
                "so it must not fall below gamma_lower (if it did, SB10FD's refusals were "
                "numerical and the bracket was searched again below it)",
            },
            "trace": [
                {"gamma": a.gamma, "verdict": a.verdict.value, "detail": a.detail, "norm": a.norm}
                for a in syn.attempts
            ],
        },
        "verification": {
            "method": "closed loop formed on the unscaled plant; H-infinity norm by SLICOT "
            "AB13DD on an equilibrated realization, independent of SB10FD",
            "closed_loop_stable": syn.closed_loop.is_stable(),
            "closed_loop_max_real_pole": float(np.max(closed_poles.real)),
            "norm": syn.norm,
            "norm_within_gamma": bool(syn.norm <= syn.gamma_design),
            "noise_free_norm": syn.noise_free_norm,
            "physical_loop_stable": ev.loop.is_stable(),
            "physical_loop_max_real_pole": float(np.max(physical_poles.real)),
        }
        if not discrete
        else discrete_verification(design),
        "controller": {
            "order": design.controller.order,
            "inputs": [n.removeprefix("y_") for n in design.controller.inputs],
            "outputs": ["u"],
            "poles": poles_document(controller_poles),
            "stable": design.controller.is_stable(),
            "fastest_pole": fastest_pole(controller_poles),
            "required_loop_rate": required_loop_rate(controller_poles),
            "loop_rate_rule": f"{SAMPLES_PER_MODE:g} samples per period of the fastest mode",
            "encoder_noise": encoder_noise(design),
        }
        if not discrete
        else discrete_controller(design),
        "closed_loop": {"poles": None if discrete else poles_document(physical_poles)},
        "delivered": delivered_name(design),  # what "hinf" keys below describe
        "passive": passive_document(design),
        "passive_timing": passive_timing(design),
        "routes_at_rate": routes_document(design),
        "step": {"amplitude": spec.simulation.step, **metrics_document(ev.metrics, spec.units)},
        "requirements": {
            "met": design.requirements_met,
            "checks": [check.as_dict() for check in design.checks],
        },
        **_coupled_documents(design),
        **rate_documents(design),
        "analysis": analysis_document(
            design.analysis, spec.units, plots, spec.implementation.c_header
        )
        if design.analysis is not None
        else None,
        "plots": [name for name in PLOTS if plots and _drawn(design, name)],
    }


def _coupled_documents(design: Design) -> dict:
    analysis, units = design.analysis, design.spec.units
    at_rate = margins_at_rate = None
    runs, base = design.running, design.baseline_running
    if runs is not None:  # the loop that runs, and the baseline at its rate
        at_rate = {
            **rate_coupling_document(runs.coupling, units),
            "baseline": rate_coupling_document(base.coupling, units) if base else None,
        }
        impl = design.spec.implementation
        timing = (1.0 / impl.control_rate_hz, impl.computation_delay)
        margins_at_rate = {
            "hinf": sampled_margins_document(runs.margins, *timing),
            "baseline": sampled_margins_document(base.margins, *timing) if base else None,
        }
    if analysis is None:
        return {"coupled_stability": at_rate, "margins": margins_at_rate}
    hinf, base = analysis.safety, analysis.baseline_safety
    return {
        "coupled_stability": {
            **coupled_document(hinf.coupled, units),
            "baseline": coupled_document(base.coupled, units) if base is not None else None,
            "at_rate": at_rate,
        },
        "margins": {
            "hinf": margins_document(hinf.margins),
            "baseline": margins_document(base.margins) if base is not None else None,
            "at_rate": margins_at_rate,
        },
    }


def _drawn(design: Design, name: str) -> bool:
    """True when ``name`` is drawn for ``design`` (with plots on)."""
    if name == "coupled.png":
        return design.analysis is not None or design.running is not None
    return name != "passivity_at_rate.png" or design.running is not None


def requirements_markdown(requirements: dict) -> list[str]:
    """Return the lines of the requirements table (measured, limit, verdict per check)."""
    verdict = "all met" if requirements["met"] else "**MISSED**"
    lines = ["## Requirements", "", f"Verdict: {verdict}.", ""]
    lines += ["| requirement | measured | limit | result |", "|---|---|---|---|"]
    for check in requirements["checks"]:
        measured, limit = (_check_value(v, check) for v in (check["measured"], check["limit"]))
        result = "pass" if check["passed"] else "**FAIL**"
        lines.append(f"| {check['name']} | {measured} | {limit} | {result} |")
    details = [f"- {c['name']}: {c['detail']}." for c in requirements["checks"] if c["detail"]]
    return [*lines, "", *details, *([""] if details else [])]


def _check_value(amount: float | bool | None, check: dict) -> str:
    """Return a measured value or a limit as the rest of the report shows that quantity."""
    if check["kind"] == "property":
        return "yes" if amount else "no"
    if amount is None:
        return "infinite" if check.get("unbounded") else "none"
    if check["name"] == "max_gamma":
        return gain(amount)
    if check["unit"] == "1":
        return percent(amount)
    return duration(amount) if check["unit"] == "s" else f"{number(amount)} {check['unit']}"


def write_report(report: dict, folder: Path) -> str:
    """Write ``report.json`` and ``report.md`` into ``folder`` (timings: markdown only).

    Returns the markdown, which the HTML report is made of (rendered once).
    """
    document = {key: item for key, item in report.items() if key not in VOLATILE}
    (folder / "report.json").write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
    markdown = render_markdown(report)
    (folder / "report.md").write_text(markdown, encoding="utf-8")
    return markdown


def _cross_check_row(check: dict | None) -> list[str]:
    if check is None:
        return []
    if check["norm"] is None:
        value = "did not stabilize this plant"
    else:
        verdict = "consistent" if check["consistent_with_lower"] else "bracket searched again"
        value = f"{gain(check['norm'])} ({verdict})"
    return [f"| lower-bound check: {check['noise_factor']:g}x noisier design's norm | {value} |"]


def render_markdown(report: dict) -> str:
    """Return the report for people: verification, the paper's step figures, then the rest."""
    syn, ver, ctl, step = (report[k] for k in ("synthesis", "verification", "controller", "step"))
    spec = report["spec"]
    units = units_for(report["actuator_kind"])
    target = spec["target"]
    admittance = target.get("stiffness") == 0  # matched on the link velocity
    target_text = (
        f"1/({target['mass']:g} s² + {target['damping']:g} s + {target['stiffness']:g})"
        if target.get("stiffness") is not None
        else f"num {target['numerator']} / den {target['denominator']}"
    )
    if admittance:  # the residual stiffness b r the drift rate leaves (README, zero stiffness)
        drift = target["drift_rate"] or DEFAULT_DRIFT_RATE
        target_text += (
            f"; stiffness 0, matched as the admittance Y_des(s) = 1/({target['mass']:g} s + "
            f"{target['damping']:g}) (F_ext to link velocity, {units.admittance.unit}), on "
            f"q' + r q with drift rate r = {drift:g} 1/s: a residual stiffness b r = "
            f"{value(target['damping'] * drift, units.stiffness)}"
        )
    final, final_label = (
        (units.velocity, "desired final velocity") if admittance
        else (units.position, "desired static deflection")
    )  # fmt: skip
    verdict = "verified" if ver["closed_loop_stable"] and ver["norm_within_gamma"] else "FAILED"
    force = f"{units.force_word} ({units.force.unit})"
    lines = [
        f"# Design `{report['name']}`",
        "",
        as_text(spec.get("description") or ""),
        "",
        f"Desired impedance P_des(s) = {target_text}"
        + (
            "."
            if admittance
            else f" (F_ext to link {units.position_word}, {units.compliance.unit})."
        ),
        "",
        "## Verification" + (" (unconstrained H-infinity optimum)" if report["passive"] else ""),
        "",
        "| check | value |",
        "|---|---|",
        f"| optimal gamma bracket | [{gain(syn['gamma_lower'])}, {gain(syn['gamma_upper'])}] |",
        f"| lower end rests on | {syn['gamma_lower_evidence']} |",
        f"| upper end rests on | {syn['gamma_upper_evidence']} |",
        f"| design gamma (back-off {percent(syn['backoff'])}) | {gain(syn['gamma_design'])} |",
        f"| verified closed-loop H-inf norm (AB13DD) | {gain(ver['norm'])} |",
        f"| norm <= design gamma | {'yes' if ver['norm_within_gamma'] else 'NO'} |",
        f"| noise-free channel F_ext -> z norm | {gain(ver['noise_free_norm'])} |",
        f"| generalized closed loop stable | {'yes' if ver['closed_loop_stable'] else 'NO'} |",
        physical_row(ver),
        f"| sensor noise (regularization) | {report['plant']['sensor_noise']} |",
        rcond_row(syn["rcond"]),
        f"| gamma attempts | {syn['attempts']} |",
        *_cross_check_row(syn["cross_check"]),
        "",
        f"Verdict: **{verdict}**. {ver['method']}.",
        "",
        *passive_markdown(report.get("passive"), report.get("passive_timing"), units),
        "## Controller",
        "",
        f"Order {ctl['order']}, inputs {', '.join(ctl['inputs'])}, output u, motor {force}. "
        + timing_sentence(ctl),
        "Matrices: `controller.json`, `controller.npz`, `controller.mat`"
        + "".join(f", `{name}`" for name in ctl.get("files", []))
        + ".",
        *encoder_lines(ctl["encoder_noise"], units),
        *route_lines(report.get("routes_at_rate"), units),
        "",
        f"## {value(step['amplitude'], units.force)} step in F_ext (paper Figs. 5 to 8)",
        "",
        "| metric | value |",
        "|---|---|",
        f"| {final_label} | {value(step['desired_deflection'], final)} |",
        f"| {'error at the end of the run' if admittance else 'steady-state error'} | "
        f"{percent(step['steady_state_error'])} |",
        f"| max tracking error / {final_label} | {percent(step['max_tracking_error'])} |",
        *_slow_mode_rows(step, report["spec"]["simulation"]["duration"]),
        f"| overshoot | {percent(step['overshoot'])} |",
        f"| settling time | {duration(step['settling_time'])} |",
        f"| peak motor {units.force_word} | {value(step['peak_force'], units.force)} "
        f"({percent(step['peak_force_share_of_max'])} of max) |",
        "",
        *_plot_lines([n for n in report["plots"] if n in STEP_PLOTS], PLOTS),
        *requirements_markdown(report["requirements"]),
        *_safety_lines(report, units),
        *_analysis_lines(report, units),
        *(["## Frequency responses", ""] if set(report["plots"]) & set(FREQUENCY_PLOTS) else []),
        *_plot_lines([n for n in report["plots"] if n in FREQUENCY_PLOTS], PLOTS),
    ]
    lines = [units.words(line) for line in lines]  # a rotary SEA's says torque and inertia
    lines += ["## Spec (resolved, defaults included)", "", "```json", json.dumps(spec, indent=2),
              "```", ""]  # fmt: skip
    return "\n".join(lines)


VERIFIED_SAMPLED = (
    "The loop that runs is stable against the whole class (the test above), as "
    "`synthesis.passive: environment` asks: this is the sampled H-infinity design, verified "
    "against the class, not constrained by it (a sampled design constrained by the class is "
    "not built yet; without this verdict the design fails). Its margins at the rate are held "
    "to a safe design's floors unless the spec sets them (see Requirements)."
)


def _safety_lines(report: dict, units: Units) -> list[str]:
    coupled, margins = report.get("coupled_stability"), report.get("margins")
    if coupled is None:
        return []
    lines = ["## Safe to touch?", ""]
    name = _delivered(report)
    if coupled.get("time_domain") == "sampled":
        lines += rate_coupling_markdown(coupled, units, name)
        if report["spec"]["synthesis"]["passive"] == "environment":
            lines += [VERIFIED_SAMPLED, ""]
        if margins:
            lines += margins_markdown(margins["hinf"], margins["baseline"], name, at_rate=True)
        lines += passivity_at_rate_lines(report, name)
        lines += _plot_lines([n for n in report["plots"] if n == "passivity_at_rate.png"], PLOTS)
        if "coupled.png" in report["plots"]:
            lines += [f"![{PLOTS['coupled.png']}](coupled.png)", ""]
        return lines
    lines += coupled_markdown(coupled, coupled["baseline"], units, name)
    if coupled.get("at_rate"):
        lines += rate_coupling_markdown(coupled["at_rate"], units, f"{name}, discretized,")
    lines += margins_markdown(margins["hinf"], margins["baseline"], name)
    if margins.get("at_rate"):
        timed = margins["at_rate"]
        lines += margins_markdown(timed["hinf"], timed["baseline"], f"{name}, discretized",
                                  at_rate=True)  # fmt: skip
    lines += passivity_at_rate_lines(report, f"{name}, discretized")
    lines += _plot_lines([n for n in report["plots"] if n == "passivity_at_rate.png"], PLOTS)
    if "coupled.png" in report["plots"]:
        lines += [f"![{PLOTS['coupled.png']}](coupled.png)", ""]
    return lines


def _analysis_lines(report: dict, units: Units) -> list[str]:
    """The continuous loop's analyses (none for a sampled design), then the loop that runs."""
    lines = []
    if report.get("analysis"):
        lines = analysis_markdown(report["analysis"], units, _delivered(report))
    return lines + rate_analysis_lines(report, units)


def _delivered(report: dict) -> str:
    """The delivered controller's name (reports written before it was recorded: H-infinity)."""
    return report.get("delivered", HINF_NAME)


def _plot_lines(names: list[str], captions: dict[str, str]) -> list[str]:
    lines = []
    for name in names:
        if name in captions:
            lines += [f"![{captions[name]}]({name})", ""]
    return lines


def _slow_mode_rows(step: dict, run: float) -> list[str]:
    """The error after the run, when the slowest mode outlasts the run (it may hide there)."""
    slowest = step.get("slowest_time_constant")
    if slowest is None or slowest <= run / 5:
        return []
    return [
        f"| slowest mode's time constant (the run is {duration(run)}) | {duration(slowest)} |",
        f"| max tracking error after the run | {percent(step['error_after_run'])} |",
    ]
