"""Files of the analyses beyond the paper: reduced and discrete controllers, C header, plots."""

from __future__ import annotations

import json
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np

from sea_hinf.analysis.discretization import DiscreteController
from sea_hinf.outputs.analysis_report import (
    DISCRETE_FILE,
    HEADER_FILE,
    REDUCED_FILE,
    analysis_files,
)
from sea_hinf.outputs.c_header import write_c_header
from sea_hinf.outputs.controller_files import controller_document
from sea_hinf.outputs.documents import frequency, number, rate
from sea_hinf.outputs.passive_report import delivered_name, delivered_role
from sea_hinf.outputs.sampled_report import reduced
from sea_hinf.results import Design


def write_analysis_files(design: Design, folder: Path) -> list[Path]:
    """Write the controller files of ``design.analysis``; return the paths.

    The files are those :func:`~sea_hinf.outputs.analysis_report.analysis_files` lists.
    """
    analysis, spec = design.analysis, design.spec
    if analysis is None:  # a sampled design: its own controller (or its reduction) runs
        return _write_sampled_files(design, folder)
    written = []
    names = analysis_files(analysis, spec.implementation.c_header)
    if REDUCED_FILE in names:
        document = controller_document(analysis.implemented, spec)
        written.append(_write_json(document, folder / REDUCED_FILE))
    if DISCRETE_FILE in names:
        discrete = analysis.sampling.controller
        document = controller_document(discrete.as_lti(), spec, False, discrete.sample_time)
        written.append(
            _write_json({**document, "discretization": discrete.method}, folder / DISCRETE_FILE)
        )
    if HEADER_FILE in names:
        aw = analysis.anti_windup
        discrete = aw.discrete if aw is not None else analysis.sampling.controller
        path = folder / HEADER_FILE
        written.append(write_c_header(discrete, spec, path, delivered_name(design)))
    return written


def _write_sampled_files(design: Design, folder: Path) -> list[Path]:
    """A sampled design's reduced controller (when reduced) and the header of what runs."""
    spec, written = design.spec, []
    K, sample_time = design.synthesis.controller, design.synthesis.sample_time
    if reduced(design):
        K = design.rate_reduction.selected.controller
        document = controller_document(K, spec)  # discrete: written with its sample time
        written.append(_write_json(document, folder / REDUCED_FILE))
    if spec.implementation.c_header:
        discrete = DiscreteController(K.A, K.B, K.C, K.D, K.inputs, sample_time, "designed sampled")
        written.append(write_c_header(discrete, spec, folder / HEADER_FILE, delivered_name(design)))
    return written


def plan_analysis_plots(design: Design, folder: Path) -> list[Callable[[], Path]]:
    """Return the drawing of passivity.png, saturation.png and (with a control rate)
    sampled.png, each a call that writes its file (so that they can run in parallel).

    The curves of the delivered controller carry its name and style (passive or H-infinity).
    """
    from sea_hinf.outputs.plots import FORCE_ZOOM, Panel, Trace, plot_signed_frequency, plot_time

    spec, analysis = design.spec, design.analysis
    if analysis is None:  # a sampled design: its analyses are not run (see its report)
        return []
    name, units = spec.name, spec.units
    word, role = delivered_name(design), delivered_role(design)
    matched = spec.target.matched_signal  # velocity for a zero-stiffness target
    position, force = units.signal(matched), units.force
    hinf = analysis.safety.passivity
    traces = [Trace(hinf.omega, hinf.real_part, word, role)]
    markers = [
        (
            hinf.at_frequency,
            hinf.min_real,
            f"{word} min Re Y = {number(hinf.min_real, 3)} {units.admittance.unit} "
            f"at {frequency(hinf.at_frequency)}",
        )
    ]
    base = analysis.baseline_safety.passivity if analysis.baseline_safety else None
    if base is not None:
        traces.append(Trace(base.omega, base.real_part, "passivity-based baseline", "baseline"))
    peak = max(float(np.max(np.abs(t.y))) for t in traces)
    dip = abs(min(hinf.min_real, 0.0))
    plans = [
        partial(
            plot_signed_frequency,
            traces,
            f"Re Y(jw), {units.admittance.unit}",
            f"{name}: admittance F_ext -> link velocity "
            + ("(passive)" if hinf.passive else f"({word} NOT passive)"),
            folder / "passivity.png",
            markers=markers,
            threshold=min(dip, 1e-3 * peak) / 20 if dip > 0 else 0.0,
        )
    ]
    sat = analysis.saturation

    def link(response, label: str, role: str, column: int | None = None) -> Trace:
        q = response.outputs[:, 0] if column == 0 else response.signal(matched)
        return Trace(response.time, q * position.scale, label, role)

    link_label = f"{matched.replace('_', ' ')} ({position.display_unit})"
    clipped = f"{word}, |u| <= {force.show(sat.max_force, 3)}"
    aw = analysis.anti_windup.saturation if analysis.anti_windup is not None else None
    force_traces = [
        Trace(sat.linear_response.time, sat.linear_response.signal("u"), "linear", "extra"),
        Trace(sat.response.time, sat.response.signal("u"), "clipped", role),
    ]
    link_traces = [
        link(sat.desired_response, "desired model", "desired", 0),
        link(sat.linear_response, f"{word}, linear", "extra"),
        link(sat.response, clipped, role),
    ]
    if aw is not None:  # the anti-windup run takes the baseline's colour (no baseline here)
        force_traces.append(
            Trace(aw.response.time, aw.response.signal("u"), "clipped, anti-windup", "baseline")
        )
        link_traces.append(link(aw.response, f"{clipped}, anti-windup", "baseline"))
    forces = Panel(
        f"motor {units.force_word} u ({force.unit})", force_traces, (sat.max_force, -sat.max_force)
    )
    plans.append(
        partial(
            plot_time,
            link_traces,
            link_label,
            f"{name}: {force.show(sat.response.amplitude, 3)} step, motor {units.force_word} "
            "clipped"
            + (
                f" ({sat.saturated_time * 1e3:.3g} ms saturated)"
                if sat.saturated
                else " (never saturates)"
            ),
            folder / "saturation.png",
            lower=forces,
            zoom=FORCE_ZOOM,
        )
    )
    sampling = analysis.sampling
    if sampling is not None and sampling.response is not None:
        plans.append(
            partial(
                plot_time,
                [
                    link(sampling.desired_response, "desired model", "desired", 0),
                    link(sat.linear_response, "continuous, full order", "extra"),
                    link(
                        sampling.response,
                        f"{sampling.method} at {rate(sampling.rate_hz)}, "
                        f"{sampling.delay} sample(s) late (the loop that runs)",
                        role,
                    ),
                ],
                link_label,
                f"{name}: sampled loop, order {sampling.controller.order}",
                folder / "sampled.png",
            )
        )
    return plans


def _write_json(document: dict, path: Path) -> Path:
    path.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
    return path
