"""Everything beyond the paper that ``synth`` checks on a design, in one result.

Always, for the design and for the passivity-based baseline where it exists: passivity
(:mod:`~sea_hinf.analysis.passivity`), stability against the spec's class of passive
environments (:mod:`~sea_hinf.analysis.coupled`) and the classical margins at the motor
force (:mod:`~sea_hinf.analysis.margins`); the force step with the motor force clipped
(:mod:`~sea_hinf.analysis.saturation`). As the spec configures them:
order reduction, discretization at the hardware's loop rate, the anti-windup realization
(``implementation``) and the parameter-tolerance check (``uncertainty``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from sea_hinf.analysis.anti_windup import (
    anti_windup_gain,
    build_anti_windup,
    discretize_anti_windup,
)
from sea_hinf.analysis.coupled import CoupledStability
from sea_hinf.analysis.discretization import (
    DiscreteController,
    SamplingResult,
    assess_sampling,
    find_implementable_rate,
)
from sea_hinf.analysis.discretization import deployment_failure as sampling_failure
from sea_hinf.analysis.passivity import PassivityResult
from sea_hinf.analysis.reduction import ReductionResult, assess_reduction, check_reduction
from sea_hinf.analysis.safety import LoopSafety, assess_safety
from sea_hinf.analysis.saturation import SaturationResult, assess_saturation
from sea_hinf.analysis.sweep import DEFAULT_MAX_ERROR
from sea_hinf.analysis.uncertainty import UncertaintyResult, assess_uncertainty
from sea_hinf.baseline import BASELINE_SENSORS
from sea_hinf.errors import DeploymentError
from sea_hinf.loop import Evaluation
from sea_hinf.lti import Lti
from sea_hinf.plant import GeneralizedPlant
from sea_hinf.spec import Spec


@dataclass(frozen=True)
class AntiWindup:
    """The controller's observer form driven by the applied force, and its clipped step.

    Attributes
    ----------
    controller
        The implemented controller's observer form (:mod:`~sea_hinf.analysis.anti_windup`):
        inputs the measurements and ``u_applied``, output ``u``.
    saturation
        The spec's force step with ``|u| <= max_force`` and the (full-order) controller's
        state driven by the applied force; the plain controller's is
        :attr:`Assessment.saturation`.
    discrete
        ``controller`` discretized by Tustin at the control rate (what ``controller.h``
        holds); None without a control rate or with zoh.
    """

    controller: Lti
    saturation: SaturationResult
    discrete: DiscreteController | None


@dataclass(frozen=True)
class Assessment:
    """The analyses of one design.

    Attributes
    ----------
    safety
        Passivity, the environment class and the margins of the H-infinity loop.
    baseline_safety
        The same for the passivity-based baseline, when it can render the target.
    saturation
        The spec's force step with ``|u| <= max_force``.
    reduction
        Every reduced order and the selected one (None unless the spec asks).
    sampling
        The implemented controller in a sampled loop (None without a control rate).
    uncertainty
        The design's (full-order, continuous) controller over the actuator's tolerance box
        (None without tolerances): robustness of the design itself, not of its reduction.
    implemented
        The controller meant for hardware: the reduced one if reduced, else the design's.
    anti_windup
        Its observer form and the clipped step with it (None unless
        ``implementation.anti_windup``).
    """

    safety: LoopSafety
    baseline_safety: LoopSafety | None
    saturation: SaturationResult
    reduction: ReductionResult | None
    sampling: SamplingResult | None
    uncertainty: UncertaintyResult | None
    implemented: Lti
    anti_windup: AntiWindup | None = None


def assess_design(
    spec: Spec,
    plant: GeneralizedPlant,
    controller: Lti,
    evaluation: Evaluation,
    baseline: tuple[Lti, Lti] | None = None,
    verdicts: tuple[PassivityResult, CoupledStability] | None = None,
) -> Assessment:
    """Run the analyses ``spec`` asks for on a verified design.

    Parameters
    ----------
    spec, plant, controller
        The design's spec, generalized plant and full-order controller.
    evaluation
        ``controller`` closed around the SEA and stepped
        (:func:`~sea_hinf.loop.evaluate_controller`): its loop and step are reused.
    baseline
        The baseline's controller and physical loop, if the baseline exists for this target.
    verdicts
        The positive-real and class tests of ``evaluation.loop``, when the design already ran
        them (a safe design): see :func:`sea_hinf.analysis.safety.assess_safety`.
    """
    impl = spec.implementation
    reduction = None
    implemented = controller
    if impl.reduces:
        reduction = assess_reduction(
            spec,
            plant,
            controller,
            order=impl.reduce_to,
            tolerance=impl.reduction_tolerance,
        )
        implemented = reduction.selected.controller
    sampling = None
    if impl.control_rate_hz is not None:
        sampling = assess_sampling(  # the loop that runs: with its computation delay
            spec, implemented, impl.control_rate_hz, impl.discretization, impl.computation_delay
        )
        implementable = find_implementable_rate(  # the slowest rate it works at, with the delay
            spec, implemented, impl.computation_delay,
            spec.requirements.max_tracking_error or DEFAULT_MAX_ERROR, impl.discretization,
        )  # fmt: skip
        sampling = replace(sampling, implementable=implementable)
    uncertainty = (
        assess_uncertainty(spec, controller, spec.uncertainty)
        if spec.uncertainty is not None
        else None
    )
    saturation = assess_saturation(spec, controller, evaluation)
    return Assessment(
        safety=assess_safety(spec, controller, evaluation.loop, verdicts=verdicts),
        baseline_safety=assess_safety(spec, *baseline, BASELINE_SENSORS)
        if baseline is not None
        else None,
        saturation=saturation,
        reduction=reduction,
        sampling=sampling,
        uncertainty=uncertainty,
        implemented=implemented,
        anti_windup=_assess_anti_windup(spec, controller, evaluation, implemented)
        if impl.anti_windup
        else None,
    )


def _assess_anti_windup(
    spec: Spec, controller: Lti, evaluation: Evaluation, implemented: Lti
) -> AntiWindup:
    """The observer form of ``implemented``; the clipped step with ``controller``'s gain."""
    impl = spec.implementation
    try:
        gain = anti_windup_gain(controller)
        own = gain if implemented is controller else anti_windup_gain(implemented)
    except ValueError as exc:
        raise DeploymentError(str(exc), "turn implementation.anti_windup off") from exc
    realization = build_anti_windup(implemented, own)
    discrete = (
        discretize_anti_windup(realization, impl.control_rate_hz)
        if impl.control_rate_hz is not None and impl.discretization == "tustin"
        else None
    )
    saturation = assess_saturation(spec, controller, evaluation, gain)
    return AntiWindup(realization, saturation, discrete)


def check_deployable(assessment: Assessment, spec: Spec) -> None:
    """Raise :class:`DeploymentError` when a controller meant for hardware fails its loop.

    Every controller seahinf writes is verified: the full one by the synthesis, the reduced
    one (:func:`~sea_hinf.analysis.reduction.deployment_failure`) and the sampled one of
    ``controller.h`` and ``discrete_controller.json``
    (:func:`~sea_hinf.analysis.discretization.deployment_failure`) here.
    """
    impl = spec.implementation
    if assessment.reduction is not None:
        check_reduction(assessment.reduction)
    if assessment.sampling is not None:
        reason = sampling_failure(assessment.sampling)
        if reason:
            needed = assessment.sampling.required_rate_hz
            tustin = "try discretization: tustin, " if impl.discretization == "zoh" else ""
            raise DeploymentError(
                reason,
                f"raise implementation.control_rate_hz (the controller's fastest pole asks for "
                f"{needed:.3g} Hz), {tustin}or raise synthesis.sensor_noise for a slower "
                "controller",
            )
