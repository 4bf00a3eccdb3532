"""The output folder of ``seahinf tune``: ``tuned.yaml``, ``tune.json``, ``tune.md``, ``front.png``.

Written from a finished :class:`~sea_hinf.tuning.TuneResult` (the best trial's full ``synth``
folder beside them is written by :func:`sea_hinf.outputs.design_files.write_design_files`).
``tuned.yaml`` is the spec as read with the knobs found, headed by a comment that says how
they were found, so that ``seahinf synth tuned.yaml`` gives the best trial's design.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import yaml

from sea_hinf.outputs.documents import number, percent
from sea_hinf.quantities import Units
from sea_hinf.results import TuneResult
from sea_hinf.tune_spec import tuned_data

FILES = ("tuned.yaml", "tune.json", "tune.md", "front.png")
METRICS = ("max_tracking_error", "peak_force", "gamma", "force_noise")


def tune_document(result: TuneResult) -> dict:
    """Every trial with its knobs, metrics and verdicts, the best one and the front."""
    return {
        "spec": result.spec.name,
        "force_unit": result.spec.units.force.unit,
        "objective": result.tune.objective,
        "seed": result.seed,
        "knobs": [k.model_dump() for k in result.tune.knobs],
        "method": "Optuna TPE sampler with constraints (the spec's requirements), seeded; "
        "every trial a full verified design (seahinf synth's)",
        "best": result.best.number if result.best else None,
        "own": result.own,
        "front": list(result.front),
        "trials": [
            {
                "number": t.number,
                "knobs": t.knobs,
                "metrics": t.metrics,
                "feasible": t.feasible,
                "failure": t.failure,
                "checks": list(t.checks),
            }
            for t in result.trials
        ],
    }


def tuned_yaml(result: TuneResult) -> str:
    """The spec with the best knobs, commented with how they were found."""
    best = result.best
    knobs = ", ".join(f"{field} = {value:.6g}" for field, value in best.knobs.items())
    reached = _cell(
        best.metrics.get(result.tune.objective), result.tune.objective, result.spec.units.force.unit
    )
    header = [
        f"# Tuned by seahinf tune: trial {best.number} of {len(result.trials)} (seed "
        f"{result.seed}), the least {result.tune.objective} ({reached})",
        "# among the designs meeting every requirement.",
        f"# Knobs found: {knobs}.",
        "# seahinf synth on this file gives that design (tune.md lists every trial).",
    ]
    body = yaml.safe_dump(tuned_data(result.data, best.knobs), sort_keys=False)
    return "\n".join(header) + "\n" + body


def tune_markdown(doc: dict, units: Units, plots: bool = True) -> str:
    """The trials as a table, the best and the front first (a rotary SEA's say torque)."""
    knobs = [k["field"] for k in doc["knobs"]]
    best = doc["best"]
    lines = [
        f"# Tune of `{doc['spec']}`",
        "",
        f"Objective: least {doc['objective']} among the designs meeting every requirement "
        f"of the spec. Method: {doc['method']}; seed {doc['seed']}, {len(doc['trials'])} trials.",
        "",
        f"Best: trial {best} (`tuned.yaml`, its design in the folder beside)."
        if best is not None
        else "No trial met every requirement.",
        f"Trial {doc['own']}: the spec's own knob values."
        if doc["own"] is not None
        else "The spec's own knob values lie outside the ranges: no trial ran them.",
        f"Trade-off front (tracking error against peak force): trials "
        f"{', '.join(map(str, doc['front'])) or 'none'}.",
        "",
        "| trial | " + " | ".join(knobs) + " | max tracking error | peak force | gamma | "
        "force noise | verdict |",
        "|" + "---|" * (len(knobs) + 6),
    ]
    for t in doc["trials"]:
        m = t["metrics"]
        missed = ", ".join(c["name"] for c in t["checks"] if not c["passed"])
        verdict = (
            ("**best**" if t["number"] == best else "meets all") if t["feasible"]
            else f"failed: {t['failure']}" if t["failure"] else f"misses {missed}"
        )  # fmt: skip
        cells = [number(t["knobs"][k]) for k in knobs]
        lines.append(
            f"| {t['number']} | "
            + " | ".join(cells)
            + " | "
            + " | ".join(_cell(m.get(name), name, doc["force_unit"]) for name in METRICS)
            + f" | {verdict} |"
        )
    if plots:
        lines += ["", "![tracking error against peak force of every trial](front.png)"]
    return "\n".join(units.words(line) for line in lines) + "\n"


def write_tune_files(result: TuneResult, folder: Path, plots: bool = True) -> dict:
    """Write tune.json, tune.md, tuned.yaml (when a trial met every requirement), front.png."""
    doc = tune_document(result)
    (folder / "tune.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    (folder / "tune.md").write_text(tune_markdown(doc, result.spec.units, plots), encoding="utf-8")
    if result.best is not None:
        (folder / "tuned.yaml").write_text(tuned_yaml(result), encoding="utf-8")
    if plots:
        _plot(result, folder / "front.png")
    return doc


def _plot(result: TuneResult, path: Path) -> Path:
    """front.png: every trial's max tracking error against its peak force (the front joined),
    coloured by force noise (or gamma), the requirement limits, the best and the spec's own."""
    units, req = result.spec.units, result.spec.requirements
    designed = [t for t in result.trials if t.failure is None]
    noise = all(t.metrics.get("force_noise") is not None for t in designed)
    colour = "force_noise" if noise and designed else "gamma"
    points = [(t.metrics["peak_force"], t.metrics["max_tracking_error"] * 100,
               t.metrics[colour], t.feasible) for t in designed]  # fmt: skip
    front = sorted((t.metrics["peak_force"], t.metrics["max_tracking_error"] * 100)
                   for t in designed if t.number in result.front)  # fmt: skip
    marks = []
    if result.best is not None:
        marks.append(("chosen", result.best))
    own = [t for t in designed if t.number == result.own]
    if own:
        marks.append(("the spec's own knobs", own[0]))
    marked = [(label, (t.metrics["peak_force"], t.metrics["max_tracking_error"] * 100))
              for label, t in marks]  # fmt: skip
    limits = (req.max_peak_force, req.max_tracking_error * 100 if req.max_tracking_error else None)
    force = f"peak motor {units.force_word} ({units.force.unit})"
    noise_label = f"{units.force_word} noise ({units.force.unit} RMS)"
    label = noise_label if colour == "force_noise" else "gamma"
    title = f"{result.spec.name}: {len(result.trials)} trials (hollow: misses a requirement)"
    return _draw_front(points, front, marked, limits, (force, "max tracking error (%)", label),
                      title, path)  # fmt: skip


def _cell(value: float | None, name: str, unit: str) -> str:
    if value is None:
        return "-"
    if name == "max_tracking_error":
        return percent(value)
    return number(value) + (f" {unit}" if name in ("peak_force", "force_noise") else "")


def _draw_front(
    points: Sequence[tuple[float, float, float, bool]],
    front: Sequence[tuple[float, float]],
    marked: Sequence[tuple[str, tuple[float, float]]],
    limits: tuple[float | None, float | None],
    labels: tuple[str, str, str],
    title: str,
    path: Path,
) -> Path:
    """Scatter ``(x, y, colour, feasible)`` points (hollow when not feasible), the front as a
    line, labelled marks and the limits ``(x_max, y_max)`` as dotted lines (log y)."""
    from sea_hinf.outputs.plots import STYLES, log_ticks, new_figure, save_figure

    fig, ax = new_figure(figsize=(6.4, 4.4))
    x, y, c = (np.array([p[i] for p in points], dtype=float) for i in range(3))
    ok = np.array([p[3] for p in points], dtype=bool)
    if ok.any():  # the colour's range in the legend (a colour bar would need its own axes)
        span = f"{labels[2]} {c[ok].min():.3g} (dark) to {c[ok].max():.3g} (light)"
        ax.scatter(x[ok], y[ok], c=c[ok], cmap="viridis", s=18, zorder=3,
                   label=f"meets every requirement; {span}")  # fmt: skip
    if (~ok).any():
        ax.scatter(x[~ok], y[~ok], facecolors="none", edgecolors="0.6", s=18, zorder=2,
                   label="misses a requirement")  # fmt: skip
    if front:
        fx, fy = zip(*front, strict=True)
        ax.plot(fx, fy, color="0.3", linewidth=1.0, label="trade-off front", zorder=2)
    for (label, (mx, my)), marker in zip(marked, ("*", "D"), strict=False):
        ax.plot(mx, my, marker, color="tab:red", markersize=12 if marker == "*" else 7,
                label=label, zorder=4, linestyle="none")  # fmt: skip
    if limits[0] is not None:
        ax.axvline(limits[0], label="requirement", **STYLES["limit"])
    if limits[1] is not None:
        ax.axhline(limits[1], label=None if limits[0] is not None else "requirement",
                   **STYLES["limit"])  # fmt: skip
    log_ticks(ax.yaxis, "y")  # plain 1, 2, 5 labels (mathtext ones were counted as wide)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    return save_figure(fig, path)
