"""The output folder of ``seahinf sweep``: ``sweep.json``, ``sweep.md`` and ``sweep.png``."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from sea_hinf.analysis.sweep import SweepPoint, SweepResult
from sea_hinf.outputs.documents import number, percent

SIDES = (("hinf", "H-infinity"), ("baseline", "passivity-based"))
PASSIVE_SIDE = ("passive", "passive design")
"""The third controller, in sweeps of a spec that sets ``synthesis.passive``."""


FILES = ("sweep.json", "sweep.md", "sweep.png")
"""The files of a sweep folder."""


ACTUATOR_FIELD = "spring_damping"
"""The one swept field that is the actuator's (``--spring-damping``), not the target's."""


def swept_field(name: str) -> str:
    """The swept field in words: ``target stiffness`` or ``actuator spring_damping``."""
    return f"actuator {name}" if name == ACTUATOR_FIELD else f"target {name}"


def sides(passive: bool) -> tuple[tuple[str, str], ...]:
    """Return the (key, label) of each controller a sweep holds."""
    return SIDES + ((PASSIVE_SIDE,) if passive else ())


def sweep_document(result: SweepResult) -> dict:
    """Return the sweep as plain data (no timestamps: equal inputs give equal files)."""
    units = result.spec.units
    return {
        "spec": result.spec.name,
        "parameters": list(result.parameters),
        "units": {
            **{p: result.unit(p) for p in result.parameters},
            "spring_stiffness": units.stiffness.unit,
            "peak_force": units.force.unit,
        },
        "spring_stiffness": result.spec.sea.spring_stiffness,
        "max_tracking_error": result.max_error,
        "renders": "H-infinity: verified design, spec requirements met and max tracking error "
        "<= max_tracking_error; baseline: available, stable, max tracking error <= "
        "max_tracking_error, peak force within requirements.max_peak_force"
        + (
            "; passive design: found, verified by its exact test, stable, max tracking error "
            "<= max_tracking_error, peak force within requirements.max_peak_force"
            if result.has_passive
            else ""
        ),
        "passive": result.spec.synthesis.passive if result.has_passive else None,
        "largest_rendered": [
            {
                "at": dict(limit.others),
                "hinf": limit.hinf,
                "baseline": limit.baseline,
                **({"passive": limit.passive} if result.has_passive else {}),
            }
            for limit in result.limits
        ],
        "points": [
            {
                "value": p.value,
                "setting": dict(p.setting),
                "hinf": dataclasses.asdict(p.hinf),
                "baseline": dataclasses.asdict(p.baseline),
                **({"passive": dataclasses.asdict(p.passive)} if p.passive else {}),
            }
            for p in result.points
        ],
    }


def sweep_markdown(doc: dict) -> str:
    """Return ``sweep.md``: the table of both controllers at every grid point.

    Rows come in numeric order (the document's); each distinct reason a controller was
    unavailable is given once, below the table, with the values it applies to.
    """
    units, names = doc["units"], doc["parameters"]
    first = names[0]
    force_unit = units["peak_force"]
    lines = [
        f"# Sweep of {' and '.join(swept_field(n) for n in names)} (`{doc['spec']}`)",
        "",
        f"Spring stiffness of the actuator: {number(doc['spring_stiffness'])} "
        f"{units['spring_stiffness']}. A controller *renders* a target when: {doc['renders']} "
        f"(max_tracking_error = {percent(doc['max_tracking_error'])}).",
        "",
    ]
    passive = doc["passive"] is not None
    described = (("hinf", "H-infinity"), ("baseline", "the passivity-based baseline"))
    described += (PASSIVE_SIDE,) if passive else ()
    for limit in doc["largest_rendered"]:
        where = "".join(f" at {p} {number(v)} {units[p]}" for p, v in limit["at"].items())
        for key, label in described:
            if first == ACTUATOR_FIELD:  # the damper is a means, not a target to render
                dampings = [number(p["setting"][first]) for p in doc["points"] if p[key]["renders"]]
                shown = ", ".join(dampings) + f" {units[first]}" if dampings else "none swept"
                lines.append(f"- {first} with which {label} renders the target: **{shown}**")
                continue
            lines.append(
                f"- Largest {first} rendered by {label}{where}: "
                f"**{_value(limit[key], units[first])}**"
            )
    header = " | ".join(f"{p} ({units[p]})" for p in names)
    lines += [
        "",
        f"| {header} | H-inf gamma | H-inf max error | H-inf peak force | H-inf renders "
        "| baseline max error | baseline peak force | baseline renders |"
        + (
            " passive norm | passive max error | passive peak force | passive renders |"
            if passive
            else ""
        ),
        "|" + "---|" * (len(names) + 7 + 4 * passive),
    ]
    reasons: dict[tuple[str, str], list[str]] = {}
    for point in doc["points"]:
        h, b = point["hinf"], point["baseline"]
        values = " | ".join(number(v) for v in point["setting"].values())
        lines.append(
            f"| {values} | {_num(h['gamma'])} | {percent(h['max_tracking_error'])} | "
            f"{_force(h['peak_force'], force_unit)} | {_yes(h)} | "
            f"{percent(b['max_tracking_error'])} | {_force(b['peak_force'], force_unit)} | "
            f"{_yes(b)} |" + (_passive_cells(point["passive"], force_unit) if passive else "")
        )
        for key, label in sides(passive):
            if point[key]["reason"]:
                reason = _generic(point[key]["reason"], point["setting"])
                where = ", ".join(f"{p} {number(v)}" for p, v in point["setting"].items())
                reasons.setdefault((label, reason), []).append(where)
    if reasons:
        lines += ["", "Unavailable:", ""]
        lines += [
            f"- {label} unavailable at {_listed(at)}: {reason}"
            for (label, reason), at in reasons.items()
        ]
    lines += ["", "![gamma, tracking error and peak force against the swept value](sweep.png)", ""]
    return "\n".join(lines)


def write_sweep_files(result: SweepResult, folder: Path) -> dict:
    """Write sweep.json, sweep.md and sweep.png into the empty ``folder``; return the data."""
    doc = sweep_document(result)
    (folder / "sweep.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    (folder / "sweep.md").write_text(sweep_markdown(doc), encoding="utf-8")
    plot_sweep(result, folder / "sweep.png")
    return doc


def plot_sweep(result: SweepResult, path: Path) -> Path:
    """Plot gamma, max tracking error (with its bound) and peak force against the x axis.

    A 2-D sweep draws one curve per setting of the other parameters (line styles of one
    controller share its colour, markers tell the settings apart). The passive curve's
    legend names its objective: with ``passive_objective: step`` its weighted norm is not
    what was minimized, so it is not comparable to H-infinity's gamma. A stiffness sweep
    marks the series spring's stiffness, the bound on what a passive design can render
    (and the bound lines reach it).
    """
    from sea_hinf.outputs.plots import Trace, plot_panels

    units = result.spec.units
    rows = _rows(result)
    x = np.array(sorted({p.value for p in result.points}))
    first = result.parameter
    spring = result.spec.sea.spring_stiffness
    marks = [(spring, f"spring k = {spring:g} {units.stiffness.unit}")]
    marks = marks if first == "stiffness" else []
    damping = result.spec.actuator.spring_damping  # a damper parallel to the spring, if any
    swept = "spring_damping" in result.parameters
    damper = f", spring damping {damping:g} {units.damping.unit}" if damping and not swept else ""
    names = dict(sides(result.has_passive))
    if result.has_passive:
        names["passive"] = (
            f"{names['passive']} ({result.spec.synthesis.passive_objective} objective)"
        )
    gamma, error, force = [], [], []
    for others, points in rows.items():
        tag = ", ".join(f"{p} {v:g}" for p, v in others)
        px = np.array([p.value for p in points])
        for side, label in names.items():
            text = f"{label} ({tag})" if tag else label
            error.append(Trace(px, _series(points, side, "max_tracking_error", 100), text, side))
            force.append(Trace(px, _series(points, side, "peak_force"), text, side))
            if side != "baseline":  # the baseline minimizes no norm
                gamma.append(Trace(px, _series(points, side, "gamma"), text, side))
    span = np.array([x[0], max([x[-1]] + [value for value, _ in marks])])
    bound = f"render bound {percent(result.max_error)}"
    limit = result.spec.requirements.max_peak_force
    error.append(Trace(span, np.full(2, result.max_error * 100), bound, "limit"))
    force.append(Trace(span, np.full(2, limit), "force limit", "limit"))
    return plot_panels(
        [
            ("gamma (verified norm)", gamma, True),
            ("max tracking error (%)", error, True),
            (f"peak motor {units.force_word} ({units.force.unit})", force, False),
        ],
        f"{swept_field(first)} ({result.unit(first)})",
        f"{result.spec.name}: sweep of {' and '.join(map(swept_field, result.parameters))}"
        + damper,
        path,
        vlines=marks,
        log_x=_log_spaced(x),
    )


def _log_spaced(values: np.ndarray) -> bool:
    """Whether the x values are a ratio apart and not a step apart (a ``:log`` range)."""
    if len(values) < 3 or np.any(values <= 0):
        return False
    return bool(np.ptp(np.diff(np.log(values))) < 1e-9 and np.ptp(np.diff(values)) > 1e-9)


def _rows(result: SweepResult) -> dict[tuple, list[SweepPoint]]:
    rows: dict[tuple, list[SweepPoint]] = {}
    for point in result.points:
        rows.setdefault(point.others, []).append(point)
    return rows


def _series(points: list[SweepPoint], side: str, field: str, scale: float = 1.0) -> np.ndarray:
    values = [getattr(getattr(p, side), field) if getattr(p, side) else None for p in points]
    return np.array([np.nan if v is None else v * scale for v in values])


def _generic(reason: str, setting: dict) -> str:
    """Return ``reason`` with the point's own values named (``k_des = <stiffness>``).

    So that one reason that differs only in the swept value is listed once.
    """
    for parameter, value in setting.items():
        for text in {f"{value:g}", number(value)}:
            reason = reason.replace(f" {text} ", f" <{parameter}> ")
    return reason


def _listed(values: list[str]) -> str:
    if len(values) <= 6:
        return "; ".join(values)
    return f"{len(values)} points ({values[0]} to {values[-1]})"


def _value(value: float | None, unit: str) -> str:
    return "none of the swept values" if value is None else f"{number(value)} {unit}"


def _num(value: float | None) -> str:
    return "-" if value is None else number(value)


def _force(value: float | None, unit: str) -> str:
    return "-" if value is None else f"{number(value)} {unit}"


def _yes(point: dict) -> str:
    if not point["available"]:
        return "unavailable"
    return "yes" if point["renders"] else "no"


def _passive_cells(point: dict, force_unit: str) -> str:
    """Return the passive design's cells of one table row (norm, error, force, verdict)."""
    return (
        f" {_num(point['gamma'])} | {percent(point['max_tracking_error'])} | "
        f"{_force(point['peak_force'], force_unit)} | {_yes(point)} |"
    )
