"""The controller on a real control loop: discretized, closed around the sampled SEA.

The synthesized controller is continuous; hardware runs it at a fixed rate. This module
discretizes it (Tustin by default, zero-order hold as an option), samples the SEA with a
zero-order hold at the same rate (exact for a motor force held between samples), closes
the loop in discrete time and checks what changes: stability (spectral radius of the
sampled closed loop), and the force step of the paper's Figs. 5 to 8 with the sampled
controller. By default the loop computes ``u[k]`` from ``y[k]`` within the sample; a
``delay`` of d samples applies it d periods later (``implementation.computation_delay``).
A controller designed in discrete time (``implementation.design: sampled``) is closed
around the same sampled SEA by :mod:`sea_hinf.analysis.sampled_loop`. A rate below the
rule of :mod:`sea_hinf.analysis.timing` is flagged even when the sampled loop happens to
remain stable.

Some controllers cannot be sampled at some rates at all: a pole at +1.23e7 rad/s held for
1 ms grows by e^12300, and a rate of 1e-300 Hz is a sample time of 1e300 s. Such a case is
a verdict (not stable, with the reason), never an exception or a floating-point warning.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from scipy import linalg

from sea_hinf.analysis.timing import SAMPLES_PER_MODE, required_loop_rate
from sea_hinf.lti import Lti, connect, lower_lft
from sea_hinf.plant import CONTROL, build_desired, build_physical_loop_plant
from sea_hinf.sampled_plant import (
    APPLIED,
    bound_spectral_radius,
    build_delay,
    sample_system,
    zoh_matrices,
)
from sea_hinf.simulate import BLOCK, StepMetrics, StepResponse, iterate_states, measure_step
from sea_hinf.spec import Spec
from sea_hinf.spec_fields import MIN_RATE_HZ

Method = Literal["tustin", "zoh"]
MAX_STEPS = 200_000
"""Most samples simulated; a longer run is cut (and says so) to keep reports fast."""
MAX_GROWTH = 0.9 * np.log(np.finfo(float).max)
"""Largest ``Re(p) * T`` a zero-order hold is tried at: ``exp(p T)`` would exceed 1e277, and
the products of the loop algebra would overflow double precision (1.8e308)."""


@dataclass(frozen=True)
class DiscreteController:
    """``x[k+1] = A x[k] + B y[k]``, ``u[k] = C x[k] + D y[k]``, run every ``sample_time``.

    ``inputs`` are the measurements in order (as in the continuous controller); the
    output is the motor force u (N), with the sign convention ``u = K y``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...]
    sample_time: float
    method: Method | Literal["designed sampled"]
    """How the discrete form was found: a discretization of the continuous controller, or
    the design in discrete time (``implementation.design: sampled``)."""

    @property
    def order(self) -> int:
        """Number of controller states."""
        return self.A.shape[0]

    def as_lti(self) -> Lti:
        """Return the matrices in an :class:`Lti` container (for the LFT algebra only)."""
        states = tuple(f"xk{i}" for i in range(self.order))
        return Lti(self.A, self.B, self.C, self.D, self.inputs, ("u",), states)


@dataclass(frozen=True)
class SamplingResult:
    """The controller run at ``rate_hz`` in a sampled loop.

    Attributes
    ----------
    rate_hz, method
        Control rate and discretization method.
    controller
        The discrete controller (what a C header exports); its matrices are NaN when the
        loop cannot be sampled (``reason``), and then it must not be exported.
    stable
        True when the sampled closed loop is stable (spectral radius < 1): the verdict on
        the controller that is deployed.
    spectral_radius
        Largest closed-loop eigenvalue magnitude of the sampled loop (inf when it cannot be
        sampled).
    required_rate_hz
        The rate the continuous controller's fastest pole asks for (timing rule).
    too_slow
        ``rate_hz < required_rate_hz``.
    warning
        A sentence for reports when the rate is too slow or the loop unstable, else None.
    response, desired_response
        The force step at the sample instants (None when unstable).
    metrics
        Its step metrics (None when unstable).
    simulated_duration
        Simulated time, s: the spec's duration, or less when cut at :data:`MAX_STEPS`.
    reason
        Why the controller or the SEA cannot be sampled at this rate (None when they can).
    implementable
        The slowest rate the controller does its job at (:func:`find_implementable_rate`).
    delay
        Samples of computation delay in the loop checked (``u[k]`` applied at ``k + delay``).
    """

    rate_hz: float
    method: Method
    controller: DiscreteController
    stable: bool
    spectral_radius: float
    required_rate_hz: float
    too_slow: bool
    warning: str | None
    response: StepResponse | None
    desired_response: StepResponse | None
    metrics: StepMetrics | None
    simulated_duration: float
    reason: str | None = None
    implementable: ImplementableRate | None = None
    delay: int = 0


@dataclass(frozen=True)
class ImplementableRate:
    """The slowest rate at which a continuous controller, discretized, still does its job.

    Attributes
    ----------
    rate_hz
        The slowest rate found at which the sampled loop (``method``, ``delay`` samples of
        computation delay) is stable with a max tracking error of at most ``max_error``;
        None when even ``highest_hz`` fails.
    failing_hz
        The fastest rate found to fail below ``rate_hz`` (None when ``rate_hz`` is the
        lowest rate searched): the boundary lies between the two.
    delay, method, max_error, highest_hz
        What was searched: delay (samples), discretization, tracking bound (1), upper rate.
    """

    rate_hz: float | None
    failing_hz: float | None
    delay: int
    method: Method
    max_error: float
    highest_hz: float


def discretize_controller(
    controller: Lti, rate_hz: float, method: Method = "tustin"
) -> DiscreteController:
    """Return the controller discretized at ``rate_hz`` (Tustin keeps its DC gain exactly).

    Tustin: ``s = (2/T) (z - 1)/(z + 1)``, i.e. with ``M = (I - A T/2)^-1``:
    ``A_d = M (I + A T/2)``, ``B_d = M B T``, ``C_d = C M``, ``D_d = D + C M B T/2``
    (the same matrices as ``scipy.signal.cont2discrete``'s bilinear method, without the
    0.4 s import of ``scipy.signal`` in every synth). ZOH: :func:`zoh_matrices`.
    """
    dt = 1.0 / rate_hz
    A, B, C, D = controller.A, controller.B, controller.C, controller.D
    if method == "zoh":
        Ad, Bd = zoh_matrices(A, B, dt)
        return DiscreteController(Ad, Bd, C.copy(), D.copy(), controller.inputs, dt, method)
    eye = np.eye(controller.order)
    lu = linalg.lu_factor(eye - A * dt / 2)
    Bd = linalg.lu_solve(lu, B * dt)
    Ad = linalg.lu_solve(lu, eye + A * dt / 2)
    Cd = linalg.lu_solve(lu, C.T, trans=1).T
    return DiscreteController(Ad, Bd, Cd, D + C @ Bd / 2, controller.inputs, dt, method)


def assess_sampling(
    spec: Spec, controller: Lti, rate_hz: float, method: Method = "tustin", delay: int = 0
) -> SamplingResult:
    """Run ``controller`` at ``rate_hz`` on the ZOH-sampled SEA of ``spec``.

    Parameters
    ----------
    spec
        Actuator, sensors (the controller's inputs), target and the force step.
    controller
        Continuous controller ``u = K y`` of the spec's sensors.
    rate_hz
        Control loop rate, Hz.
    method
        ``"tustin"`` (bilinear; keeps stability of the controller and its DC gain) or
        ``"zoh"`` (holds the measurements; adds about half a sample of delay).
    delay
        Samples between reading ``y[k]`` and applying ``u[k]`` (computation delay).
    """
    plant = build_physical_loop_plant(spec)
    discrete, loop, reason = _close_sampled_loop(plant, controller, rate_hz, method, delay)
    radius = np.inf if loop is None else _spectral_radius(loop)
    stable = radius < 1.0
    required = required_loop_rate(controller.poles())
    steps = min(int(np.floor(spec.simulation.duration * rate_hz)), MAX_STEPS) if stable else 0
    response = desired_response = metrics = None
    if stable:
        amplitude = spec.simulation.step
        desired = build_desired(spec)
        response = simulate_discrete_step(loop, amplitude, steps, discrete.sample_time)
        desired_response = simulate_discrete_step(
            sample_system(desired, discrete.sample_time), amplitude, steps, discrete.sample_time
        )
        metrics = measure_step(
            lower_lft(plant, controller),  # DC gains are kept
            desired,
            response,
            desired_response,
            spec.sea.max_force,
            spec.simulation.settling_band,
        )
    return SamplingResult(
        rate_hz=rate_hz,
        method=method,
        controller=discrete,
        stable=stable,
        spectral_radius=radius,
        required_rate_hz=required,
        too_slow=rate_hz < required,
        warning=_warning(rate_hz, required, radius, reason),
        response=response,
        desired_response=desired_response,
        metrics=metrics,
        simulated_duration=steps * discrete.sample_time if steps else 0.0,
        reason=reason,
        delay=delay,
    )


def delay_plant(plant: Lti, sample_time: float, delay: int) -> Lti:
    """Return the physical loop plant ZOH-sampled, its force applied ``delay`` samples late.

    Inputs ``[F_ext, u]`` (u commanded), outputs as :func:`build_physical_loop_plant`'s
    with ``u`` the force applied to the motor.
    """
    sampled = sample_system(plant, sample_time)
    if delay == 0:
        return sampled
    rename = {CONTROL: APPLIED}
    held = replace(
        sampled,
        inputs=tuple(rename.get(n, n) for n in sampled.inputs),
        outputs=tuple(f"{n}_held" if n == CONTROL else n for n in sampled.outputs),
    )
    outputs = tuple(rename.get(n, n) for n in plant.outputs)
    joined = connect([held, build_delay(delay)], plant.inputs, outputs)
    return replace(joined, outputs=plant.outputs)


def find_implementable_rate(
    spec: Spec,
    controller: Lti,
    delay: int,
    max_error: float,
    method: Method = "tustin",
    highest_hz: float = 1e5,
    resolution: float = 1.02,
) -> ImplementableRate:
    """Bisect (geometrically) on the rate for the slowest one the controller works at.

    "Works" is :func:`assess_sampling`'s loop stable and its max tracking error at most
    ``max_error``. The search assumes one boundary between ``MIN_RATE_HZ`` and
    ``highest_hz`` (faster sampling approaches the continuous loop); it stops when the
    passing and failing rates are within ``resolution`` of each other.
    """

    def works(rate: float) -> bool:
        result = assess_sampling(spec, controller, rate, method, delay)
        return result.stable and result.metrics.max_tracking_error <= max_error

    found = ImplementableRate(None, highest_hz, delay, method, max_error, highest_hz)
    if not works(highest_hz):
        return found
    if works(MIN_RATE_HZ):
        return replace(found, rate_hz=MIN_RATE_HZ, failing_hz=None)
    low, high = MIN_RATE_HZ, highest_hz
    while high / low > resolution:
        middle = float(np.sqrt(low * high))
        low, high = (low, middle) if works(middle) else (middle, high)
    return replace(found, rate_hz=high, failing_hz=low)


def deployment_failure(result: SamplingResult) -> str | None:
    """Return why the sampled (deployed) controller fails, or None if its loop is stable."""
    where = f"at {result.rate_hz:.6g} Hz ({result.method}, {_samples(result.delay)} of delay)"
    if result.reason is not None:
        return f"the controller cannot be run {where}: {result.reason}"
    if not result.stable:
        return (
            f"the sampled closed loop {where} is unstable: spectral radius "
            f"{result.spectral_radius:.6g} (stable below 1)"
        )
    return None


def _samples(count: int) -> str:
    return f"{count} sample" + ("" if count == 1 else "s")


def simulate_discrete_step(
    system: Lti, amplitude: float, steps: int, sample_time: float
) -> StepResponse:
    """Return the response of a discrete system (matrices in ``system``) to a step."""
    states = iterate_states(system.A, system.B[:, 0] * amplitude, steps + 1, BLOCK)
    outputs = states @ system.C.T + system.D[:, 0] * amplitude
    time = np.arange(steps + 1) * sample_time
    return StepResponse(time, outputs, system.outputs, amplitude)


def run_controller(controller: DiscreteController, measurements: np.ndarray) -> np.ndarray:
    """Return ``u[k]`` for a sequence of measurements ``y[k]`` (rows), from ``x[0] = 0``.

    The reference for the C header's ``seahinf_step``: same order of operations.
    """
    x = np.zeros(controller.order)
    forces = np.empty(len(measurements))
    for k, y in enumerate(measurements):
        forces[k] = (controller.C @ x + controller.D @ y)[0]
        x = controller.A @ x + controller.B @ y
    return forces


def _close_sampled_loop(
    plant: Lti, controller: Lti, rate_hz: float, method: Method, delay: int = 0
) -> tuple[DiscreteController, Lti | None, str | None]:
    """Return the discrete controller and the sampled loop, or why they cannot be had.

    Overflow is predicted where it can be (a pole's growth over one sample) and otherwise
    detected (non-finite matrices); numpy's and LAPACK's warnings on the way are silenced
    because the result says what went wrong.
    """
    reason = _sampling_problem(controller, rate_hz, method)
    if reason is None:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", linalg.LinAlgWarning)
            try:
                discrete = discretize_controller(controller, rate_hz, method)
                sampled = delay_plant(plant, discrete.sample_time, delay)
                # The LFT algebra is the same in discrete time: close u[k] = K_d y[k].
                loop = lower_lft(sampled, discrete.as_lti())
            except (ValueError, linalg.LinAlgError):  # non-finite intermediate matrices
                loop = None
        if loop is not None and np.all(np.isfinite(loop.A)) and np.all(np.isfinite(loop.C)):
            return discrete, loop, None
        reason = f"the sampled matrices overflow double precision (sample time {1 / rate_hz:.3g} s)"
    undefined = [np.full_like(m, np.nan) for m in (controller.A, controller.B, controller.C)]
    dt = 1 / rate_hz if rate_hz > 0 and np.isfinite(1 / rate_hz) else np.inf
    nan_d = np.full_like(controller.D, np.nan)
    return DiscreteController(*undefined, nan_d, controller.inputs, dt, method), None, reason


def _sampling_problem(controller: Lti, rate_hz: float, method: Method) -> str | None:
    """Return why sampling at ``rate_hz`` cannot work, where that is known beforehand.

    The SEA's poles are passive (real parts at most 0): its overflow at absurd sample times
    is detected afterwards, as non-finite matrices.
    """
    if not (np.isfinite(rate_hz) and rate_hz > 0 and np.isfinite(1 / rate_hz)):
        return f"the control rate must be a positive finite number of Hz, got {rate_hz!r}"
    poles = controller.poles()
    if method == "zoh" and len(poles) and np.max(poles.real) / rate_hz > MAX_GROWTH:
        pole = poles[np.argmax(poles.real)]
        return (
            f"a controller pole at {pole.real:+.4g} rad/s grows by e^{pole.real / rate_hz:.4g} "
            f"over one sample of {1 / rate_hz:.3g} s, beyond double precision"
        )
    return None


def _spectral_radius(loop: Lti) -> float:
    """Return the largest eigenvalue magnitude, bounded for rounding
    (:func:`sea_hinf.sampled_plant.bound_spectral_radius`; inf when it cannot be computed
    finitely)."""
    with np.errstate(all="ignore"):
        radius = bound_spectral_radius(loop.A)
    return radius if np.isfinite(radius) else np.inf


def _warning(rate_hz: float, required: float, radius: float, reason: str | None) -> str | None:
    parts = []
    if reason is not None:
        parts.append(f"the controller cannot be sampled at {rate_hz:.6g} Hz: {reason}")
    elif radius >= 1.0:
        parts.append(
            f"the sampled closed loop is UNSTABLE at {rate_hz:.6g} Hz (spectral radius "
            f"{radius:.6g})"
        )
    if rate_hz < required:
        parts.append(
            f"{rate_hz:.6g} Hz is below the {required:.6g} Hz the controller's fastest pole "
            f"needs ({SAMPLES_PER_MODE:g} samples per period); raise the rate, or raise "
            "synthesis.sensor_noise to slow the controller's poles"
        )
    return "; ".join(parts) + "." if parts else None
