"""The output folder of one design: controller files, reports and plots, written atomically."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sea_hinf.analysis.frequency import compliance, frequency_grid, max_singular_value
from sea_hinf.outputs.analysis_files import write_analysis_files
from sea_hinf.outputs.controller_files import write_controller
from sea_hinf.outputs.html import write_html_report
from sea_hinf.outputs.report import build_report, render_markdown, write_report

if TYPE_CHECKING:
    from sea_hinf.pipeline import Design


def write_design_files(design: Design, folder: Path, plots: bool = True) -> dict:
    """Write everything about ``design`` into the existing empty ``folder``; return the report.

    ``plots=False`` skips the PNG plots (most of the time of a design; batch sweeps).
    """
    report = build_report(design, plots)
    write_controller(design.controller, folder)
    write_analysis_files(design, folder, plots)
    write_report(report, folder)
    if plots:
        write_design_plots(design, folder)
    write_html_report(render_markdown(report), folder)  # last: it embeds the plots
    return report


def write_design_plots(design: Design, folder: Path) -> None:
    """Write step.png, force.png, impedance.png and sigma.png for one design."""
    from sea_hinf.outputs.plots import Trace, plot_frequency, plot_time

    spec, ev, syn = design.spec, design.evaluation, design.synthesis
    title = f"{spec.name}: P_des = {spec.target.label()}"
    t = ev.response.time
    plot_time(
        [
            Trace(t, ev.desired_response.outputs[:, 0] * 1e3, "desired model", "desired"),
            Trace(t, ev.response.signal("link_position") * 1e3, "H-infinity", "hinf"),
        ],
        "link position q (mm)",
        f"{spec.simulation.step:g} N step in F_ext, {title}",
        folder / "step.png",
    )
    plot_time(
        [Trace(t, ev.response.signal("u"), "H-infinity", "hinf")],
        "motor force u (N)",
        f"Motor force, {title}",
        folder / "force.png",
        limits=(spec.actuator.max_force, -spec.actuator.max_force),
    )
    omega = frequency_grid(ev.desired)
    rendered = compliance(ev.loop, omega)
    desired = compliance(ev.desired, omega, output=ev.desired.outputs[0])
    plot_frequency(
        [
            Trace(omega, 1 / np.abs(desired), "desired", "desired"),
            Trace(omega, 1 / np.abs(rendered), "rendered (H-infinity)", "hinf"),
        ],
        "|F_ext / q| (N/m)",
        f"Dynamic stiffness, {title}",
        folder / "impedance.png",
        hlines=[(spec.actuator.spring_stiffness, "passive spring k")],
        phase=[
            Trace(omega, -np.degrees(np.unwrap(np.angle(desired))), "desired", "desired"),
            Trace(omega, -np.degrees(np.unwrap(np.angle(rendered))), "rendered", "hinf"),
        ],
    )
    omega = frequency_grid(syn.closed_loop)
    noise_free = syn.closed_loop.select(inputs=["w_ext"])
    plot_frequency(
        [
            Trace(omega, max_singular_value(syn.closed_loop, omega), "all inputs w -> z", "hinf"),
            Trace(omega, max_singular_value(noise_free, omega), "F_ext -> z only", "extra"),
        ],
        "largest singular value (weighted, dimensionless)",
        f"Weighted closed loop, {title}",
        folder / "sigma.png",
        hlines=[(syn.gamma_design, f"design gamma = {syn.gamma_design:.4g}")],
    )
