"""The force step with the motor force clipped at the actuator's ``max_force``.

The synthesis only penalizes force through W_u; nothing stops the linear controller from
asking for more than the motor can give when the step is large. This simulates the real,
nonlinear loop ``u = clip(K y, -max_force, max_force)`` with the controller's state running
on (no anti-windup, as the synthesized controller has none) and reports whether, when and
for how long the force saturates, and how much the tracking degrades.

Integration is exact within each regime: the loop is linear while ``|K y| <= max_force``
and, while saturated, linear again with a constant motor force. Each regime's
zero-order-hold transition matrix is exact for a constant F_ext step, so the only error
is in the switching instants, resolved to ``SUBSTEPS`` sub-steps per output sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sea_hinf.analysis.discretization import zoh_matrices
from sea_hinf.loop import Evaluation, evaluate_controller
from sea_hinf.lti import Lti
from sea_hinf.plant import build_physical_loop_plant
from sea_hinf.simulate import StepMetrics, StepResponse, measure_step
from sea_hinf.spec import Spec

SUBSTEPS = 10
"""Sub-steps per output sample at which a regime change can happen."""
CHUNK = 64
"""Output samples per stretch of precomputed powers: memory about ``CHUNK * SUBSTEPS`` times
the loop order, 4 to 9 arrays; a longer stretch of one regime is simply continued."""
LOOKAHEAD = 8
"""Sub-steps predicted first; the rest of the stretch only when no switch is among them
(a loop that switches often pays for few predictions)."""


@dataclass(frozen=True)
class SaturationResult:
    """The clipped force step against the linear one.

    Attributes
    ----------
    max_force
        The clipping level, N.
    saturated
        True when the commanded force exceeded ``max_force`` at any time.
    saturated_time
        Total time spent saturated, s.
    first_saturation, last_saturation
        Start of the first and end of the last saturated interval, s (None if never).
    peak_command
        Largest ``|K y|`` the controller asked for in the clipped loop, N.
    clipped, linear
        Step metrics of the clipped and of the unclipped loop.
    response, linear_response, desired_response
        The clipped and the linear loop's step (outputs ``link_position`` and ``u``) and the
        desired one, on the spec's time grid.
    """

    max_force: float
    saturated: bool
    saturated_time: float
    first_saturation: float | None
    last_saturation: float | None
    peak_command: float
    clipped: StepMetrics
    linear: StepMetrics
    response: StepResponse
    linear_response: StepResponse
    desired_response: StepResponse

    @property
    def degradation(self) -> float:
        """Increase of the max tracking error due to clipping (clipped - linear), 1."""
        return self.clipped.max_tracking_error - self.linear.max_tracking_error

    @property
    def diverged(self) -> bool:
        """True when the clipped loop grew without bound (windup: an unstable controller run
        open loop while the force is clipped): its step overflowed, and its figures mean
        nothing (reports say "diverges", never NaN)."""
        finite = np.isfinite(self.peak_command) and np.all(np.isfinite(self.response.outputs))
        return not finite


def assess_saturation(
    spec: Spec,
    controller: Lti,
    evaluation: Evaluation | None = None,
    anti_windup: np.ndarray | None = None,
) -> SaturationResult:
    """Simulate the spec's force step with the motor force clipped at ``max_force``.

    ``evaluation`` is the controller's own :func:`~sea_hinf.loop.evaluate_controller` on
    ``spec``, when the caller has it: its loop, linear step and metrics are then reused
    rather than computed again (they are the same). ``anti_windup``: the gain L of the
    controller's observer form (:mod:`sea_hinf.analysis.anti_windup`), whose state is then
    driven by the applied force while clipped; None: the state runs on (windup).
    """
    plant = build_physical_loop_plant(spec)
    settings = spec.simulation
    limit = spec.sea.max_force
    if evaluation is None:
        evaluation = evaluate_controller(spec, controller)
    loop, desired = evaluation.loop, evaluation.desired
    linear_response, desired_response = evaluation.response, evaluation.desired_response
    response, saturated, peak = _simulate_clipped(plant, controller, loop, spec, anti_windup)
    band = settings.settling_band
    intervals = _intervals(saturated, linear_response.time[1] / SUBSTEPS)
    return SaturationResult(
        max_force=limit,
        saturated=bool(intervals),
        saturated_time=float(sum(end - start for start, end in intervals)),
        first_saturation=intervals[0][0] if intervals else None,
        last_saturation=intervals[-1][1] if intervals else None,
        peak_command=peak,
        # never clipped: the clipped loop is the linear one, so are its figures (measured on
        # the sub-step grid, they read 7.315 N against the exact 7.319 N peak)
        clipped=measure_step(loop, desired, response, desired_response, limit, band)
        if intervals
        else evaluation.metrics,
        linear=evaluation.metrics,
        response=response,
        linear_response=linear_response,
        desired_response=desired_response,
    )


def _simulate_clipped(
    plant: Lti, controller: Lti, loop: Lti, spec: Spec, anti_windup: np.ndarray | None = None
) -> tuple[StepResponse, np.ndarray, float]:
    """Return (response at the output samples, saturated flag per sub-step, peak command).

    Vectorized between switching instants: while the regime (linear, or clipped at
    ``+max_force`` or ``-max_force``) holds, the state after ``j`` sub-steps is ``M^j z``
    with ``M`` the regime's exact affine transition, so the commands of a whole stretch are
    one product with precomputed rows ``c M^j`` and the first sub-step whose command
    changes regime ends the stretch. The same transitions as one sub-step at a time, up to
    rounding.
    """
    settings, limit = spec.simulation, spec.sea.max_force
    time = np.linspace(0.0, settings.duration, settings.samples)
    h = (time[1] - time[0]) / SUBSTEPS
    n_p, p = plant.order, controller.B.shape[1]
    Cy = plant.C[-p:]
    # Saturated regime: the plant driven by [F_ext, u = +-limit], the controller by y
    # (and, with anti-windup gain L, by L (u_applied - u): x' = (A - LC) x + (B - LD) y + L u).
    L = np.zeros((controller.order, 1)) if anti_windup is None else anti_windup
    A_open = np.block(
        [
            [plant.A, np.zeros((n_p, controller.order))],
            [(controller.B - L @ controller.D) @ Cy, controller.A - L @ controller.C],
        ]
    )
    B_open = np.vstack([plant.B, np.hstack([np.zeros((controller.order, 1)), L])])
    phi_lin, gam_lin = zoh_matrices(loop.A, loop.B[:, :1] * settings.step, h)
    with np.errstate(all="ignore"):  # an unstable controller held open loop can overflow in
        # one sub-step (gear_ratio 1e-6: a pole at +1e7 1/s): inf, and the result says so
        phi_sat, gam_sat = zoh_matrices(A_open, B_open * [settings.step, limit], h)
    command = np.append(loop.C[loop.outputs.index("u")], 0.0)  # on the state [z, 1]
    transitions = {
        0: (phi_lin, gam_lin[:, 0]),
        1: (phi_sat, gam_sat[:, 0] + gam_sat[:, 1]),
        -1: (phi_sat, gam_sat[:, 0] - gam_sat[:, 1]),
    }
    regimes: dict[int, _Regime] = {}
    n, last = loop.order, (len(time) - 1) * SUBSTEPS
    z = np.append(np.zeros(n), 1.0)
    commands = np.full(last + 1, np.nan)
    states = np.full((len(time), n), np.nan)
    i = 0
    # A clipped loop that windup destabilizes grows until it overflows to inf and nan;
    # the result says so (peak command inf), so numpy's warnings would only be noise.
    with np.errstate(over="ignore", invalid="ignore"):
        while i < last:
            u = float(command @ z)
            if np.isnan(u):  # overflowed: every later state is nan, every sub-step clipped
                if i % SUBSTEPS == 0:
                    states[i // SUBSTEPS] = z[:n]
                break
            code = _regime_code(np.array([u]), limit)[0]
            if code not in regimes:
                regimes[code] = _Regime.of(*transitions[code], command)
            regime = regimes[code]
            span = min(len(regime.rows) - 1, last - i)
            predicted = regime.rows[1 : min(LOOKAHEAD, span) + 1] @ z
            switches = np.flatnonzero(_regime_code(predicted, limit) != code)
            if not switches.size and span > LOOKAHEAD:
                predicted = np.concatenate([predicted, regime.rows[LOOKAHEAD + 1 : span + 1] @ z])
                switches = np.flatnonzero(_regime_code(predicted, limit) != code)
            length = int(switches[0]) + 1 if switches.size else span
            commands[i], commands[i + 1 : i + length] = u, predicted[: length - 1]
            first, end = -(-i // SUBSTEPS), (i + length - 1) // SUBSTEPS
            if first <= end:  # output samples inside this stretch
                start = regime.steps[first * SUBSTEPS - i] @ z
                states[first : end + 1] = (regime.samples[: end - first + 1] @ start)[:, :n]
            z = regime.advance(z, length)
            i += length
        else:
            commands[last], states[-1] = float(command @ z), z[:n]
        outputs = states @ loop.C.T + loop.D[:, 0] * settings.step
    outputs[:, loop.outputs.index("u")] = np.clip(commands[::SUBSTEPS], -limit, limit)
    magnitudes = np.abs(commands[:last])
    flags = ~(magnitudes <= limit)  # nan (overflow) counts as saturated
    peak = float(np.max(magnitudes, initial=0.0, where=~np.isnan(magnitudes)))
    return StepResponse(time, outputs, loop.outputs, settings.step), flags, peak


def _regime_code(commands: np.ndarray, limit: float) -> np.ndarray:
    """0 where ``|u| <= limit`` (linear), else the sign of ``u`` (clipped; nan stays nan)."""
    return np.where(np.abs(commands) <= limit, 0.0, np.sign(commands))


@dataclass(frozen=True)
class _Regime:
    """Powers of one regime's affine sub-step ``[z; 1] -> M [z; 1]``, for ``CHUNK`` samples.

    ``rows[j] = c M^j`` (``j <= CHUNK * SUBSTEPS``) gives the commands ahead of a state,
    ``steps[j] = M^j`` (``j < SUBSTEPS``) and ``samples[m] = M^(m SUBSTEPS)`` the states.
    """

    rows: np.ndarray
    steps: np.ndarray
    samples: np.ndarray

    @classmethod
    def of(cls, phi: np.ndarray, gamma: np.ndarray, command: np.ndarray) -> _Regime:
        n = len(gamma)
        M = np.eye(n + 1)
        M[:n, :n], M[:n, n] = phi, gamma
        steps = [np.eye(n + 1)]
        for _ in range(SUBSTEPS - 1):
            steps.append(M @ steps[-1])
        steps = np.array(steps)
        samples = _powers(M @ steps[-1], CHUNK + 1)
        rows = np.einsum("mi,rij->mrj", command @ samples, steps).reshape(-1, n + 1)
        return cls(rows[: CHUNK * SUBSTEPS + 1], steps, samples)

    def advance(self, z: np.ndarray, j: int) -> np.ndarray:
        """The state ``j <= CHUNK * SUBSTEPS`` sub-steps after ``z``, in this regime."""
        return self.samples[j // SUBSTEPS] @ (self.steps[j % SUBSTEPS] @ z)


def _powers(Q: np.ndarray, count: int) -> np.ndarray:
    """``[I, Q, Q^2, ..., Q^(count-1)]`` by repeated doubling (log2(count) batched products)."""
    powers, step = np.eye(len(Q))[None], Q
    while len(powers) < count:
        powers = np.concatenate([powers, powers @ step])
        step = step @ step
    return powers[:count]


def _intervals(flags: np.ndarray, h: float) -> list[tuple[float, float]]:
    """Return the (start, end) times of the runs of True in per-sub-step flags."""
    edges = np.diff(np.concatenate([[0], flags.astype(int), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    return [(float(s * h), float(e * h)) for s, e in zip(starts, ends, strict=True)]
