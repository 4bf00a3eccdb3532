"""The output folder of ``seahinf compare``: the paper's benchmark (Figs. 5 to 8).

Layout of ``OUT/`` (written as a whole, atomically)::

    comparison.md / .csv / .json   metrics of both controllers in every case
    comparison.html                comparison.md as one page, the plots embedded
    summary.png                    link position of every case side by side
    summary_force.png              motor force of every case side by side
    <name>/                        one folder per spec: the full ``synth`` output of the
                                   H-infinity design (controller files, report, plots)
                                   plus compare_step.png (Figs. 5-7) and
                                   compare_force.png (Fig. 8)

The JSON holds no timestamps, so equal specs give equal files.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from sea_hinf.outputs.analysis_report import passivity_document
from sea_hinf.outputs.comparison_plots import (
    BASELINE_LABEL,
    HINF_LABEL,
    PASSIVE_LABEL,
    write_case_plots,
    write_summary_plots,
)
from sea_hinf.outputs.controller_files import FORMATS, write_controller
from sea_hinf.outputs.coupled_report import coupled_document, margins_document
from sea_hinf.outputs.design_files import write_design_files
from sea_hinf.outputs.documents import duration, gain, metrics_document, percent, value
from sea_hinf.outputs.rate_comparison import rate_comparison_document, render_rate_lines
from sea_hinf.quantities import units_for
from sea_hinf.results import Comparison
from sea_hinf.spec import Spec

if TYPE_CHECKING:  # type names only: plots import matplotlib, which loads slowly
    from sea_hinf.analysis.safety import LoopSafety
    from sea_hinf.errors import DesignError

SUMMARY_PLOTS = ("summary.png", "summary_force.png")
FILES = ("comparison.json", "comparison.csv", "comparison.md", "comparison.html", *SUMMARY_PLOTS)
"""The files of a comparison folder beside its cases' folders."""
CASE_PLOTS = ("compare_step.png", "compare_force.png")
PASSIVE_FOLDER = "passive"
"""Sub-folder of a case with the passive controller's matrices (``compare --passive``)."""
CSV_FIELDS = (
    "case",
    "target",
    "controller",
    "status",
    "max_tracking_error_pct",
    "overshoot_pct",
    "settling_time_ms",
    "steady_state_error_pct",
    "peak_force",
    "force_unit",
    "peak_force_share_pct",
    "passive",
    "coupled_stable",
    "delay_margin_ms",
    "note",
)


def write_comparison_files(
    comparisons: Sequence[Comparison], folder: Path, plots: bool = True, split_plots: bool = False
) -> dict:
    """Write the whole comparison (layout above) into the empty ``folder``; return the JSON.

    ``plots=False`` leaves out every PNG (and the Markdown links to them); ``split_plots``
    as in :func:`~sea_hinf.outputs.design_files.write_design_files`.
    """
    from sea_hinf.outputs.html import write_html_report

    document = build_comparison_document(comparisons)
    drawn = [c for c, case in zip(comparisons, document["cases"], strict=True) if _drawn(case)]
    for comparison in comparisons:
        case = folder / comparison.spec.name
        case.mkdir()
        if comparison.design is not None:
            write_design_files(comparison.design, case, plots, split_plots)
        if comparison.passive is not None:  # the third controller's matrices, beside
            (case / PASSIVE_FOLDER).mkdir()
            write_controller(comparison.passive.controller, comparison.spec, case / PASSIVE_FOLDER)
        if plots and comparison in drawn:
            write_case_plots(comparison, case)
    if plots and drawn:
        write_summary_plots(drawn, folder)
    (folder / "comparison.json").write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
    write_metrics_csv(document, folder / "comparison.csv")
    markdown = render_comparison_markdown(document, plots)
    (folder / "comparison.md").write_text(markdown, encoding="utf-8")
    embedded = {*SUMMARY_PLOTS, *(f"{c.spec.name}/{p}" for c in comparisons for p in CASE_PLOTS)}
    write_html_report(markdown, folder, "comparison.html", frozenset(embedded))  # embeds plots
    return document


def build_comparison_document(comparisons: Sequence[Comparison]) -> dict:
    """Return every case's metrics for both controllers as plain data."""
    return {
        "metrics": {
            "max_tracking_error": "max |q - q_des| over the run / desired static deflection",
            "overshoot": "peak of q above its final value / final value",
            "settling_time": "time after which q stays in the settling band of its final "
            "value (null: not settled within the simulated time)",
            "steady_state_error": "(q_final - q_des_final) / q_des_final, from DC gains",
            "peak_force_share_of_max": "max |u| / actuator max_force",
            "passive": "the admittance F_ext -> link velocity is positive real (stable and "
            "Re Y(jw) >= 0): the loop stays stable against any passive environment",
            "coupled_stable": "stable against every environment of the spec's class "
            "(mass-damper-spring at the link; exact in stiffness, sampled in mass and damping)",
            "delay_margin": "smallest loop delay at the motor force that destabilizes the loop",
        },
        "cases": [_case_document(c) for c in comparisons],
    }


def _case_document(comparison: Comparison) -> dict:
    spec = comparison.spec
    return {
        "name": spec.name,
        "target": spec.target.label(),
        "actuator_kind": spec.actuator.kind,
        "target_static_stiffness": spec.target.static_stiffness(),
        "spring_stiffness": spec.sea.spring_stiffness,
        "max_force": spec.sea.max_force,
        "step": spec.simulation.step,
        "units": spec.units.as_map(),
        "settling_band": spec.simulation.settling_band,
        "hinf": _hinf_document(comparison),
        "baseline": _baseline_document(comparison),
        "passive": _passive_document(comparison) if comparison.passive_asked else None,
        "at_rate": rate_comparison_document(comparison.at_rate, spec.units)
        if comparison.at_rate is not None
        else None,
    }


def _hinf_document(comparison: Comparison) -> dict:
    design = comparison.design
    if design is None:
        return _failure_document("failed", comparison.hinf_error)
    syn = design.synthesis
    return {
        "status": "ok",
        "controller_order": design.controller.order,
        "sensors": list(design.plant.sensors),
        "gamma_design": syn.gamma_design,
        "verified_norm": syn.norm,
        "closed_loop_stable": design.evaluation.loop.is_stable(),
        **_safety_documents(comparison.hinf_safety, design.spec),
        "step": metrics_document(design.evaluation.metrics, design.spec.units),
    }


def _passive_document(comparison: Comparison) -> dict:
    passive = comparison.passive
    if passive is None:
        return _failure_document("failed", comparison.passive_error)
    return {
        "status": "ok",
        "mode": passive.mode,
        "objective": passive.objective,
        "verified": passive.verified,
        "controller_order": passive.controller.order,
        "files": [f"{PASSIVE_FOLDER}/{name}" for name in FORMATS],
        "sensors": list(passive.sensors),
        "verified_norm": passive.weighted_norm,
        "rounds": passive.rounds,
        "closed_loop_stable": passive.evaluation.loop.is_stable(),
        **_safety_documents(comparison.passive_safety, comparison.spec),
        "step": metrics_document(passive.evaluation.metrics, comparison.spec.units),
    }


def _drawn(case: dict) -> bool:
    """True when a controller of the case was designed: its step is plotted (a case with
    none has no plots and no panel in the summary: there is nothing to draw)."""
    return any(side["status"] == "ok" for side, _ in _sides(case))


def _sides(case: dict) -> list[tuple[dict, str]]:
    """Return each controller of a case document and its label, the passive one if asked."""
    keys = (("hinf", HINF_LABEL), ("baseline", BASELINE_LABEL), ("passive", PASSIVE_LABEL))
    return [(case[key], label) for key, label in keys if case.get(key) is not None]


def _baseline_document(comparison: Comparison) -> dict:
    baseline = comparison.baseline
    if baseline is None:
        return _failure_document("unavailable", comparison.baseline_error)
    gains = baseline.gains
    return {
        "status": "ok",
        "controller_order": 0,
        "sensors": [name.removeprefix("y_") for name in baseline.controller.inputs],
        "gains": {
            "inertia_ratio": comparison.spec.baseline.inertia_ratio,
            "B_theta": gains.inertia,
            "torque_gain": gains.torque_gain,
            "K_theta": gains.stiffness,
            "D_theta": gains.damping,
            "damping_rule": gains.damping_rule,
        },
        "closed_loop_stable": baseline.evaluation.loop.is_stable(),
        **_safety_documents(comparison.baseline_safety, comparison.spec),
        "step": metrics_document(baseline.evaluation.metrics, comparison.spec.units),
    }


def _safety_documents(safety: LoopSafety | None, spec: Spec) -> dict:
    if safety is None:
        return {"passivity": None, "coupled_stability": None, "margins": None}
    return {
        "passivity": passivity_document(safety.passivity, spec.units),
        "coupled_stability": coupled_document(safety.coupled, spec.units),
        "margins": margins_document(safety.margins),
    }


def _failure_document(status: str, error: DesignError | None) -> dict:
    return {
        "status": status,
        "reason": error.message if error else "",
        "hint": error.hint if error else "",
    }


def metric_rows(document: dict) -> list[dict]:
    """Return one table row per case and controller, in display units (%, ms, N)."""
    rows = []
    for case in document["cases"]:
        for side, label in _sides(case):
            row = dict.fromkeys(CSV_FIELDS, "")
            row.update(case=case["name"], target=case["target"], controller=label)
            row["status"] = side["status"]
            if side["status"] != "ok":
                row["note"] = side["reason"]
                rows.append(row)
                continue
            step = side["step"]
            settling = step["settling_time"]
            row.update(
                max_tracking_error_pct=_percent(step["max_tracking_error"]),
                overshoot_pct=_percent(step["overshoot"]),
                settling_time_ms="" if settling is None else f"{settling * 1e3:.1f}",
                steady_state_error_pct=_percent(step["steady_state_error"]),
                peak_force=f"{step['peak_force']:.2f}",
                force_unit=step["units"]["peak_force"],
                peak_force_share_pct=f"{step['peak_force_share_of_max'] * 100:.1f}",
                passive=_yes_no(side["passivity"], "passive"),
                coupled_stable=_yes_no(side["coupled_stability"], "stable"),
                delay_margin_ms=_delay(side["margins"]),
                note="" if side["closed_loop_stable"] else "closed loop UNSTABLE",
            )
            rows.append(row)
    return rows


def _yes_no(document: dict | None, key: str) -> str:
    if document is None:
        return ""
    return "yes" if document[key] else "no"


def _delay(margins: dict | None) -> str:
    if margins is None:
        return ""
    delay = margins["delay_margin"]
    return "inf" if delay is None else f"{delay * 1e3:.3g}"


def _percent(value: float) -> str:
    text = f"{value * 100:.2f}"
    return "0.00" if text == "-0.00" else text  # a rounding residue is no sign


def write_metrics_csv(document: dict, path: Path) -> None:
    """Write :func:`metric_rows` as CSV (%, ms, N; an empty settling time: not settled)."""
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=CSV_FIELDS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(metric_rows(document))


def render_metrics_table(document: dict) -> str:
    """Return the metrics as a Markdown table (also used for the README's headline).

    Numbers as every report prints them (:mod:`sea_hinf.outputs.documents`); the CSV keeps
    fixed decimals for spreadsheets.
    """
    lines = [
        "| case | target P_des | controller | max error | overshoot | settling time "
        "| steady-state error | peak force | passive | coupled-stable | delay margin |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for case in document["cases"]:
        units = units_for(case["actuator_kind"])
        for side, label in _sides(case):
            head = f"| {case['name']} | {case['target']} | {label} "
            if side["status"] != "ok":
                lines.append(f"{head}| {side['status']}: {side['reason']} | | | | | | | |")
                continue
            step, margins = side["step"], side["margins"]
            delay = "" if margins is None else duration(margins["delay_margin"], "none")
            lines.append(
                f"{head}| {percent(step['max_tracking_error'])} | {percent(step['overshoot'])} "
                f"| {duration(step['settling_time'], 'not settled')} "
                f"| {percent(step['steady_state_error'])} "
                f"| {value(step['peak_force'], units.force)} "
                f"({percent(step['peak_force_share_of_max'])} of max) "
                f"| {_yes_no(side['passivity'], 'passive')} "
                f"| {_yes_no(side['coupled_stability'], 'stable')} | {delay} |"
            )
    return "\n".join(lines)


def render_comparison_markdown(document: dict, plots: bool = True) -> str:
    """Return the comparison for people: figure, table, definitions, per-case links."""
    figures = [
        "![Link position of every case](summary.png)",
        "",
        "![Motor force of every case](summary_force.png)",
        "",
    ]
    lines = [
        "# H-infinity model matching against passivity-based impedance control",
        "",
        "Step of the external force on each spec's SEA, both controllers closed around "
        "the same noise-free model (the paper's Figs. 5 to 8).",
        "",
        *(figures if plots and any(map(_drawn, document["cases"])) else []),
        render_metrics_table(document),
        "",
        "Definitions: " + "; ".join(f"{k}: {v}" for k, v in document["metrics"].items()) + ".",
        "",
        "## Cases",
        "",
    ]
    for case in document["cases"]:
        lines += [f"### `{case['name']}`: P_des = {case['target']}", ""]
        hinf, base = case["hinf"], case["baseline"]
        if hinf["status"] == "ok":
            lines.append(
                f"- {HINF_LABEL}: order {hinf['controller_order']}, sensors "
                f"{', '.join(hinf['sensors'])}, verified norm {gain(hinf['verified_norm'])} "
                f"(design gamma {gain(hinf['gamma_design'])}); full design in "
                f"[`{case['name']}/report.md`]({case['name']}/report.md)."
            )
        else:
            lines.append(f"- {HINF_LABEL}: failed: {hinf['reason']} (hint: {hinf['hint']}).")
        if base["status"] == "ok":
            g, units = base["gains"], units_for(case["actuator_kind"])
            lines.append(
                f"- {BASELINE_LABEL}: static feedback over {', '.join(base['sensors'])}; "
                f"B_theta = {value(g['B_theta'], units.mass)} (ratio {g['inertia_ratio']:g}), "
                f"K_theta = {value(g['K_theta'], units.stiffness, 5)}, "
                f"D_theta = {value(g['D_theta'], units.damping, 5)} ({g['damping_rule']})."
            )
        else:
            lines.append(f"- {BASELINE_LABEL}: unavailable: {base['reason']}.")
        lines += _passive_lines(case.get("passive"))
        lines.append("")
        if plots and not _drawn(case):
            lines += ["No plots: no controller of this case was designed.", ""]
        elif plots:
            lines += [
                f"![Step response]({case['name']}/compare_step.png)",
                f"![Motor force]({case['name']}/compare_force.png)",
                "",
            ]
    lines += render_rate_lines(document["cases"])
    return "\n".join(lines)


def _passive_lines(passive: dict | None) -> list[str]:
    """Return the passive controller's line of a case (none when it was not asked for)."""
    if passive is None:
        return []
    if passive["status"] != "ok":
        return [f"- {PASSIVE_LABEL}: failed: {passive['reason']} (hint: {passive['hint']})."]
    verdict = "verified" if passive["verified"] else "NOT verified"
    return [
        f"- {PASSIVE_LABEL}: mode {passive['mode']} ({verdict} by the exact test), objective "
        f"{passive['objective']}, order {passive['controller_order']}, sensors "
        f"{', '.join(passive['sensors'])}, verified norm {gain(passive['verified_norm'])}, "
        f"{passive['rounds']} cone programs. Matrices: "
        + ", ".join(f"`{name}`" for name in passive["files"])
        + "."
    ]
