"""Pass/fail checks of a finished design against its spec's ``requirements:`` section.

``seahinf synth`` reports them and ``seahinf batch`` turns them into CI verdicts: a spec
whose design exists but misses a limit is *missed*, exit code 1. Each check records the
measured value, the limit and the verdict, so that a report says by how much it missed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

from sea_hinf.analysis.as_it_runs import AsItRuns
from sea_hinf.analysis.assessment import Assessment
from sea_hinf.analysis.coupled import assess_coupled_stability
from sea_hinf.analysis.discretization import assess_sampling
from sea_hinf.analysis.margins import assess_margins
from sea_hinf.analysis.passivity import assess_passivity
from sea_hinf.analysis.rate_sweep import RoutePoint
from sea_hinf.analysis.safety import environment_class
from sea_hinf.analysis.sampled_loop import EncoderNoise
from sea_hinf.analysis.sampled_passivity import SampledPassivity
from sea_hinf.analysis.sweep import PARAMETERS
from sea_hinf.errors import SpecIssue
from sea_hinf.loop import Evaluation
from sea_hinf.lti import Lti
from sea_hinf.plant import build_physical_loop_plant
from sea_hinf.quantities import loop_rate
from sea_hinf.reproducible import single_threaded_blas
from sea_hinf.spec import Spec
from sea_hinf.switching import SchedulePoint


class CheckKind(str, Enum):
    """What a requirement bounds: a measured number, or a property the design must have."""

    LIMIT = "limit"
    """``measured`` is a number held to the bound ``limit``."""
    PROPERTY = "property"
    """``measured`` is True or False; the design must have the property."""

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class Check:
    """One requirement applied to one design.

    Attributes
    ----------
    name
        The requirement's field in the spec, e.g. ``max_overshoot``.
    measured
        What the design achieved; None when it has no value (a step that never settles).
    limit
        The bound ``measured`` is held to (``True`` for a required property such as
        passivity).
    unit
        Unit of ``measured`` and ``limit`` (``1`` for ratios, empty for properties).
    passed
        Whether the design meets it.
    upper
        True when ``limit`` is an upper bound on ``measured``.
    detail
        What was measured, when the name alone does not say it.
    kind
        A numeric limit or a required property.
    """

    name: str
    measured: float | bool | None
    limit: float | bool
    unit: str
    passed: bool
    upper: bool = True
    detail: str = ""
    kind: CheckKind = CheckKind.LIMIT

    def describe(self) -> str:
        """Return e.g. ``max_peak_force: 9.83 N > limit 5 N``, for messages and JUnit."""
        note = f" ({self.detail})" if self.detail else ""
        if self.kind is CheckKind.PROPERTY:
            return f"{self.name}: {'yes' if self.measured else 'no'} (required: yes){note}"
        unit = "" if self.unit == "1" else f" {self.unit}"
        if self.measured is None:
            return f"{self.name}: none (limit {self.limit:.4g}{unit}){note}"
        if self.unbounded:
            return f"{self.name}: infinite (limit {self.limit:.4g}{unit}){note}"
        op = ("<=" if self.upper else ">=") if self.passed else (">" if self.upper else "<")
        return f"{self.name}: {self.measured:.4g}{unit} {op} limit {self.limit:.4g}{unit}{note}"

    @property
    def unbounded(self) -> bool:
        """True when the measured value is infinite (a margin with no crossover)."""
        return isinstance(self.measured, float) and math.isinf(self.measured)

    def as_dict(self) -> dict:
        """Return the check as plain data for report.json and summary.json (an infinite
        measure, which JSON cannot hold, is ``measured: null`` with ``unbounded: true``)."""
        return {
            "name": self.name,
            "measured": None if self.unbounded else self.measured,
            "unbounded": self.unbounded,
            "limit": self.limit,
            "unit": self.unit,
            "passed": self.passed,
            "detail": self.detail,
            "kind": self.kind.value,
        }


def _held_as_it_runs(
    spec: Spec,
    name: str,
    measured: float | None,
    limit: float,
    unit: str,
    running: RoutePoint | None,
) -> Check:
    """An upper limit held on the continuous loop and, for a step figure, on the loop that
    runs at the rate (the worse one is the measured value)."""
    sampled = {"max_tracking_error": "max_tracking_error", "max_peak_force": "peak_force"}
    if running is None or name not in sampled:
        return Check(name, measured, limit, unit, measured is not None and measured <= limit)
    at_rate = getattr(running, sampled[name]) if running.stable else None
    suffix = "" if unit == "1" else f" {unit}"
    shown = "unstable" if at_rate is None else f"{at_rate:.4g}{suffix}"
    impl = spec.implementation
    other = "the full-order design" if impl.design == "sampled" else "continuous"  # reduced
    detail = (
        f"the loop that runs, at {loop_rate(impl.control_rate_hz)} with "
        f"{impl.computation_delay} sample(s) of delay: {shown}; {other}: {measured:.4g}{suffix}"
    )
    worst = None if measured is None or at_rate is None else max(measured, at_rate)
    return Check(name, worst, limit, unit, worst is not None and worst <= limit, True, detail)


@single_threaded_blas  # see sea_hinf.reproducible
def check_requirements(
    spec: Spec,
    controller: Lti,
    norm: float,
    evaluation: Evaluation,
    analysis: Assessment | None,
    as_it_runs: AsItRuns | None = None,
    running: RoutePoint | None = None,
    encoder_noise: EncoderNoise | None = None,
) -> tuple[Check, ...]:
    """Return one :class:`Check` per requirement the spec sets, in the spec's field order.

    ``controller`` is the delivered one (the passive design's with ``synthesis.passive``),
    ``norm`` the verified H-infinity norm of its weighted loop, ``evaluation`` its step.

    ``max_peak_force`` is always checked (its default is the actuator's ``max_force``).
    ``passive`` tests the rendered admittance F_ext -> link velocity of the physical loop
    (:func:`~sea_hinf.analysis.passivity.assess_passivity`); ``min_sample_rate`` closes
    the designed controller, Tustin-discretized, around the ZOH-sampled SEA at that rate
    (:func:`~sea_hinf.analysis.discretization.assess_sampling`) and asks for a stable loop.
    With ``as_it_runs`` (a control rate: the discrete loop that runs, with its delay),
    ``coupled_stable`` is held on it and on the continuous one when it was analysed, the
    margin requirements on it, and ``passive`` on its admittance as well. With
    ``running`` (the continuous design discretized at the spec's rate, with its delay: the
    loop that runs) ``max_tracking_error`` and ``max_peak_force`` are held on the worse of
    the two loops (a 99.85 N continuous peak passed a 100 N limit while the loop that runs
    peaked at 107 N); for a reduced sampled design ``running`` is the reduced controller's
    loop. ``max_force_noise_rms`` is held on ``encoder_noise``, the loop that
    runs with the spec's encoders (a missing figure misses it).
    """
    rate_coupling = as_it_runs.coupling if as_it_runs is not None else None
    rate_margins = as_it_runs.margins if as_it_runs is not None else None
    req = spec.requirements
    metrics = evaluation.metrics
    checks: list[Check] = []
    upper_limits = (
        ("max_gamma", norm, "1"),
        ("max_tracking_error", metrics.max_tracking_error, "1"),
        ("max_overshoot", metrics.overshoot, "1"),
        ("max_settling_time", metrics.settling_time, "s"),
        ("max_peak_force", metrics.peak_force, spec.units.force.unit),
    )
    for name, measured, unit in upper_limits:
        limit = getattr(req, name)
        if limit is not None:
            checks.append(_held_as_it_runs(spec, name, measured, limit, unit, running))
    if req.passive:
        at_rate = as_it_runs.passivity if as_it_runs is not None else None
        checks.append(_passive_check(spec, evaluation, analysis, at_rate))
    if req.coupled_stable and rate_coupling is not None:  # the loop that runs: at its rate
        worst = rate_coupling.worst
        detail = (
            f"at {loop_rate(rate_coupling.rate_hz)}, {rate_coupling.delay} sample(s) of delay: "
            f"{rate_coupling.unstable} of {rate_coupling.environments} sampled environments "
            f"unstable; worst {spec.units.environment(worst.mass, worst.damping, worst.stiffness)}"
            f": spectral radius {rate_coupling.radius:.8g}"
        )
        if rate_coupling.unproven:
            detail += f"; in doubt: {rate_coupling.describe_doubt(spec.units)}"
        stable = rate_coupling.stable
        if analysis is not None and not analysis.safety.coupled.stable:  # nothing contradicts
            stable = False
            detail += "; the continuous loop is not stable in the class"
        checks.append(Check("coupled_stable", stable, True, "", stable, True, detail,
                            CheckKind.PROPERTY))  # fmt: skip
    elif req.coupled_stable:
        coupled = (  # design() has already tested it unless analyses were skipped
            analysis.safety.coupled
            if analysis is not None
            else assess_coupled_stability(evaluation.loop, environment_class(spec.environment))
        )
        worst = coupled.worst
        where = spec.units.environment(worst.mass, worst.damping, worst.stiffness)
        detail = f"worst environment {where}: growth rate {coupled.growth_rate:.3g} 1/s"
        checks.append(
            Check("coupled_stable", coupled.stable, True, "", coupled.stable, True, detail,
                  CheckKind.PROPERTY)
        )  # fmt: skip
    margin_limits = (("min_gain_margin", "dB"), ("min_phase_margin", "deg"),
                     ("min_delay_margin", "s"))  # fmt: skip
    if any(getattr(req, name) is not None for name, _ in margin_limits):
        margins = rate_margins or (  # design() has computed them unless analyses were skipped
            analysis.safety.margins
            if analysis is not None
            else assess_margins(build_physical_loop_plant(spec, list(
                s.removeprefix("y_") for s in controller.inputs)), controller)
        )  # fmt: skip
        detail = "loop broken at the motor force, every crossover"
        if rate_margins is not None:
            impl = spec.implementation
            detail = (f"the loop that runs, at {loop_rate(impl.control_rate_hz)} with "
                      f"{impl.computation_delay} sample(s) of delay: {detail}")  # fmt: skip
        for name, unit in margin_limits:
            limit = getattr(req, name)
            if limit is None:
                continue
            measured = {  # the smaller side: a conditionally stable loop also has a lower one
                "min_gain_margin": min(margins.gain_margin_db, -margins.lower_gain_margin_db),
                "min_phase_margin": abs(margins.phase_margin),
                "min_delay_margin": margins.delay_margin,
            }[name]
            passed = margins.closed_loop_stable and measured >= limit
            default = name not in req.model_fields_set  # filled by Spec: a safe sampled design
            why = (f"{detail}; the floor of a design sold as safe, unless requirements.{name} "
                   "sets another" if default else detail)  # fmt: skip
            checks.append(Check(name, float(measured), limit, unit, passed, False, why))
    if req.max_force_noise_rms is not None:
        rms = encoder_noise.rms_force if encoder_noise is not None else None
        detail = ("not computed: the loop that runs is unstable" if rms is None
                  else "unbounded: a pole of the loop that runs is within 1e-5 of the unit "
                  "circle" if math.isinf(rms)
                  else "the encoders' quantization through the loop that runs")  # fmt: skip
        limit = req.max_force_noise_rms
        passed = rms is not None and rms <= limit
        unit = spec.units.force.unit
        checks.append(Check("max_force_noise_rms", rms, limit, unit, passed, True, detail))
    if req.min_sample_rate is not None:
        delay = spec.implementation.computation_delay
        sampled = assess_sampling(spec, controller, req.min_sample_rate, delay=delay)
        detail = (
            f"spectral radius of the loop sampled at {req.min_sample_rate:g} Hz, "
            f"{sampled.method}, {delay} sample(s) of delay; stable below 1"
        )
        radius = sampled.spectral_radius
        checks.append(Check("min_sample_rate", radius, 1.0, "1", sampled.stable, True, detail))
    return tuple(checks)


def _passive_check(
    spec: Spec,
    evaluation: Evaluation,
    analysis: Assessment | None,
    at_rate: SampledPassivity | None,
) -> Check:
    """``passive``: the continuous loop's admittance (unless only the sampled loop exists)
    and, with a control rate, the admittance of the loop that runs; both must be passive."""
    passed, details, admittance = True, [], spec.units.admittance.unit
    if analysis is not None or at_rate is None:  # design() has tested it unless skipped
        result = analysis.safety.passivity if analysis is not None else assess_passivity(
            evaluation.loop)  # fmt: skip
        passed = result.passive
        details.append(
            f"min Re Y(jw) = {result.min_real:.3g} {admittance} at {result.at_frequency:.4g} rad/s"
            if result.stable
            else "the admittance F_ext -> link velocity is unstable"
        )
    if at_rate is not None:
        passed = passed and at_rate.passive
        where = (f"min eig He G = {at_rate.min_real:.3g} {admittance}, worst "
                 f"{spec.units.force_word} at "
                 f"{at_rate.at_frequency:.4g} rad/s" if at_rate.stable
                 else "the loop is unstable")  # fmt: skip
        details.append(f"the loop that runs, at {loop_rate(at_rate.rate_hz)} with "
                       f"{at_rate.delay} sample(s) of delay: {where}")  # fmt: skip
    return Check("passive", passed, True, "", passed, True, "; ".join(details),
                 CheckKind.PROPERTY)  # fmt: skip


def missed_requirements(checks: tuple[Check, ...]) -> list[Check]:
    """Return the checks that failed."""
    return [check for check in checks if not check.passed]


SCHEDULE_UNCHECKED = ("max_overshoot", "max_settling_time", "passive", "coupled_stable",
                      "min_gain_margin", "min_phase_margin", "min_delay_margin",
                      "min_sample_rate", "max_force_noise_rms")  # fmt: skip
"""Requirements ``seahinf schedule`` does not check (yet): it refuses a spec that sets one."""


def schedule_refusals(spec: Spec, rate: float, steps: int) -> list[SpecIssue]:
    """The spec's settings a schedule cannot honour: one issue each (exit code 2).

    ``steps``: samples of the schedule's step at its loop ``rate``, Hz (two are needed).
    """
    req = spec.requirements
    issues = [
        SpecIssue(f"requirements.{name}", "seahinf schedule does not check this requirement "
                  "(it checks max_gamma, max_tracking_error and max_peak_force on every member "
                  "and midpoint); remove it to schedule, or design one target with synth")
        for name in SCHEDULE_UNCHECKED
        if getattr(req, name) not in (None, False)
    ]  # fmt: skip
    if spec.synthesis.passive:
        message = "seahinf schedule designs H-infinity members only, which are not passive"
        issues.append(SpecIssue("synthesis.passive", f"{message}; remove it to schedule"))
    if steps < 2:
        short = f"{spec.simulation.duration:g} s is under two samples of the {rate:g} Hz loop"
        issues.append(SpecIssue("simulation.duration", short))
    return issues


def check_schedule(
    spec: Spec, parameter: str, points: Sequence[SchedulePoint]
) -> tuple[Check, ...]:
    """Return the schedule's checks: each requirement held by its worst member or midpoint."""
    req = spec.requirements
    unit = spec.units.force.unit
    parameter_unit = getattr(spec.units, PARAMETERS[parameter][1]).unit
    fields = (
        ("max_gamma", "norm", "1"),
        ("max_tracking_error", "max_tracking_error", "1"),
        ("max_peak_force", "peak_force", unit),
    )
    checks = []
    for name, attribute, field_unit in fields:
        limit = getattr(req, name)
        measured = [p for p in points if getattr(p, attribute) is not None]
        if limit is None or not measured:
            continue
        worst = max(measured, key=lambda p: getattr(p, attribute))
        value = getattr(worst, attribute)
        detail = (f"worst of {len(measured)} sampled loops at {parameter} {worst.value:g} "
                  f"{parameter_unit} ({worst.where})")  # fmt: skip
        checks.append(Check(name, value, limit, field_unit, value <= limit, True, detail))
    return tuple(checks)
