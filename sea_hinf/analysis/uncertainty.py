"""The fixed controller on actuators that differ from the nominal one (parameter tolerances).

A real SEA's spring rate, masses and damping are known to some percent; the controller is
designed for the nominal values. This evaluates the *same* controller on perturbed
actuators: every corner of the tolerance box (where the worst case of such problems
usually lies) and a seeded uniform sample inside it, and reports the worst closed-loop
stability, weighted norm (the gamma the controller achieves on the perturbed plant, with
the nominal weights and target) and step tracking error.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from sea_hinf.actuators import COUNTERPARTS
from sea_hinf.analysis.passivity import assess_passivity
from sea_hinf.analysis.sampled_loop import evaluate_sampled
from sea_hinf.loop import close_physical_loop, evaluate_controller
from sea_hinf.lti import Lti
from sea_hinf.plant import build_generalized_plant
from sea_hinf.sampled_plant import as_sampled, build_sampled_plant
from sea_hinf.settings import Uncertainty
from sea_hinf.simulate import StepMetrics
from sea_hinf.spec import Spec
from sea_hinf.synthesis import hinf_norm


@dataclass(frozen=True)
class Perturbation:
    """One perturbed actuator and how the controller does on it.

    Attributes
    ----------
    factors
        Parameter name -> multiplier of its nominal value (1 + relative deviation).
    corner
        True for a corner of the tolerance box, False for a random sample.
    stable
        True when the generalized closed loop is stable.
    norm
        Its verified H-infinity norm (None when unstable).
    metrics
        Step metrics of the physical loop (None when unstable).
    """

    factors: dict[str, float]
    corner: bool
    stable: bool
    norm: float | None
    metrics: StepMetrics | None


@dataclass(frozen=True)
class UncertaintyResult:
    """Worst case of the controller over the tolerance box.

    Attributes
    ----------
    tolerances
        Parameter name -> relative tolerance (only the nonzero ones).
    cases
        Every evaluated actuator: the corners first, then the random samples.
    all_stable
        True when every case is stable.
    worst_norm, worst_norm_case
        Largest verified norm (inf if a case is unstable) and the case giving it.
    worst_tracking_error, worst_tracking_case
        Largest max tracking error over the stable cases and the case giving it.
    worst_peak_force
        Largest peak motor force over the stable cases, N.
    """

    tolerances: dict[str, float]
    cases: tuple[Perturbation, ...]
    all_stable: bool
    worst_norm: float
    worst_norm_case: Perturbation
    worst_tracking_error: float | None
    worst_tracking_case: Perturbation | None
    worst_peak_force: float | None


def perturbation_factors(uncertainty: Uncertainty) -> list[tuple[dict[str, float], bool]]:
    """Return (factors, is_corner) of every corner, then of ``samples`` seeded draws.

    With all tolerances zero there is a single corner: the nominal actuator.
    """
    tolerances = uncertainty.tolerances()
    names = list(tolerances)
    cases = []
    for signs in itertools.product((-1.0, 1.0), repeat=len(names)):
        corner = {n: 1 + sign * tolerances[n] for n, sign in zip(names, signs, strict=True)}
        cases.append((corner, True))
    rng = np.random.default_rng(uncertainty.seed)
    for _ in range(uncertainty.samples if names else 0):
        draws = rng.uniform(-1.0, 1.0, len(names))
        cases.append(({n: 1 + d * tolerances[n] for n, d in zip(names, draws, strict=True)}, False))
    return cases


def perturbed_spec(spec: Spec, factors: dict[str, float]) -> Spec:
    """Return ``spec`` with actuator parameters scaled by ``factors`` (weights unchanged)."""
    actuator = spec.actuator.model_copy(
        update={name: getattr(spec.actuator, name) * f for name, f in factors.items()}
    )
    return spec.model_copy(update={"actuator": actuator})


def assess_uncertainty(
    spec: Spec,
    controller: Lti,
    uncertainty: Uncertainty,
    delay: int | None = None,
) -> UncertaintyResult:
    """Evaluate ``controller`` over the tolerance box of ``uncertainty``.

    Parameters
    ----------
    spec
        The nominal spec (its weights and W_u stay those of the nominal design).
    controller
        The fixed controller.
    uncertainty
        Tolerances, sample count and seed.
    delay
        Given: ``controller`` is discrete (:class:`~sea_hinf.sampled_plant.SampledLti`, a
        ``design: sampled`` controller or a continuous one discretized at the spec's rate)
        and runs ``delay`` samples late; every actuator's
        loop is then the sampled one (the generalized plant ZOH-sampled with the delay, its
        discrete norm, the step between the samples): the loop as it runs.
    """
    cases = []
    for factors, corner in perturbation_factors(uncertainty):
        perturbed = perturbed_spec(spec, factors)
        stable, norm, metrics = _judge(perturbed, controller, delay)
        cases.append(Perturbation(factors, corner, stable, norm, metrics))
    stable_cases = [c for c in cases if c.stable]
    unstable = [c for c in cases if not c.stable]
    worst_norm_case = unstable[0] if unstable else max(cases, key=lambda c: c.norm)
    worst_tracking = (
        max(stable_cases, key=lambda c: c.metrics.max_tracking_error) if stable_cases else None
    )
    return UncertaintyResult(
        tolerances=uncertainty.tolerances(),
        cases=tuple(cases),
        all_stable=not unstable,
        worst_norm=np.inf if unstable else float(worst_norm_case.norm),
        worst_norm_case=worst_norm_case,
        worst_tracking_error=worst_tracking.metrics.max_tracking_error if worst_tracking else None,
        worst_tracking_case=worst_tracking,
        worst_peak_force=max((c.metrics.peak_force for c in stable_cases), default=None),
    )


def _judge(
    spec: Spec, controller: Lti, delay: int | None
) -> tuple[bool, float | None, StepMetrics | None]:
    """One actuator's loop: stable, its verified weighted norm and its step (None unstable)."""
    if delay is None:
        loop = build_generalized_plant(spec).close(controller)  # W_u the nominal, resolved
        if not loop.is_stable():
            return False, None, None
        return True, hinf_norm(loop), evaluate_controller(spec, controller).metrics
    T = controller.sample_time
    loop = as_sampled(build_sampled_plant(spec, 1.0 / T, delay).close(controller), T)
    if not loop.is_stable():
        return False, None, None
    return True, hinf_norm(loop, T), evaluate_sampled(spec, controller, delay).metrics


SAFETY_BOX = {"motor_mass": 0.1, "spring_stiffness": 0.1, "link_mass": 0.1}
"""The box a safe design is checked over when the spec gives no ``uncertainty``: +-10 % on
the masses and the spring (their names for a rotary actuator: the inertias)."""


@dataclass(frozen=True)
class BoxSafety:
    """A fixed controller's stability and passivity over a box of actuators.

    Attributes
    ----------
    tolerances
        Parameter name -> relative tolerance of the box.
    cases
        Actuators checked: every point of ``{1 - t, 1, 1 + t}`` per parameter.
    stable, passive
        How many of them the loop is stable on, and positive real on.
    unstable, not_passive
        The factors of the first case that is not stable (not passive), or None.
    """

    tolerances: dict[str, float]
    cases: int
    stable: int
    passive: int
    unstable: dict[str, float] | None
    not_passive: dict[str, float] | None


def assess_box_safety(
    spec: Spec, controller: Lti, tolerances: dict[str, float] | None = None
) -> BoxSafety:
    """Check ``controller`` for stability and passivity on every point of a 3-level box.

    ``tolerances`` default to the spec's ``uncertainty`` section, else :data:`SAFETY_BOX`.
    Each point closes the controller around the perturbed SEA
    (:func:`sea_hinf.loop.close_physical_loop`), tests the poles and, when stable, the
    exact positive-real test (:func:`sea_hinf.analysis.passivity.assess_passivity`).
    """
    if tolerances is None:
        tolerances = box_tolerances(spec)
    names = list(tolerances)
    stable = passive = 0
    unstable = not_passive = None
    levels = list(itertools.product((-1.0, 0.0, 1.0), repeat=len(names)))
    for signs in levels:
        factors = {n: 1 + s * tolerances[n] for n, s in zip(names, signs, strict=True)}
        loop = close_physical_loop(perturbed_spec(spec, factors), controller)
        if not loop.is_stable():
            unstable = unstable or factors
            not_passive = not_passive or factors
            continue
        stable += 1
        if assess_passivity(loop).passive:
            passive += 1
        else:
            not_passive = not_passive or factors
    return BoxSafety(dict(tolerances), len(levels), stable, passive, unstable, not_passive)


def box_tolerances(spec: Spec) -> dict[str, float]:
    """The box a safe design keeps stable on: the spec's ``uncertainty``, else
    :data:`SAFETY_BOX` in the names of the spec's actuator kind."""
    if spec.uncertainty:
        return spec.uncertainty.tolerances()
    if spec.actuator.kind == "linear":
        return dict(SAFETY_BOX)
    return {COUNTERPARTS.get(n, n): t for n, t in SAFETY_BOX.items()}
