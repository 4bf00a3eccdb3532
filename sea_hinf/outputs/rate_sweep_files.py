"""The output folder of ``seahinf sweep --rate``: ``rate_sweep.json``, ``.md`` and ``.png``."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from sea_hinf.analysis.rate_sweep import RateSweep
from sea_hinf.outputs.documents import gain, number, percent, rate, value
from sea_hinf.quantities import RATE, Units

ROUTES = (
    ("discretized", "continuous design, discretized", "hinf"),
    ("sampled", "designed at the rate (sampled)", "extra"),
)
"""Each route's key, label and plot role."""


FILES = ("rate_sweep.json", "rate_sweep.md", "rate_sweep.png")
"""The files of a rate sweep's folder."""


def rate_sweep_document(result: RateSweep) -> dict:
    """Return the rate sweep as plain data (no timestamps: equal inputs give equal files)."""
    spec = result.spec
    return {
        "spec": spec.name,
        "method": result.method,
        "computation_delay": result.delay,
        "max_tracking_error": result.max_error,
        "max_force": spec.sea.max_force,
        "units": {
            "rate": RATE,
            "peak_force": spec.units.force.unit,
            "max_force": spec.units.force.unit,
        },
        "loop": "the continuous SEA with zero-order hold, sampler and computation delay, "
        "closed by the discrete controller; spectral radius of the sampled loop (stable "
        "below 1), force step simulated between the samples",
        "routes": {
            "discretized": f"the continuous H-infinity design discretized by {result.method} "
            "(gamma: its continuous verified norm)",
            "sampled": "design: sampled, synthesized in discrete time at the rate (gamma: "
            "its discrete verified norm)",
        },
        "points": [
            {
                "rate": p.rate_hz,
                **{key: dataclasses.asdict(getattr(p, key)) for key, _, _ in ROUTES},
            }
            for p in result.points
        ],
    }


def rate_sweep_markdown(doc: dict, units: Units) -> str:
    """Return ``rate_sweep.md``: one row per rate, both routes' radius, error, force, gamma.

    Each distinct reason a route was unavailable is given once, below the table; a rotary
    SEA's says torque and ``max_torque``.
    """
    force_quantity = units.force
    lines = [
        f"# Loop rate sweep (`{doc['spec']}`)",
        "",
        f"Computation delay {doc['computation_delay']} sample(s). Loop: {doc['loop']}. "
        f"Routes: discretized = {doc['routes']['discretized']}; sampled = "
        f"{doc['routes']['sampled']}. Bounds: max tracking error "
        f"{percent(doc['max_tracking_error'])}, "
        f"max_force {value(doc['max_force'], force_quantity)}.",
        "",
        "| rate | discretized: spectral radius | max error | peak force | gamma "
        "| sampled: spectral radius | max error | peak force | gamma |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    reasons: dict[str, list[str]] = {}
    for point in doc["points"]:
        cells = [rate(point["rate"])]
        for key, _, _ in ROUTES:
            side = point[key]
            if not side["available"]:
                reasons.setdefault(side["reason"], []).append(f"{key} at {rate(point['rate'])}")
                cells += ["unavailable", "-", "-", "-"]
                continue
            radius = side["spectral_radius"]
            cells += [
                number(radius, 5) + ("" if radius < 1.0 else " (UNSTABLE)"),
                percent(side["max_tracking_error"]),
                "-" if side["peak_force"] is None else value(side["peak_force"], force_quantity),
                gain(side["gamma"]),
            ]
        lines.append("| " + " | ".join(cells) + " |")
    for reason, where in reasons.items():
        lines += ["", f"Unavailable ({', '.join(where)}): {reason}"]
    return "\n".join(units.words(line) for line in lines) + "\n"


def plot_rate_sweep(result: RateSweep, path: Path) -> Path:
    """Plot spectral radius, tracking error and peak force against the rate (log axis)."""
    from sea_hinf.outputs.plots import Trace, plot_panels  # matplotlib: only when drawn

    rates = np.array([p.rate_hz for p in result.points])
    force = result.spec.units.force

    def traces(field: str, scale: float = 1.0) -> list[Trace]:
        out = []
        for key, label, role in ROUTES:
            y = [getattr(getattr(p, key), field) for p in result.points]
            y = np.array([np.nan if v is None else v * scale for v in y], dtype=float)
            out.append(Trace(rates, y, label, role))
        return out

    def limit(level: float, label: str) -> Trace:
        return Trace(rates, np.full(len(rates), level), label, "limit")

    panels = [
        ("spectral radius", [*traces("spectral_radius"), limit(1.0, "stability (1)")], False),
        (
            "max tracking error (%)",
            [*traces("max_tracking_error", 100.0), limit(100.0 * result.max_error, "bound")],
            False,
        ),
        (
            f"peak {result.spec.units.force_word} ({force.display_unit})",
            [
                *traces("peak_force", force.scale),
                limit(result.spec.sea.max_force * force.scale, "max_force"),
            ],
            False,
        ),
    ]
    title = (
        f"{result.spec.name}: both routes against the loop rate ({result.delay} sample(s) of delay)"
    )
    return plot_panels(panels, f"loop rate ({RATE})", title, path, log_x=True)


def write_rate_sweep_files(result: RateSweep, folder: Path) -> None:
    """Write the three files into ``folder`` (a staging folder of the atomic write)."""
    doc = rate_sweep_document(result)
    (folder / "rate_sweep.json").write_text(json.dumps(doc, indent=2) + "\n")
    markdown = rate_sweep_markdown(doc, result.spec.units)
    (folder / "rate_sweep.md").write_text(markdown)
    plot_rate_sweep(result, folder / "rate_sweep.png")
