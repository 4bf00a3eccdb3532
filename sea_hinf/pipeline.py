"""Spec in, verified design out: the one code path that ``synth``, ``compare``, ``batch``
and the Python API share.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from sea_hinf.analysis.assessment import assess_design, check_deployable
from sea_hinf.analysis.discretization import MAX_STEPS
from sea_hinf.analysis.rate_sweep import (
    RateSweep,
    RoutePoint,
    measure_route,
    run_rate_sweep,
)
from sea_hinf.analysis.responses import assess_responses
from sea_hinf.analysis.safety import assess_safety
from sea_hinf.analysis.sweep import (
    DEFAULT_MAX_ERROR,
    ControllerPoint,
    SweepResult,
    measure_point,
    run_sweep,
)
from sea_hinf.analysis.uncertainty import assess_uncertainty
from sea_hinf.at_rate import (
    assess_baseline_at_rate,
    assess_member_couplings,
    assess_running,
    build_baseline_controller,
    check_safe_at_rate,
    compare_at_rate,
    design_sampled,
    discretized_at,
    measure_routes_at_rate,
    running_controller,
    synthesize_at,
)
from sea_hinf.baseline import BASELINE_SENSORS, compute_gains
from sea_hinf.errors import (
    BaselineUnavailableError,
    DesignError,
    SpecError,
)
from sea_hinf.loop import close_physical_loop, evaluate_controller
from sea_hinf.outputs.comparison import write_comparison_files
from sea_hinf.outputs.design_files import write_design_files
from sea_hinf.outputs.folder import write_folder_atomically
from sea_hinf.outputs.rate_sweep_files import write_rate_sweep_files
from sea_hinf.outputs.schedule_files import write_schedule_files
from sea_hinf.outputs.sweep_files import write_sweep_files
from sea_hinf.plant import build_generalized_plant
from sea_hinf.reproducible import single_threaded_blas
from sea_hinf.requirements import check_requirements, check_schedule, schedule_refusals
from sea_hinf.results import BaselineDesign, Comparison, Design, ScheduleDesign
from sea_hinf.safe_route import design_safe
from sea_hinf.sampled_plant import sample_sea
from sea_hinf.sampled_schedule import design_sampled_schedule
from sea_hinf.schedule import design_schedule
from sea_hinf.spec import Spec
from sea_hinf.switching import (
    interpolated_controllers,
    measure_points,
    nearest_members,
    ramp_trajectory,
    simulate_sampled,
    simulate_target,
)
from sea_hinf.synthesis import check_assumptions, synthesize


@single_threaded_blas  # bit-identical results whatever the BLAS thread count
def design(spec: Spec, analyze: bool = True) -> Design:
    """Synthesize, verify and simulate the H-infinity controller of one spec.

    ``analyze=False`` skips the analyses beyond the paper (:mod:`sea_hinf.analysis.assessment`),
    e.g. for sweeps that need only gamma and the step.

    Raises
    ------
    DesignError
        When no verified controller exists (see :func:`sea_hinf.synthesis.synthesize`), or
        (:class:`~sea_hinf.errors.DeploymentError`) when the reduced or sampled controller
        meant for hardware destabilizes its loop.
    """
    plant = build_generalized_plant(spec)
    if spec.implementation.design == "sampled":
        return design_sampled(spec, plant)
    result = synthesize(plant, spec.synthesis)
    unconstrained = evaluate_controller(spec, result.controller)
    passive = design_safe(spec) if spec.synthesis.passive else None
    controller = passive.controller if passive else result.controller
    evaluation = passive.evaluation if passive else unconstrained
    norm = passive.weighted_norm if passive else result.norm
    analysis = None
    if analyze:
        try:  # the baseline's loop alone: the analyses read no baseline step
            base = build_baseline_controller(spec)
            baseline = (base, close_physical_loop(spec, base, BASELINE_SENSORS))
        except BaselineUnavailableError:
            baseline = None
        verdicts = passive.verdicts if passive else None
        analysis = assess_design(spec, plant, controller, evaluation, baseline, verdicts)
        check_deployable(analysis, spec)
    running = running_controller(analysis)
    runs, saturation, noise = assess_running(spec, *running) if running else (None,) * 3
    if runs is not None:
        reduced = analysis.reduction.selected.controller if analysis.reduction else controller
        again = discretized_at(reduced, spec.implementation.discretization)
        check_safe_at_rate(spec, runs.coupling, running[0], again)
    routes = measure_routes_at_rate(spec, controller, norm)  # the loop that runs, with delay
    checks = check_requirements(spec, controller, norm, evaluation, analysis, runs,
                                dict(routes).get("discretized"), noise)  # fmt: skip
    weighted = replace(result, closed_loop=plant.close(controller)) if passive else result
    responses = assess_responses(evaluation, weighted)  # (reads only the weighted loop)
    return Design(
        spec=spec,
        plant=plant,
        synthesis=result,
        evaluation=evaluation,
        checks=checks,
        responses=responses,
        analysis=analysis,
        encoder_noise=noise,
        routes=routes,
        passive=passive,
        unconstrained=unconstrained if passive else None,
        running=runs,
        baseline_running=assess_baseline_at_rate(spec) if runs else None,
        rate_saturation=saturation,
        rate_uncertainty=assess_uncertainty(spec, running[0], spec.uncertainty, running[1])
        if runs is not None and spec.uncertainty is not None
        else None,
    )


@single_threaded_blas
def sweep_rate(spec: Spec, rates: Sequence[float]) -> RateSweep:
    """Measure both routes to a sampled controller at each loop rate (``seahinf sweep --rate``).

    The continuous design (once), discretized at each rate, and a design in discrete time
    at each rate; see :mod:`sea_hinf.analysis.rate_sweep`.

    Raises
    ------
    DesignError
        When the continuous design fails (the sampled route's failures are points).
    """
    plant = build_generalized_plant(spec)
    continuous = synthesize(plant, spec.synthesis)

    def design_sampled(rate_hz: float) -> RoutePoint:
        try:
            _, result, evaluation = synthesize_at(spec, rate_hz)
        except DesignError as exc:
            return RoutePoint(available=False, reason=exc.message)
        return measure_route(evaluation, result.norm)

    bound = spec.requirements.max_tracking_error or DEFAULT_MAX_ERROR
    return run_rate_sweep(
        spec, continuous.controller, continuous.norm, rates, design_sampled, bound
    )


def write_rate_sweep(result: RateSweep, out: Path, force: bool = False) -> Path:
    """Write ``rate_sweep.json``, ``.md`` and ``.png`` into ``out`` atomically."""
    write_folder_atomically(
        Path(out), lambda tmp: write_rate_sweep_files(result, tmp), "sweep", force
    )
    return Path(out)


def design_baseline(spec: Spec) -> BaselineDesign:
    """Build the passivity-based baseline of ``spec`` and simulate it like the design.

    Raises
    ------
    BaselineUnavailableError
        When the baseline cannot render the target (see :func:`compute_gains`).
    """
    gains = compute_gains(spec)
    controller = build_baseline_controller(spec, gains)
    evaluation = evaluate_controller(spec, controller, BASELINE_SENSORS)
    return BaselineDesign(gains, controller, evaluation)


@single_threaded_blas
def compare(
    spec: Spec, passive: bool = False, rate_hz: float | None = None, delay: int = 1
) -> Comparison:
    """Design the H-infinity controller and the baseline of one spec; neither stops the other.

    With ``passive`` (or a spec that sets ``synthesis.passive``) the passive design is the
    third controller (its mode: the spec's ``synthesis.passive``, else ``true``); its failure
    stops nothing either. The H-infinity side is always the unconstrained design. With
    ``rate_hz`` every controller is also run in the sampled loop at that rate, ``delay``
    samples late (:func:`sea_hinf.at_rate.compare_at_rate`).
    """
    mode = spec.synthesis.passive or passive
    unconstrained = _with_synthesis(spec, passive=False)
    try:
        hinf, hinf_error = design(unconstrained), None
    except DesignError as exc:
        hinf, hinf_error = None, exc
    safe, safe_error, safe_safety = None, None, None
    if mode:
        try:
            safe = design_safe(_with_synthesis(spec, passive=mode))
            safe_safety = assess_safety(spec, safe.controller, safe.evaluation.loop, safe.sensors,
                                        safe.verdicts)  # fmt: skip
        except DesignError as exc:
            safe_error = exc
    try:
        baseline, baseline_error = design_baseline(spec), None
    except BaselineUnavailableError as exc:
        baseline, baseline_error = None, exc
    if hinf is not None and hinf.analysis is not None:  # design() already tested both loops
        safety = (hinf.analysis.safety, hinf.analysis.baseline_safety)
    else:
        base = (
            assess_safety(spec, baseline.controller, baseline.evaluation.loop, BASELINE_SENSORS)
            if baseline
            else None
        )
        safety = (None, base)
    at_rate = None
    if rate_hz is not None:
        hinf_controller = hinf.controller if hinf is not None else None
        at_rate = compare_at_rate(spec, rate_hz, delay, hinf_controller,
                                  safe.controller if safe is not None else None)  # fmt: skip
    return Comparison(
        spec, hinf, hinf_error, baseline, baseline_error, *safety, safe, safe_error, safe_safety,
        at_rate,
    )  # fmt: skip


def _with_synthesis(spec: Spec, **fields: object) -> Spec:
    """The same spec with some ``synthesis`` fields replaced (itself when nothing changes)."""
    if all(getattr(spec.synthesis, name) == item for name, item in fields.items()):
        return spec
    synthesis = spec.synthesis.model_copy(update=fields)
    return spec.model_copy(update={"synthesis": synthesis})


def write_comparison(comparisons: Sequence[Comparison], out: Path, force: bool = False,
                     plots: bool = True, split_plots: bool = False) -> Path:  # fmt: skip
    """Write the folder ``out`` atomically (layout: :mod:`sea_hinf.outputs.comparison`).

    ``plots=False`` leaves out the PNG plots, which take most of the time; ``split_plots``
    draws half of each case's design plots in a forked child (as :func:`write_design`).
    """
    write_folder_atomically(
        Path(out),
        lambda tmp: write_comparison_files(comparisons, tmp, plots, split_plots),
        "comparison",
        force,
    )
    return Path(out)


def check_spec(spec: Spec) -> None:
    """Run every check of :func:`design` that needs no synthesis (``seahinf validate``).

    Builds the generalized plant and checks the synthesis assumptions, e.g. that the
    sensors can see the actuator's position; fast, for editors and pre-commit hooks.

    Raises
    ------
    AssumptionError
        With the same message :func:`design` would give.
    """
    check_assumptions(build_generalized_plant(spec))


def write_design(design: Design, out_root: Path, force: bool = False, plots: bool = True,
                 split_plots: bool = False) -> Path:  # fmt: skip
    """Write the design's folder ``out_root/<spec name>`` atomically; return its path.

    ``plots=False`` leaves out the PNG plots, which take most of the time of a design.
    ``split_plots`` draws half of them in a forked child (see
    :func:`~sea_hinf.outputs.design_files.write_design_files`): only from a process without
    threads of its own.
    """
    folder = Path(out_root) / design.spec.name
    write_folder_atomically(
        folder, lambda tmp: write_design_files(design, tmp, plots, split_plots), "design", force
    )
    return folder


@single_threaded_blas
def sweep(
    spec: Spec, grid: Mapping[str, Sequence[float]], max_error: float = DEFAULT_MAX_ERROR
) -> SweepResult:
    """Design the controllers at each point of a grid of targets (``seahinf sweep``).

    H-infinity (unconstrained) and the baseline; with ``synthesis.passive`` in the spec also
    the passive design, whose curve shows the price of passivity against the swept value.

    ``grid`` maps target fields to their values, e.g. ``{"stiffness": [1000, 5000]}``; see
    :mod:`sea_hinf.analysis.sweep` for the grid and what "renders" means.

    Raises
    ------
    SpecError
        A parameter cannot be swept on this spec's target.
    """

    def evaluate(variant: Spec) -> tuple[ControllerPoint, ControllerPoint, ControllerPoint | None]:
        passive = _passive_point(variant, max_error) if variant.synthesis.passive else None
        hinf = _hinf_point(_with_synthesis(variant, passive=False), max_error)
        return hinf, _baseline_point(variant, max_error), passive

    return run_sweep(spec, grid, evaluate, max_error)


def write_sweep(result: SweepResult, out: Path, force: bool = False) -> Path:
    """Write ``sweep.json``, ``sweep.md`` and ``sweep.png`` into ``out`` atomically."""
    write_folder_atomically(Path(out), lambda tmp: write_sweep_files(result, tmp), "sweep", force)
    return Path(out)


def _hinf_point(spec: Spec, max_error: float) -> ControllerPoint:
    try:
        result = design(spec, analyze=False)
    except DesignError as exc:
        return ControllerPoint(available=False, reason=exc.message)
    met = result.requirements_met
    return measure_point(result.evaluation, max_error, met, result.synthesis.norm, met)


def _passive_point(spec: Spec, max_error: float) -> ControllerPoint:
    if spec.implementation.design == "sampled":  # the sampled design, verified against the class
        return _hinf_point(spec, max_error)
    try:
        passive = design_safe(spec)
    except DesignError as exc:
        return ControllerPoint(available=False, reason=exc.message)
    force_limit = spec.requirements.max_peak_force  # resolved: max_force by default
    within = passive.verified and passive.evaluation.metrics.peak_force <= force_limit
    return measure_point(passive.evaluation, max_error, within, passive.weighted_norm)


def _baseline_point(spec: Spec, max_error: float) -> ControllerPoint:
    try:
        baseline = design_baseline(spec)
    except BaselineUnavailableError as exc:
        return ControllerPoint(available=False, reason=exc.message)
    within = baseline.evaluation.metrics.peak_force <= spec.requirements.max_peak_force
    return measure_point(baseline.evaluation, max_error, within)


DEFAULT_SCHEDULE_RATE_HZ = 10_000.0
"""Rate of ``schedule.h`` when the spec gives no ``implementation.control_rate_hz``."""


@single_threaded_blas
def schedule(spec: Spec, parameter: str, values: Sequence[float]) -> ScheduleDesign:
    """Design the scheduled family over ``target.<parameter>`` (``seahinf schedule``).

    The continuous family (:func:`sea_hinf.schedule.design_schedule`), the family designed
    for the sampled loop at the spec's control rate
    (:func:`sea_hinf.sampled_schedule.design_sampled_schedule`), the step of every member
    and midpoint in the sampled loop checked against the spec's requirements, and the ramp
    over the grid with the schedule interpolated and with the independent sampled designs
    switched in.

    Raises
    ------
    SpecError
        The spec sets what a schedule does not honour (:func:`schedule_refusals`).
    """
    rate = spec.implementation.control_rate_hz or DEFAULT_SCHEDULE_RATE_HZ
    steps = min(round(spec.simulation.duration * rate), MAX_STEPS)
    if issues := schedule_refusals(spec, rate, steps):
        raise SpecError(issues, spec.name)
    family = design_schedule(spec, parameter, values)
    sampled = design_sampled_schedule(spec, parameter, values, rate)
    sea = sample_sea(spec, sampled.observer.measurements, sampled.sample_time, sampled.delay)
    points = measure_points(spec, sampled, steps)
    members = [p for p in points if p.where == "member"]
    errors, forces = [p.final_error for p in members], [p.peak_force for p in members]
    trajectory = ramp_trajectory(values, np.arange(steps) * sampled.sample_time)
    ramp = simulate_sampled(
        sea, interpolated_controllers(sampled, trajectory), spec.simulation.step
    )
    nearest = nearest_members(values, trajectory)
    independent = simulate_sampled(sea, [sampled.optima[i] for i in nearest], spec.simulation.step)
    target = simulate_target(spec, parameter, trajectory, sampled.sample_time, spec.simulation.step)
    couplings = assess_member_couplings(spec, sampled)
    return ScheduleDesign(family, sampled, tuple(errors), tuple(forces), trajectory, target, ramp,
                          independent, points, check_schedule(spec, parameter, points),
                          couplings)  # fmt: skip


def write_schedule(result: ScheduleDesign, out: Path, force: bool = False) -> Path:
    """Write ``schedule.json``, ``schedule.md`` and ``schedule.h`` into ``out`` atomically."""
    write_folder_atomically(
        Path(out), lambda tmp: write_schedule_files(result, tmp), "schedule", force
    )
    return Path(out)
