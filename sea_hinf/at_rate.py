"""The loop at its rate: the designs and checks of a controller that runs in discrete time.

A robot runs the discrete controller at ``implementation.control_rate_hz``, one or more
samples late. :mod:`sea_hinf.pipeline` designs the continuous controller; this module holds
what the rate adds: the design in discrete time (``design: sampled``), both routes measured
at the rate for the report, and the controller that runs (the sampled design, or the
continuous one discretized) against the environment class at its rate, beside the
passivity-based baseline's static gains in the same loop.
"""

from __future__ import annotations

import math

from sea_hinf.analysis.as_it_runs import AsItRuns, assess_as_it_runs
from sea_hinf.analysis.assessment import Assessment
from sea_hinf.analysis.class_shortfall import ControllerAt, assess_shortfall
from sea_hinf.analysis.discretization import assess_sampling, discretize_controller
from sea_hinf.analysis.rate_coupling import RateCoupling, assess_rate_coupling
from sea_hinf.analysis.rate_sweep import RoutePoint, assess_discretized, measure_route
from sea_hinf.analysis.reduction import assess_reduction, check_reduction
from sea_hinf.analysis.safety import environment_class
from sea_hinf.analysis.sampled_loop import (
    EncoderNoise,
    assess_encoder_noise,
    assess_sampled_responses,
    assess_sampled_saturation,
    evaluate_sampled,
)
from sea_hinf.analysis.saturation import SaturationResult
from sea_hinf.analysis.uncertainty import assess_uncertainty
from sea_hinf.baseline import BASELINE_SENSORS, BaselineGains, build_baseline, compute_gains
from sea_hinf.errors import BaselineUnavailableError, DeploymentError, DesignError
from sea_hinf.loop import Evaluation
from sea_hinf.lti import Lti
from sea_hinf.plant import GeneralizedPlant
from sea_hinf.quantities import loop_rate
from sea_hinf.requirements import check_requirements
from sea_hinf.results import Design, RateComparison, RateRow
from sea_hinf.sampled_plant import SampledLti, as_sampled, build_sampled_plant
from sea_hinf.sampled_schedule import SampledSchedule
from sea_hinf.spec import Spec
from sea_hinf.synthesis import SynthesisResult, check_assumptions, synthesize
from sea_hinf.synthesis.discrete import synthesize_discrete


def running_controller(analysis: Assessment | None) -> tuple[SampledLti, int] | None:
    """The discretized controller that runs and its delay (None without a control rate or
    analyses): the one ``controller.h`` exports, already checked stable alone by
    :func:`sea_hinf.analysis.assessment.check_deployable`."""
    sampling = analysis.sampling if analysis is not None else None
    if sampling is None:
        return None
    discrete = sampling.controller
    return as_sampled(discrete.as_lti(), discrete.sample_time), sampling.delay


def assess_running(
    spec: Spec, controller: SampledLti, delay: int
) -> tuple[AsItRuns, SaturationResult, EncoderNoise | None]:
    """The discretized controller in the loop that runs: its safety evidence, its force
    step clipped at ``max_force`` (the linear step simulated between the samples first)
    and the encoders' force noise."""
    evaluation = evaluate_sampled(spec, controller, delay)
    return (
        assess_as_it_runs(spec, controller, controller.sample_time, delay),
        assess_sampled_saturation(spec, controller, delay, evaluation),
        assess_encoder_noise(spec, controller, delay),
    )


def assess_member_couplings(spec: Spec, schedule: SampledSchedule) -> tuple[RateCoupling, ...]:
    """Each sampled member of a schedule, as ``schedule.h`` runs it there, against the class
    (verdicts only: ``schedule.md`` shows no walls, whose crossings are a quarter to a half of
    the time)."""
    environment = environment_class(spec.environment)
    return tuple(
        assess_rate_coupling(
            spec,
            schedule.controller(m.C, m.D),
            schedule.sample_time,
            schedule.delay,
            environment,
            walls=False,
        )
        for m in schedule.members
    )


def check_safe_at_rate(
    spec: Spec, coupling: RateCoupling, controller: Lti, controller_at: ControllerAt
) -> None:
    """Raise :class:`DeploymentError` when a design sold as safe is not, as it runs.

    A ``synthesis.passive`` design's verdicts are for the continuous controller; the one
    that runs is discretized and late. A sampled design (``design: sampled`` with
    ``passive: environment``) is delivered only when its loop meets the class. When the
    loop that runs (``controller``) is unstable against environments of the class, the
    design fails with the worst one and what the loop is certified for
    (:func:`sea_hinf.analysis.class_shortfall.assess_shortfall`; ``controller_at`` makes the
    controller again at another rate).
    """
    if not spec.synthesis.passive or coupling.stable:
        return
    sampled = spec.implementation.design == "sampled"
    what = "the sampled design" if sampled else "the safe design, discretized"
    if coupling.unproven:
        low = spec.environment.stiffness[0]
        end = min(end for _, _, end in coupling.unproven)  # what every line is proven up to
        narrow = [f"narrow environment.stiffness to [{low:g}, {end:.4g}]"] if end > low else []
        raise DeploymentError(
            f"{what}, at {loop_rate(coupling.rate_hz)} with {coupling.delay} sample(s) of "
            f"delay, is stable against all {coupling.environments} sampled environments of "
            f"the class but {coupling.describe_doubt(spec.units)}",
            ", or ".join(
                [*narrow, "set environment.certify_stiffness: false to accept the sampled verdict"]
            ),
        )
    worst = coupling.worst
    shortfall = assess_shortfall(spec, coupling, controller, controller_at)
    fixed = (["a sampled design constrained by the class is not built yet (docs/design-note.md, "
              "'Sampled designs')"]
             if sampled else ["lower implementation.computation_delay"])  # fmt: skip
    hint = "; ".join(shortfall.remedies(spec) + fixed)
    raise DeploymentError(
        f"{what}, at {loop_rate(coupling.rate_hz)} with {coupling.delay} sample(s) of delay, "
        f"is unstable against {coupling.unstable} of {coupling.environments} sampled "
        f"environments of the class (worst "
        f"{spec.units.environment(worst.mass, worst.damping, worst.stiffness)}: spectral "
        f"radius {coupling.radius:.8g}); {shortfall.describe(spec)}",
        hint,
    )


def discretized_at(controller: Lti, method: str) -> ControllerAt:
    """The continuous ``controller`` discretized by ``method`` at a given rate."""

    def at(rate_hz: float) -> Lti:
        discrete = discretize_controller(controller, rate_hz, method)
        return as_sampled(discrete.as_lti(), discrete.sample_time)

    return at


def sampled_at(spec: Spec) -> ControllerAt:
    """The sampled design of ``spec`` synthesized again at a given rate."""
    return lambda rate_hz: synthesize_at(spec, rate_hz)[1].controller


def assess_baseline_at_rate(spec: Spec) -> AsItRuns | None:
    """The passivity-based baseline run at the spec's rate, its static gains with the same
    delay (None when it cannot render the target)."""
    impl = spec.implementation
    try:
        baseline = build_baseline_controller(spec)
    except BaselineUnavailableError:
        return None
    own = spec.with_sensors(BASELINE_SENSORS)
    return assess_as_it_runs(own, baseline, 1.0 / impl.control_rate_hz, impl.computation_delay)


def measure_routes_at_rate(
    spec: Spec, controller: Lti, norm: float, sampled: RoutePoint | None = None
) -> tuple[tuple[str, RoutePoint], ...]:
    """Both routes at the spec's control rate (empty without one), for the report."""
    impl = spec.implementation
    if impl.control_rate_hz is None:
        return ()
    discretized = assess_discretized(
        spec, controller, norm, impl.control_rate_hz, impl.discretization,
        impl.computation_delay,
    )  # fmt: skip
    return (("discretized", discretized),) + ((("sampled", sampled),) if sampled else ())


def design_sampled(spec: Spec, plant: GeneralizedPlant) -> Design:
    """Design in discrete time at the control rate (``implementation.design: sampled``).

    The continuous problem's assumptions are checked first (SB10DD refuses pathological
    rates). Coupled stability is assessed at the rate; the analyses that assume a continuous
    controller are not run (``Design.analysis`` is None) and the report says which.
    """
    check_assumptions(plant)
    sampled, result, evaluation = synthesize_at(spec, spec.implementation.control_rate_hz)
    if not evaluation.loop.is_stable():
        raise DeploymentError(
            f"the sampled SEA closed by the discrete controller is unstable (spectral radius "
            f"{evaluation.loop.spectral_radius():.6g})",
            "raise implementation.control_rate_hz or synthesis.sensor_noise",
        )
    impl = spec.implementation
    delay, T = impl.computation_delay, result.sample_time
    deployed, running, reduction = result.controller, evaluation, None
    if impl.reduces:  # what runs is the reduced controller: every check below is on it
        reduction = assess_reduction(spec, sampled, result.controller, impl.reduce_to,
                                     impl.reduction_tolerance, delay)  # fmt: skip
        check_reduction(reduction)
        deployed = reduction.selected.controller
        running = evaluate_sampled(spec, deployed, delay)
    runs = assess_as_it_runs(spec, deployed, T, delay)
    check_safe_at_rate(spec, runs.coupling, deployed, sampled_at(spec))
    noise = assess_encoder_noise(spec, deployed, delay)
    route = measure_route(evaluation, result.norm)
    reduced_route = measure_route(running, reduction.selected.norm) if reduction else None
    checks = check_requirements(spec, deployed, result.norm, evaluation, None, runs,
                                reduced_route, noise)  # fmt: skip
    responses = assess_sampled_responses(evaluation, result)
    continuous = synthesize(plant, spec.synthesis)
    routes = measure_routes_at_rate(spec, continuous.controller, continuous.norm, route)
    saturation = assess_sampled_saturation(spec, deployed, delay, running)
    box = (assess_uncertainty(spec, deployed, spec.uncertainty, delay)
           if spec.uncertainty is not None else None)  # fmt: skip
    return Design(
        spec=spec,
        plant=sampled,
        synthesis=result,
        evaluation=evaluation,
        checks=checks,
        responses=responses,
        encoder_noise=noise,
        routes=routes,
        running=runs,
        baseline_running=assess_baseline_at_rate(spec),
        rate_saturation=saturation,
        rate_uncertainty=box,
        rate_reduction=reduction,
    )


def synthesize_at(
    spec: Spec, rate_hz: float
) -> tuple[GeneralizedPlant, SynthesisResult, Evaluation]:
    """Design in discrete time at ``rate_hz``; return the sampled plant, result and loop."""
    delay = spec.implementation.computation_delay
    sampled = build_sampled_plant(spec, rate_hz, delay)
    result = synthesize_discrete(sampled, 1.0 / rate_hz, spec.synthesis, delay)
    return sampled, result, evaluate_sampled(spec, result.controller, delay)


def build_baseline_controller(spec: Spec, gains: BaselineGains | None = None) -> Lti:
    """The baseline's controller (raises :class:`BaselineUnavailableError` like ``gains``)."""
    return build_baseline(gains or compute_gains(spec), spec.sea.spring_stiffness)


def compare_at_rate(
    spec: Spec, rate_hz: float, delay: int, hinf: Lti | None, safe: Lti | None
) -> RateComparison:
    """Every controller of ``compare`` in the sampled loop at ``rate_hz``, ``delay`` late.

    The baseline's static gains (its own sensors), the continuous H-infinity design ``hinf``
    discretized with the spec's method, the H-infinity design in discrete time at the rate
    (``design: sampled``), and the safe design ``safe`` discretized (None: not asked for);
    each alone (spectral radius, the step) and against the spec's class at the rate.
    """
    timed = spec.model_copy(update={"implementation": spec.implementation.model_copy(
        update={"control_rate_hz": rate_hz, "computation_delay": delay})})  # fmt: skip
    method = spec.implementation.discretization
    rows = []
    try:
        baseline = build_baseline_controller(timed)
        rows.append(_discretized_row("baseline [17]", timed.with_sensors(BASELINE_SENSORS),
                                     baseline, method))  # fmt: skip
    except BaselineUnavailableError as exc:
        rows.append(RateRow("baseline [17]", math.inf, None, None, reason=exc.message))
    if hinf is not None:
        rows.append(_discretized_row("H-infinity, discretized", timed, hinf, method))
    try:
        _, result, evaluation = synthesize_at(timed, rate_hz)
        rows.append(_row("H-infinity, designed sampled", timed, result.controller, evaluation))
    except DesignError as exc:
        rows.append(RateRow("H-infinity, designed sampled", math.inf, None, None,
                            reason=exc.message))  # fmt: skip
    if safe is not None:
        rows.append(_discretized_row("safe design, discretized", timed, safe, method))
    return RateComparison(rate_hz, delay, tuple(rows))


def _discretized_row(label: str, spec: Spec, controller: Lti, method: str) -> RateRow:
    """``controller`` discretized at the spec's rate, in its sampled loop with the delay."""
    impl = spec.implementation
    sampling = assess_sampling(spec, controller, impl.control_rate_hz, method,
                               impl.computation_delay)  # fmt: skip
    if sampling.reason is not None:
        return RateRow(label, math.inf, None, None, reason=sampling.reason)
    discrete = sampling.controller.as_lti()
    if not sampling.stable:
        return RateRow(label, sampling.spectral_radius, None, None)
    runs = assess_as_it_runs(spec, discrete, sampling.controller.sample_time,
                             impl.computation_delay)  # fmt: skip
    return RateRow(label, sampling.spectral_radius, sampling.metrics, runs.coupling,
                   runs.passivity)  # fmt: skip


def _row(label: str, spec: Spec, controller: Lti, evaluation: Evaluation) -> RateRow:
    """A discrete controller's row from its sampled loop and step (the sampled design)."""
    radius = evaluation.loop.spectral_radius()
    if radius >= 1.0:
        return RateRow(label, radius, None, None)
    impl = spec.implementation
    runs = assess_as_it_runs(spec, controller, 1.0 / impl.control_rate_hz, impl.computation_delay)
    return RateRow(label, radius, evaluation.metrics, runs.coupling, runs.passivity)
