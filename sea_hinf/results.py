"""What a design run produces: result types read by outputs, the CLI, batch and the API.

They sit below every module that reads them (outputs, batch, the pipeline) and above the
modules whose results they hold (synthesis, loop evaluation, analyses, requirements), so
that every import points down: the pipeline builds them, everything else only reads them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sea_hinf.analysis.as_it_runs import AsItRuns
from sea_hinf.analysis.assessment import Assessment
from sea_hinf.analysis.rate_coupling import RateCoupling
from sea_hinf.analysis.rate_sweep import RoutePoint
from sea_hinf.analysis.reduction import ReductionResult
from sea_hinf.analysis.responses import FrequencyResponses
from sea_hinf.analysis.safety import LoopSafety
from sea_hinf.analysis.sampled_loop import EncoderNoise
from sea_hinf.analysis.sampled_passivity import SampledPassivity
from sea_hinf.analysis.saturation import SaturationResult
from sea_hinf.analysis.uncertainty import UncertaintyResult
from sea_hinf.baseline import BaselineGains
from sea_hinf.errors import BaselineUnavailableError, DesignError
from sea_hinf.loop import Evaluation
from sea_hinf.lti import Lti
from sea_hinf.passive_design import PassiveDesign
from sea_hinf.plant import GeneralizedPlant
from sea_hinf.requirements import Check, CheckKind
from sea_hinf.sampled_schedule import SampledSchedule
from sea_hinf.schedule import Schedule
from sea_hinf.simulate import StepMetrics
from sea_hinf.spec import Spec
from sea_hinf.switching import SchedulePoint, SwitchedRun
from sea_hinf.synthesis import SynthesisResult
from sea_hinf.tune_spec import Tune


@dataclass(frozen=True)
class Design:
    """A verified H-infinity design of one spec, its evaluation and its requirement checks.

    Attributes
    ----------
    spec, plant
        The spec and its generalized plant (Fig. 4).
    synthesis
        The verified controller and the evidence for it (gamma bracket, norms).
    evaluation
        The controller closed around the noise-free SEA under the spec's force step.
    checks
        The spec's requirements applied to this design, in the spec's field order.
    responses
        The rendered impedance and the weighted loop's gain over frequency (for plots).
    analysis
        Passivity, saturation and what the spec configures (None: not analyzed).
    encoder_noise
        The motor-force noise the encoders' quantization causes on the controller that will
        run (None without ``implementation.encoder_resolution`` or a discrete controller).
    routes
        At ``implementation.control_rate_hz``, with its computation delay: the continuous
        design discretized, and (``design: sampled``) the sampled design, by route name
        (empty without a control rate).
    passive, unconstrained
        With ``synthesis.passive``: the delivered passive (or class-coupled-stable) design,
        and the unconstrained H-infinity optimum's step (``synthesis``), kept for the price
        of passivity. ``evaluation``, ``checks``, ``analysis`` and ``responses`` then
        describe the passive controller. None otherwise.
    running, baseline_running
        With ``implementation.control_rate_hz``: the discrete controller that runs (the
        sampled design, or the continuous one discretized), with its delay, in the loop that
        runs: against the spec's environment class at the rate, its margins and its
        admittance's passivity (:mod:`sea_hinf.analysis.as_it_runs`); and the
        passivity-based baseline's static gains in the same loop (None when the baseline
        cannot render the target).
    rate_saturation, rate_uncertainty
        With a control rate, the force step of the controller that runs with the applied
        force clipped at ``max_force``, in the loop that runs
        (:func:`sea_hinf.analysis.sampled_loop.assess_sampled_saturation`; beside
        ``analysis.saturation`` of a continuous design); and a sampled design's loop over
        the spec's ``uncertainty`` box as it runs (None without one; a continuous design's
        box is ``analysis.uncertainty``, of its continuous loop).
    rate_reduction
        A sampled design's requested reduction, done in discrete time and verified in the
        loop that runs (:func:`sea_hinf.analysis.reduction.assess_reduction`); the selected
        order is the controller that runs, and every ``rate_`` result is of it.
    """

    spec: Spec
    plant: GeneralizedPlant
    synthesis: SynthesisResult
    evaluation: Evaluation
    checks: tuple[Check, ...]
    responses: FrequencyResponses
    analysis: Assessment | None = None
    encoder_noise: EncoderNoise | None = None
    routes: tuple[tuple[str, RoutePoint], ...] = ()
    passive: PassiveDesign | None = None
    unconstrained: Evaluation | None = None
    running: AsItRuns | None = None
    baseline_running: AsItRuns | None = None
    rate_saturation: SaturationResult | None = None
    rate_uncertainty: UncertaintyResult | None = None
    rate_reduction: ReductionResult | None = None

    @property
    def controller(self) -> Lti:
        """The delivered controller ``u = K y``: the passive one when the spec asks for it."""
        return self.passive.controller if self.passive else self.synthesis.controller

    @property
    def norm(self) -> float:
        """Verified H-infinity norm of the weighted loop closed by the delivered controller."""
        return self.passive.weighted_norm if self.passive else self.synthesis.norm

    @property
    def metrics(self) -> StepMetrics:
        """Tracking and effort figures of the step test (see :class:`StepMetrics`)."""
        return self.evaluation.metrics

    @property
    def requirements_met(self) -> bool:
        """True when every requirement check passed."""
        return all(check.passed for check in self.checks)

    @property
    def gamma_bracket(self) -> tuple[float, float]:
        """``(lower, upper)``: the optimal gamma lies in between (upper is a verified norm)."""
        return self.synthesis.gamma_lower, self.synthesis.gamma_upper

    def controller_ss(self):  # -> control.StateSpace (python-control imports slowly)
        """Return the controller as a ``control.StateSpace``.

        Inputs ``y_<sensor>`` (the measurements, SI units), output ``u`` (motor force, N),
        sign convention ``u = K y`` (added to the motor force, paper Fig. 3).
        """
        return self.controller.to_control()

    def closed_loop_ss(self, weighted: bool = False):  # -> control.StateSpace
        """Return the closed loop as a ``control.StateSpace``.

        By default the physical loop, F_ext (N) to the SEA states and ``u``, without sensor
        noise: use it to simulate or to plot the rendered impedance. ``weighted=True``
        gives the generalized loop ``w -> z`` whose norm was verified against gamma.
        """
        if not weighted:
            return self.evaluation.loop.to_control()
        if self.passive:
            return self.plant.close(self.controller).to_control()
        return self.synthesis.closed_loop.to_control()


@dataclass(frozen=True)
class BaselineDesign:
    """The passivity-based baseline of one spec and its evaluation under the same step."""

    gains: BaselineGains
    controller: Lti
    evaluation: Evaluation


@dataclass(frozen=True)
class RateRow:
    """One controller in the sampled loop of ``compare --rate``, as it would run.

    Attributes
    ----------
    label
        Which controller (H-infinity discretized, sampled design, baseline, safe design).
    radius
        Spectral radius of the sampled loop alone (no environment), with the delay; inf
        when there is no controller (``reason``).
    metrics
        The force step in that loop (None when it is unstable or missing).
    coupling
        Against the spec's environment class at the rate (None when unstable alone or
        missing: then every environment is unstable).
    passivity
        Its admittance as it runs, passive or not (None when unstable alone or missing).
    reason
        Why the controller is missing (its design failed), else None.
    """

    label: str
    radius: float
    metrics: StepMetrics | None
    coupling: RateCoupling | None
    passivity: SampledPassivity | None = None
    reason: str | None = None

    @property
    def stable(self) -> bool:
        """True when the loop alone is stable at the rate."""
        return self.radius < 1.0


@dataclass(frozen=True)
class RateComparison:
    """Every controller of a comparison at one loop rate and computation delay."""

    rate_hz: float
    delay: int
    rows: tuple[RateRow, ...]


@dataclass(frozen=True)
class Comparison:
    """The controllers of one spec, the paper's Figs. 5 to 8; a side may be missing.

    Attributes
    ----------
    design, hinf_error
        The (unconstrained) H-infinity design, or the :class:`DesignError` that stopped it.
    baseline, baseline_error
        The baseline, or the :class:`BaselineUnavailableError` that says why it cannot exist.
    hinf_safety, baseline_safety, passive_safety
        Each existing loop's contact safety: passivity (the guarantee the baseline is built
        for and H-infinity does not ask for), the environment class and the margins.
    passive, passive_error
        The third controller (``compare --passive``, or a spec with ``synthesis.passive``):
        the passive design, or the :class:`DesignError` that stopped it; both None when it
        was not asked for.
    at_rate
        With ``compare --rate``: every controller in the sampled loop at that rate and
        delay (the baseline's static gains, the H-infinity design discretized, the design
        in discrete time, and the safe design discretized when asked for).
    """

    spec: Spec
    design: Design | None
    hinf_error: DesignError | None
    baseline: BaselineDesign | None
    baseline_error: BaselineUnavailableError | None
    hinf_safety: LoopSafety | None = None
    baseline_safety: LoopSafety | None = None
    passive: PassiveDesign | None = None
    passive_error: DesignError | None = None
    passive_safety: LoopSafety | None = None
    at_rate: RateComparison | None = None

    @property
    def passive_asked(self) -> bool:
        """True when the comparison has a passive side (designed or failed)."""
        return self.passive is not None or self.passive_error is not None


@dataclass(frozen=True)
class ScheduleDesign:
    """A scheduled family (``seahinf schedule``), its sampled design and the ramp it survives.

    Attributes
    ----------
    schedule
        The continuous members in one common realization (``schedule.json``), each verified
        against its own optimum.
    sampled
        The family designed for the sampled loop (``schedule.h``), at the spec's control
        rate (or 10 kHz), each member verified against its own sampled optimum.
    sampled_final_errors, sampled_peak_forces
        Per sampled member, its loop's link position at the end of the force step against
        the target's own response at that instant (relative), and its peak force.
    ramp_values, ramp_target
        The swept field's value at each sample of the ramp (:data:`sea_hinf.switching.RAMP`,
        model units) and the time-varying target's link position.
    ramp, ramp_independent
        The sampled loop through the ramp with a force step acting: the schedule
        interpolated at each sample, and the independent sampled H-infinity designs switched
        to the nearest grid value (state carried over).
    points
        Every member and every midpoint between neighbours in the sampled loop
        (:func:`sea_hinf.switching.measure_points`).
    checks
        The spec's requirements, each held by its worst point
        (:func:`sea_hinf.requirements.check_schedule`).
    couplings
        Each sampled member (``schedule.h`` at that grid value) against the spec's
        environment class at the loop rate, with its delay
        (:func:`sea_hinf.analysis.rate_coupling.assess_rate_coupling`).
    """

    schedule: Schedule
    sampled: SampledSchedule
    sampled_final_errors: tuple[float, ...]
    sampled_peak_forces: tuple[float, ...]
    ramp_values: np.ndarray
    ramp_target: np.ndarray
    ramp: SwitchedRun
    ramp_independent: SwitchedRun
    points: tuple[SchedulePoint, ...] = ()
    checks: tuple[Check, ...] = ()
    couplings: tuple[RateCoupling, ...] = ()


@dataclass(frozen=True)
class TuneTrial:
    """One trial: the knobs set, what the design measured, and whether it met the requirements.

    Attributes
    ----------
    number
        Optuna's trial number (0: the spec's own knob values, when inside the ranges).
    knobs
        Field -> value.
    metrics
        ``max_tracking_error``, ``peak_force``, ``gamma``, ``force_noise`` (None where not
        measured); empty when the design failed.
    checks
        The requirement checks as dictionaries (:meth:`sea_hinf.requirements.Check.as_dict`).
    failure
        Why no design came out (the design error's message), else None.
    """

    number: int
    knobs: dict[str, float]
    metrics: dict[str, float | None]
    checks: tuple[dict, ...]
    failure: str | None

    @property
    def feasible(self) -> bool:
        """A design came out and met every requirement."""
        return self.failure is None and all(c["passed"] for c in self.checks)

    def violations(self) -> dict[str, float]:
        """Relative amount by which each missed requirement is missed (a property: 1)."""
        return {c["name"]: violation(c) for c in self.checks if not c["passed"]}


@dataclass(frozen=True)
class TuneResult:
    """A finished study: every trial, the best feasible one and its design, and the front.

    Attributes
    ----------
    spec, data, tune, seed
        The spec tuned, its data as read (what ``tuned.yaml`` is written from), the section
        used and the seed.
    trials
        Every finished trial, in order.
    best
        The feasible trial of least objective (None when none met every requirement).
    design
        The best trial's design with every analysis (what ``synth tuned.yaml`` gives).
    front
        Numbers of the feasible trials no other feasible trial beats in both max tracking
        error and peak force.
    own
        The number of the trial run with the spec's own knob values (None when they lay
        outside the ranges, so that no trial did).
    """

    spec: Spec
    data: dict
    tune: Tune
    seed: int
    trials: tuple[TuneTrial, ...]
    best: TuneTrial | None
    design: Design | None
    front: tuple[int, ...]
    own: int | None = None

    def closest(self) -> TuneTrial | None:
        """The trial that came closest to the requirements (least total violation)."""
        designed = [t for t in self.trials if t.failure is None]
        return min(designed, key=lambda t: sum(t.violations().values()), default=None)


def violation(check: dict) -> float:
    """How far a missed check is from its limit, relative (a property or no value: 1)."""
    measured, limit = check["measured"], check["limit"]
    if check["kind"] == CheckKind.PROPERTY.value or measured is None or not limit:
        return 1.0
    return abs(measured - limit) / abs(limit)
