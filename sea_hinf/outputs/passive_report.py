"""The passive design's part of a report: its verdicts and the price of passivity.

With ``synthesis.passive`` the delivered controller is the passive (or class-coupled-stable)
design of :mod:`sea_hinf.passive_design`; the unconstrained H-infinity optimum is still
designed, and this section puts the two side by side.
"""

from __future__ import annotations

from sea_hinf.analysis.timing import fastest_pole
from sea_hinf.analysis.uncertainty import BoxSafety
from sea_hinf.loop import Evaluation
from sea_hinf.lti import Lti
from sea_hinf.outputs.documents import frequency, gain, number, percent, value
from sea_hinf.quantities import Units
from sea_hinf.results import Design

MODE_WORDS = {
    "passive": "passive (admittance F_ext -> link velocity positive real)",
    "coupled": "coupled-stable for the spec's environment class",
}
HINF_NAME = "H-infinity"
"""What readers call the delivered controller without ``synthesis.passive``."""
DELIVERED_NAMES = {"passive": "passive design", "coupled": "coupled-stable design"}
"""What readers call the delivered controller, per passive design mode."""


def delivered_name(design: Design) -> str:
    """Return the name every reader gives the delivered controller (report, plots, CLI).

    With ``synthesis.passive`` the delivered controller (and what the analyses, margins,
    coupled-stability tables and plots describe) is the passive design, not H-infinity.
    """
    return HINF_NAME if design.passive is None else DELIVERED_NAMES[design.passive.mode]


def delivered_role(design: Design) -> str:
    """Return the plot style role of the delivered controller (``plots.STYLES``)."""
    return "hinf" if design.passive is None else "passive"


def controller_column(controller: Lti, norm: float, evaluation: Evaluation) -> dict:
    """Return one column of the price-of-passivity table (also read by compare and sweep)."""
    metrics = evaluation.metrics
    return {
        "weighted_norm": norm,
        "max_tracking_error": metrics.max_tracking_error,
        "peak_force": metrics.peak_force,
        "order": controller.order,
        "fastest_pole": fastest_pole(controller.poles()),
    }


def passive_document(design: Design) -> dict | None:
    """Return the passive design's verdicts and price (None without ``synthesis.passive``).

    No timings: report.json stays byte-identical for equal specs (see :func:`passive_timing`).
    """
    passive = design.passive
    if passive is None:
        return None
    syn = design.synthesis
    test = passive.passivity
    return {
        "mode": passive.mode,
        "objective": passive.objective,
        "sensors": list(passive.sensors),
        "method": "stable Youla parameter on a fixed basis around an observer controller, "
        "cone program (Clarabel) on frequency and time grids, cutting planes until the exact "
        "test passes (sea_hinf.passive_design)",
        "verified": passive.verified,
        "positive_real": test.passive,
        "min_real": test.min_real,
        "min_real_frequency": test.at_frequency,
        "coupled_stable": passive.coupled.stable,
        "rounds": passive.rounds,
        "grid_points": passive.grid_points,
        "box": _box_document(passive.box),
        "price": {
            "passive": controller_column(passive.controller, passive.weighted_norm,
                                         passive.evaluation),
            "unconstrained": controller_column(syn.controller, syn.norm, design.unconstrained),
        },
    }  # fmt: skip


def passive_timing(design: Design) -> dict | None:
    """Return the passive design's seconds (markdown only: they change from run to run)."""
    if design.passive is None:
        return None
    return {"solver": design.passive.solver_time, "total": design.passive.total_time}


PRICE_ROWS = (
    ("verified weighted H-inf norm (AB13DD)", "weighted_norm"),
    ("max tracking error / desired deflection", "max_tracking_error"),
    ("peak motor force", "peak_force"),
    ("controller order", "order"),
    ("fastest controller pole", "fastest_pole"),
)


def passive_markdown(document: dict | None, timing: dict | None, units: Units) -> list[str]:
    """Return the "Passive design" and "Price of passivity" sections of report.md."""
    if document is None:
        return []
    verdict = "verified" if document["verified"] else "NOT verified"
    name = DELIVERED_NAMES[document["mode"]]
    lines = [
        f"## {name.capitalize()} (delivered)",
        "",
        f"Mode: {MODE_WORDS[document['mode']]}; objective: {document['objective']}; "
        f"sensors {', '.join(document['sensors'])}. Verdict: **{verdict}**.",
        "",
        "| check | value |",
        "|---|---|",
        f"| exact positive-real test | {'passes' if document['positive_real'] else 'FAILS'} "
        f"(min Re Y = {number(document['min_real'], 3)} at "
        f"{frequency(document['min_real_frequency'])}) |",
        f"| stable for the environment class | {'yes' if document['coupled_stable'] else 'NO'} |",
        *_box_rows(document.get("box")),
        f"| cone programs solved (cutting-plane rounds) | {document['rounds']} |",
        f"| frequencies constrained in the last round | {document['grid_points']} |",
    ]
    if timing is not None:
        per_round = timing["total"] / max(document["rounds"], 1)
        lines.append(f"| time: solver / whole design | {timing['solver']:.2f} s / "
                     f"{timing['total']:.2f} s ({per_round:.2f} s a round) |")  # fmt: skip
    lines += ["", f"Method: {document['method']}.", "", "## Price of passivity", ""]
    lines += [f"| | {name} (delivered) | unconstrained H-infinity |", "|---|---|---|"]
    price = document["price"]
    for label, key in PRICE_ROWS:
        lines.append(f"| {label} | {price_cell(price['passive'], key, units)} | "
                     f"{price_cell(price['unconstrained'], key, units)} |")  # fmt: skip
    return [*lines, ""]


def price_cell(column: dict, key: str, units: Units) -> str:
    """Return one cell of the price table, formatted as the rest of the report."""
    amount = column[key]
    if key == "weighted_norm":
        return gain(amount)
    if key == "max_tracking_error":
        return percent(amount)
    if key == "peak_force":
        return value(amount, units.force)
    if key == "fastest_pole":
        return frequency(amount)
    return str(amount)


def _box_document(box: BoxSafety | None) -> dict | None:
    if box is None:
        return None
    return {
        "tolerances": box.tolerances,
        "cases": box.cases,
        "stable": box.stable,
        "passive": box.passive,
        "first_unstable": box.unstable,
        "first_not_passive": box.not_passive,
        "method": "every point of {1 - t, 1, 1 + t} per parameter, the same controller, "
        "poles and the exact positive-real test",
    }


def _box_rows(box: dict | None) -> list[str]:
    """The box rows: the nominal verdicts promise nothing off the nominal actuator."""
    if box is None:
        return []
    where = ", ".join(f"{name} +-{100 * t:g} %" for name, t in box["tolerances"].items())
    return [
        f"| stable over {where} | {box['stable']} of {box['cases']} actuators |",
        f"| passive over the same | {box['passive']} of {box['cases']} actuators |",
    ]
