"""Files of the analyses beyond the paper: reduced and discrete controllers, C header, plots."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sea_hinf.analysis.assessment import Assessment
from sea_hinf.outputs.analysis_report import DISCRETE_FILE, HEADER_FILE, REDUCED_FILE
from sea_hinf.outputs.c_header import write_c_header
from sea_hinf.outputs.controller_files import controller_document

if TYPE_CHECKING:
    from sea_hinf.pipeline import Design


def write_analysis_files(design: Design, folder: Path, plots: bool = True) -> list[Path]:
    """Write the controller files and plots of ``design.analysis``; return the paths."""
    analysis = design.analysis
    if analysis is None:
        return []
    written = []
    if analysis.reduction is not None:
        written.append(
            _write_json(controller_document(analysis.implemented), folder / REDUCED_FILE)
        )
    if analysis.sampling is not None:
        discrete = analysis.sampling.controller
        document = controller_document(discrete.as_lti(), False, discrete.sample_time)
        written.append(
            _write_json({**document, "discretization": discrete.method}, folder / DISCRETE_FILE)
        )
        if design.spec.implementation.c_header:
            written.append(write_c_header(discrete, design.spec.name, folder / HEADER_FILE))
    if plots:
        written += write_analysis_plots(design.spec.name, analysis, folder)
    return written


def write_analysis_plots(name: str, analysis: Assessment, folder: Path) -> list[Path]:
    """Write passivity.png, saturation.png and (with a control rate) sampled.png."""
    from sea_hinf.outputs.plots import Trace, plot_signed_frequency, plot_time

    hinf = analysis.passivity
    traces = [Trace(hinf.omega, hinf.real_part, "H-infinity", "hinf")]
    markers = [(hinf.at_frequency, hinf.min_real, f"H-inf min {hinf.min_real:.3g}")]
    base = analysis.baseline_passivity
    if base is not None:
        traces.append(Trace(base.omega, base.real_part, "passivity-based baseline", "baseline"))
    peak = max(float(np.max(np.abs(t.y))) for t in traces)
    dip = abs(min(hinf.min_real, 0.0))
    paths = [
        plot_signed_frequency(
            traces,
            "Re Y(jw), (m/s)/N",
            f"{name}: admittance F_ext -> link velocity "
            + ("(passive)" if hinf.passive else "(H-infinity NOT passive)"),
            folder / "passivity.png",
            markers=markers,
            threshold=min(dip, 1e-3 * peak) / 20 if dip > 0 else 0.0,
        )
    ]
    sat = analysis.saturation
    t = sat.response.time
    paths.append(
        plot_time(
            [
                Trace(t, sat.desired_response.outputs[:, 0] * 1e3, "desired model", "desired"),
                Trace(
                    t,
                    sat.linear_response.signal("link_position") * 1e3,
                    "H-infinity, linear",
                    "extra",
                ),
                Trace(
                    t,
                    sat.response.signal("link_position") * 1e3,
                    f"H-infinity, |u| <= {sat.max_force:g} N",
                    "hinf",
                ),
            ],
            "link position q (mm)",
            f"{name}: {sat.response.amplitude:g} N step, motor force clipped"
            + (
                f" ({sat.saturated_time * 1e3:.3g} ms saturated)"
                if sat.saturated
                else " (never saturates)"
            ),
            folder / "saturation.png",
        )
    )
    sampling = analysis.sampling
    if sampling is not None and sampling.response is not None:
        ts = sampling.response.time
        paths.append(
            plot_time(
                [
                    Trace(
                        ts,
                        sampling.desired_response.outputs[:, 0] * 1e3,
                        "desired model",
                        "desired",
                    ),
                    Trace(
                        t,
                        sat.linear_response.signal("link_position") * 1e3,
                        "continuous, full order",
                        "extra",
                    ),
                    Trace(
                        ts,
                        sampling.response.signal("link_position") * 1e3,
                        f"{sampling.method} at {sampling.rate_hz:.6g} Hz",
                        "hinf",
                    ),
                ],
                "link position q (mm)",
                f"{name}: sampled loop, order {sampling.controller.order}",
                folder / "sampled.png",
            )
        )
    return paths


def _write_json(document: dict, path: Path) -> Path:
    path.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
    return path
