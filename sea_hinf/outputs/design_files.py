"""The output folder of one design: controller files, reports and plots, written atomically."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np

from sea_hinf.isolation import run_split
from sea_hinf.outputs.analysis_files import plan_analysis_plots, write_analysis_files
from sea_hinf.outputs.controller_files import write_controller
from sea_hinf.outputs.documents import frequency, number, rate
from sea_hinf.outputs.html import write_html_report
from sea_hinf.outputs.passive_report import delivered_name, delivered_role
from sea_hinf.outputs.report import build_report, write_report
from sea_hinf.quantities import Units
from sea_hinf.results import Design


def write_design_files(
    design: Design, folder: Path, plots: bool = True, split_plots: bool = False
) -> dict:
    """Write everything about ``design`` into the existing empty ``folder``; return the report.

    ``plots=False`` skips the PNG plots (most of the time of a design; batch sweeps).
    ``split_plots`` draws every other plot in a forked child
    (:func:`~sea_hinf.isolation.run_split`): for a command a user waits for, on a machine
    with a core to spare, not inside a batch, whose jobs take the cores already.
    """
    report = build_report(design, plots)
    write_controller(design.controller, design.spec, folder)
    write_analysis_files(design, folder)
    markdown = write_report(report, folder)
    if plots:
        # in this order, every other plan makes two halves of about equal cost (k_des 3000)
        plans = plan_analysis_plots(design, folder) + plan_design_plots(design, folder)
        if split_plots:
            run_split(plans)
        else:
            for plan in plans:
                plan()
    write_html_report(markdown, folder)  # last: it embeds the plots
    return report


def plan_design_plots(design: Design, folder: Path) -> list[Callable[[], Path]]:
    """Return the drawing of step.png, force.png, impedance.png, coupled.png and sigma.png,
    each a call that writes its file (so that they can run in parallel)."""
    from sea_hinf.outputs.plots import FORCE_ZOOM, Panel, Trace, plot_frequency, plot_time

    spec, ev, syn, fr = design.spec, design.evaluation, design.synthesis, design.responses
    units = spec.units
    matched = ev.metrics.matched  # link position, or velocity for a zero-stiffness target
    position, force = units.signal(matched), units.force
    title = f"{spec.name}: P_des = {spec.target.label()}"
    t = ev.response.time
    q_des = ev.desired_response.outputs[:, 0] * position.scale
    q = ev.response.signal(matched) * position.scale
    label, role = delivered_name(design), delivered_role(design)
    velocity = matched.endswith("velocity")  # a zero-stiffness target: F_ext -> velocity
    shown = []
    if design.unconstrained is not None:  # the price of passivity, on the paper's figures
        response = design.unconstrained.response
        shown.append((response.signal(matched) * position.scale, response.signal("u"),
                      "H-infinity (unconstrained)", "hinf"))  # fmt: skip
    shown.append((q, ev.response.signal("u"), label, role))  # last: drawn on top
    plans = [
        partial(
            plot_time,
            [Trace(t, q_des, "desired model", "desired")]
            + [Trace(t, y, name, kind) for y, _, name, kind in shown],
            f"{matched.replace('_', ' ')} ({position.display_unit})",
            f"{force.show(spec.simulation.step, 3)} step in F_ext, {title}",
            folder / "step.png",
            lower=Panel(
                f"error {matched.replace('_', ' ')} - desired ({position.display_unit})",
                [Trace(t, y - q_des, name, kind) for y, _, name, kind in shown],
            ),
        ),
        partial(
            plot_time,
            [Trace(t, u, name, kind) for _, u, name, kind in shown],
            f"motor {units.force_word} u ({force.unit})",
            f"Motor {units.force_word}, {title}",
            folder / "force.png",
            limits=(spec.sea.max_force, -spec.sea.max_force),
            zoom=FORCE_ZOOM,
        ),
        partial(
            plot_frequency,
            [
                Trace(fr.omega, 1 / np.abs(fr.desired), "desired", "desired"),
                Trace(fr.omega, 1 / np.abs(fr.rendered), f"rendered ({label})", role),
            ],
            f"|F_ext / q'| ({units.damping.unit})"
            if velocity
            else f"|F_ext / q| ({units.stiffness.unit})",
            f"{'Impedance' if velocity else 'Dynamic stiffness'}, {title}",
            folder / "impedance.png",
            hlines=[]
            if velocity
            else [
                (
                    spec.sea.spring_stiffness,
                    f"spring stiffness {spec.sea.spring_stiffness:g} {units.stiffness.unit}",
                )
            ],
            phase=[
                Trace(fr.omega, -np.degrees(np.unwrap(np.angle(fr.desired))), "desired", "desired"),
                Trace(fr.omega, -np.degrees(np.unwrap(np.angle(fr.rendered))), "rendered", role),
            ],
        ),
    ]
    if design.analysis is not None or design.running is not None:
        plans.append(partial(write_coupled_plot, design, folder / "coupled.png"))
    if design.running is not None:  # stable: an unstable loop that runs is refused
        path = folder / "passivity_at_rate.png"
        plans.append(partial(write_passivity_at_rate_plot, design, path))
    plans.append(
        partial(
            plot_frequency,
            [
                Trace(fr.sigma_omega, fr.sigma, "all inputs w -> z", "hinf"),
                Trace(fr.sigma_omega, fr.sigma_noise_free, "F_ext -> z only", "extra"),
            ],
            "largest singular value (weighted, dimensionless)",
            f"Weighted closed loop, {title}",
            folder / "sigma.png",
            hlines=[
                (
                    syn.gamma_design,
                    ("unconstrained " if design.passive else "")
                    + f"design gamma = {syn.gamma_design:.4g}",
                )
            ],
        )
    )
    return plans


def write_passivity_at_rate_plot(design: Design, path: Path) -> Path:
    """Write the smallest eigenvalue of ``He G`` of the loop that runs and of the baseline's
    static gains at the same rate, up to the Nyquist frequency (passivity_at_rate.png)."""
    from sea_hinf.outputs.plots import Trace, plot_signed_frequency

    spec, word = design.spec, delivered_name(design)
    admittance, effort = spec.units.admittance.unit, spec.units.force_word
    result = design.running.passivity
    base = design.baseline_running.passivity if design.baseline_running else None
    loops = [(result, word, delivered_role(design)), (base, "passivity-based baseline", "baseline")]
    traces = [Trace(r.omega, r.smallest, label, role) for r, label, role in loops
              if r is not None and r.stable]  # fmt: skip
    at = f"{rate(result.rate_hz)}, {result.delay} sample(s) late"
    markers = []
    if not result.passive:
        markers.append((result.lifted_frequency, result.min_real,
                        f"{word} min = {number(result.min_real, 3)} {admittance}, worst "
                        f"{effort} at {frequency(result.at_frequency)}"))  # fmt: skip
    peak = max(float(np.max(np.abs(t.y))) for t in traces) or 1.0
    dip = abs(min(result.min_real, 0.0))
    verdict = "passive" if result.passive else f"{word} NOT passive"
    return plot_signed_frequency(
        traces,
        f"min eig (G + G^H)/2, {admittance}",
        f"{spec.name}: admittance as it runs\n{at}: {verdict}",
        path,
        markers=markers,
        threshold=min(dip, 1e-3 * peak) / 20 if dip > 0 else 0.0,
        legend="lower left",  # the curves hug zero at low frequency, dip near Nyquist
    )


def write_coupled_plot(design: Design, path: Path) -> Path:
    """Write the stiffest wall each loop survives against environment mass (coupled.png):
    the continuous loops (exact boundaries) and, with a control rate, the loops that run
    (sampled, dashed: :mod:`sea_hinf.analysis.rate_coupling`'s stiffness grid, each wall its
    crossing of the unit circle)."""
    from sea_hinf.outputs.plots import Trace, plot_boundary

    analysis, units = design.analysis, design.spec.units
    word, role = delivered_name(design), delivered_role(design)
    traces = []
    if analysis is not None:
        hinf = analysis.safety.coupled
        limits = hinf.limits()
        traces += [
            Trace(hinf.masses, limits[:, 0], f"{word}, undamped contact", role),
            Trace(hinf.masses, limits[:, -1],
                  f"{word}, {hinf.dampings[-1]:g} {units.damping.unit}", "extra"),
        ]  # fmt: skip
        if analysis.baseline_safety is not None:
            base = analysis.baseline_safety.coupled
            traces.append(Trace(base.masses, base.limits()[:, 0], "baseline, undamped",
                                "baseline"))  # fmt: skip
    running = design.running.coupling if design.running is not None else None
    if running is not None:
        late = f"at {rate(running.rate_hz)}, {running.delay} sample(s) late"
        traces += _rate_traces(running, f"{word} {late}", "rate", units)
        if design.baseline_running is not None:
            traces += _rate_traces(design.baseline_running.coupling, f"baseline {late}",
                                   "rate_baseline", units)  # fmt: skip
    env = design.spec.environment
    stable = (analysis is None or analysis.safety.coupled.stable) and (
        running is None or running.stable
    )
    verdict = "stable in the class" if stable else "unstable in the class"
    return plot_boundary(
        traces,
        (env.mass[0], env.mass[1], env.stiffness[1]),
        (
            f"environment {units.mass_word} ({units.mass.unit})",
            f"stiffest wall survived ({units.stiffness.unit})",
        ),
        f"{design.spec.name}: {word} {verdict} (triangles: no limit found)",
        path,
    )


def _rate_traces(coupling, label: str, role: str, units: Units) -> list:
    """The undamped lines of a loop at its rate, stiffest wall against mass (none when the
    loop is unstable even against no environment: nothing to draw)."""
    from sea_hinf.outputs.plots import Trace

    undamped = min(d for _, d, _ in coupling.walls)
    points = sorted((m, w) for m, d, w in coupling.walls if d == undamped)
    masses, walls = (np.array(v, dtype=float) for v in zip(*points, strict=True))
    if not np.any(walls > 0):
        return []
    return [
        Trace(
            masses,
            np.where(walls > 0, walls, np.nan),
            f"{label}, {undamped:g} {units.damping.unit}" if undamped else f"{label}, undamped",
            role,
        )
    ]
