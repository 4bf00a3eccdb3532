"""Step responses in F_ext (the paper's Figs. 5 to 8) and the metrics read from them.

A step input is constant, so the zero-order-hold discretization ``x[k+1] = Phi x[k] +
Gamma u`` is exact at the sample times whatever the step size: fast controller poles
(1e4 rad/s and more) are integrated without error or stiffness problems. It is exact
between the samples too (``x(t_k + tau) = Phi(tau) x[k] + Gamma(tau) u``), and the metrics
use that: a peak between two samples is found, not missed, and the settling time is proven
from the loop's modes rather than read off the last samples (:func:`measure_step`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import linalg

from sea_hinf.lti import Lti
from sea_hinf.plant import DESIRED_SUFFIX
from sea_hinf.reproducible import single_threaded_blas
from sea_hinf.settings import Simulation
from sea_hinf.spec_fields import ADMITTANCE_OUTPUT
from sea_hinf.tail import error_after_run, tail_settles

FINE_PHASE = 0.5
"""Phase of the fastest mode (rad) between two points of the grid on which maxima are sought.

Each output sample interval is cut into as many sub-steps as this needs (at most
``MAX_SUBSTEPS``); every local maximum on that grid that could be the largest is then
refined exactly. Lower it if a response with many fast modes of similar size is suspected
of hiding a peak between sub-steps.
"""
MAX_SUBSTEPS = 64
"""Cap on the sub-steps per output sample (bounds memory for very fast controller poles)."""
MAX_CANDIDATES = 64
"""Cap on the grid maxima refined per metric (the largest ones), for responses that ring."""


@dataclass(frozen=True)
class StepResponse:
    """Outputs of a system under a step of ``amplitude`` in its first input.

    ``outputs[k, i]`` is output ``names[i]`` at ``time[k]``. ``system`` and ``states`` are
    set by :func:`simulate_step` only: the continuous system and its state at each sample,
    from which the response is known exactly between the samples. Responses built elsewhere
    (the clipped loop, a sampled-data loop) leave them None and are known at the samples only.
    """

    time: np.ndarray
    outputs: np.ndarray
    names: tuple[str, ...]
    amplitude: float
    system: Lti | None = None
    states: np.ndarray | None = None

    def signal(self, name: str) -> np.ndarray:
        """Return one output's trajectory."""
        return self.outputs[:, self.names.index(name)]


@dataclass(frozen=True)
class StepMetrics:
    """How well the matched signal follows the desired model under a force step.

    The matched signal is the link position, or for a zero-stiffness target (matched as an
    admittance) the link velocity: such a target has no static deflection, a force step
    moves its link on at ``amplitude / b_des``, and the metrics compare velocities. Its
    loop must bring the link to rest at the target's drift rate, so the velocity has no
    final value to reach: the "final" values below are then the ones at the end of the run,
    and the settling time is read within the run only.

    Attributes
    ----------
    desired_deflection
        Final value of the desired model, ``amplitude`` times its DC gain: the static
        deflection (m), or for an admittance target the final velocity ``F/b_des`` (m/s).
    steady_state_error
        ``(y_final - y_des_final) / y_des_final`` from the exact DC gains; for an
        admittance target ``(y - y_des) / y_des_final`` at the end of the run, 1.
    max_tracking_error
        ``max |y - y_des|`` over all time (the run, and after it :attr:`error_after_run`)
        divided by ``|y_des_final|``, 1: a slow mode cannot hide behind a short run.
    overshoot
        Peak above the final value, relative to the final value, 1 (0 if none).
    settling_time
        Time after which y stays within the settling band of its final value forever, s;
        None when that is not proven within the simulated time ("not settled within the run").
        For an admittance target: the last exit from the band within the run.
    peak_force
        ``max |u|``, N.
    force_ratio
        ``peak_force / max_force``, 1.
    matched
        The loop signal y compared: ``link_position`` or ``link_velocity``.
    error_after_run
        ``max |y - y_des| / |y_des_final|`` after the run, up to ``sea_hinf.tail.TAIL_HORIZON`` time
        constants of the slowest mode (sampled on doubling steps) and in the limit, 1; None
        where the response is known at its samples only, or not held (an admittance target).
    slowest_time_constant
        ``1 / min |Re p|`` over the poles of the loop and the model, s (None as above):
        longer than the run means the run ends before the slowest mode has settled.
    """

    desired_deflection: float
    steady_state_error: float
    max_tracking_error: float
    overshoot: float
    settling_time: float | None
    peak_force: float
    force_ratio: float
    matched: str = "link_position"
    error_after_run: float | None = None
    slowest_time_constant: float | None = None


@single_threaded_blas
def simulate_step(system: Lti, settings: Simulation) -> StepResponse:
    """Simulate a step of ``settings.step`` in the first input from rest (exact ZOH)."""
    time = np.linspace(0.0, settings.duration, settings.samples)
    b = system.B[:, 0] * settings.step
    states = iterate_states(*_flow(system.A, b, time[1] - time[0], iterated=True), len(time))
    outputs = states @ system.C.T + system.D[:, 0] * settings.step
    return StepResponse(time, outputs, system.outputs, settings.step, system, states)


BLOCK = 64
"""Samples per block for the long runs of sampled loops (:func:`iterate_states`' ``block``):
one batched product per block instead of one per sample (15,000 samples at 50 kHz, or their
150,000 substeps, went from 0.36 s to a few ms); more buys little, the powers' set-up grows
with it."""


def iterate_states(phi: np.ndarray, gamma: np.ndarray, count: int, block: int = 1) -> np.ndarray:
    """Return ``x[0..count-1]`` (rows) of ``x[k] = Phi x[k-1] + Gamma`` from ``x[0] = 0``.

    ``block = 1``: one matrix-vector product per step, written straight into its row
    (``out=``), the plain recurrence's bits. The continuous step keeps it: the passive
    designs' cone programs read these rows, and their optimum moves with the last bits
    (measured: the k_des 3000 N/m environment design's static compliance went from within
    0.1 % of the target to 0.2 % off when the rows were computed in blocks).

    ``block > 1`` (the sampled loops' long runs, :data:`BLOCK`): ``x[k0 + j] = Phi^j x[k0]
    + S_j`` with ``S_j = sum_{i<j} Phi^i Gamma``, both built once by the recurrence itself,
    so that each block is one batched product. The recurrence's figures to rounding (tested
    against it and the closed form); error does not grow faster than step by step, since
    each block starts from the state the last one reached.
    """
    n = len(gamma)
    states = np.zeros((count, n))
    if block == 1:
        rows, dot, add = list(states), np.dot, np.add  # row views, local names for the loop
        for previous, row in itertools.pairwise(rows):
            dot(phi, previous, out=row)
            add(row, gamma, out=row)
        return states
    size = min(block, count - 1)
    if size < 1:
        return states
    powers, sums = np.empty((size, n, n)), np.empty((size, n))
    power, total = np.eye(n), np.zeros(n)
    for j in range(size):
        power, total = phi @ power, phi @ total + gamma
        powers[j], sums[j] = power, total
    for start in range(0, count - 1, size):
        length = min(size, count - 1 - start)
        states[start + 1 : start + 1 + length] = powers[:length] @ states[start] + sums[:length]
    return states


@single_threaded_blas  # one small expm per refinement step: threads only slow it down
def measure_step(
    loop: Lti,
    desired: Lti,
    response: StepResponse,
    desired_response: StepResponse,
    max_force: float,
    band: float,
) -> StepMetrics:
    """Compute :class:`StepMetrics` of a closed loop against the desired model.

    ``desired`` is the matched model of :func:`~sea_hinf.plant.build_desired`, whose output
    names the loop signal it is compared with; ``loop`` must have that output and ``u``,
    with F_ext as first input. Final values come from exact DC gains, not the simulation's
    end, except for an admittance target's velocity (see :class:`StepMetrics`).

    For responses of :func:`simulate_step` every maximum (peak force, tracking error,
    overshoot) is the continuous one, refined between the samples, and the settling time
    is the last exit from the band, with the tail after the run bounded by the loop's modes
    (:func:`~sea_hinf.tail.tail_settles`). For responses known only at their samples (the
    clipped loop of :mod:`~sea_hinf.analysis.saturation`, the sampled loop of
    :mod:`~sea_hinf.analysis.discretization`, whose ``u`` is held but whose link moves
    between samples) the metrics are read from the samples and the settling time is the sampled one,
    not proven beyond the run.
    """
    amplitude = response.amplitude
    matched = desired.outputs[0].removesuffix(DESIRED_SUFFIX)
    y_des_final = amplitude * float(desired.dc_gain()[0, 0])
    grid = _FineGrid((response, desired_response))
    y = _Signal.of(response, matched, grid)
    y_des = _Signal.of(desired_response, desired_response.names[0], grid, -1.0)
    error = _Signal(y.parts + y_des.parts, grid)
    held = matched != ADMITTANCE_OUTPUT  # a final value the loop holds
    if held:
        y_final = amplitude * float(loop.select([matched]).dc_gain()[0, 0])
        final_error = y_final - y_des_final
    else:
        y_final = float(y.at(response.time[-1])[0] if y.exact else y.samples()[-1])
        final_error = float(error.samples()[-1])  # against the model at the same time
    sign = float(np.sign(y_final))
    peak_y = _Signal.of(response, matched, grid, sign).maximum(absolute=False)
    peak = _Signal.of(response, "u", grid).maximum()
    within = float(error.maximum() / abs(y_des_final))
    after, slowest = None, None
    if held and _exact(response) and _exact(desired_response) and loop.is_stable():
        ends = (response.states[-1], desired_response.states[-1])
        dt = response.time[1] - response.time[0]
        after, slowest = error_after_run(response.system, desired_response.system, ends,
                                         amplitude, dt, matched, final_error)  # fmt: skip
        after /= abs(y_des_final)
    return StepMetrics(
        desired_deflection=y_des_final,
        steady_state_error=final_error / y_des_final,
        max_tracking_error=max(within, after or 0.0),
        error_after_run=after,
        slowest_time_constant=slowest,
        overshoot=float(max(0.0, (peak_y - abs(y_final)) / abs(y_final))),
        settling_time=_settling_time(y, y_final, band * abs(y_final), held),
        peak_force=peak,
        force_ratio=peak / max_force,
        matched=matched,
    )


def _flow(A: np.ndarray, b: np.ndarray, tau: float, iterated: bool = False) -> tuple:
    """Return ``(Phi, Gamma)``: ``x(t + tau) = Phi x(t) + Gamma`` under ``x' = A x + b``.
    ``expm`` of ``[[A, b], [0, 0]] tau``. An ``iterated`` transition (the output step, run
    thousands of times) whose spectral radius exceeds the exact ``exp(max Re eig(A) tau)``
    by :data:`FLOW_SLACK` is tried again on the complex Schur form, kept if finite and
    closer: a stable rotary loop from random specs (``||A||_1`` 5.8e8, condition 4.5e7) got
    radius 18.5 from scaling and squaring, 0.9999999 (exact) on its Schur form.
    """
    n = A.shape[0]
    block = np.zeros((n + 1, n + 1))
    block[:n, :n], block[:n, n] = A * tau, b * tau
    exp = linalg.expm(block)
    if iterated and n:
        exact = math.exp(float(np.max(np.linalg.eigvals(A).real)) * tau)
        radius = _radius(exp[:n, :n])
        if radius > max(exact, 1e-300) * (1 + FLOW_SLACK):
            with np.errstate(all="ignore"):  # an attempt: kept only if finite and closer
                T, Z = linalg.schur(block, output="complex")
                other = (Z @ linalg.expm(T) @ Z.conj().T).real
            if np.all(np.isfinite(other)) and _radius(other[:n, :n]) < radius:
                exp = other
    return exp[:n, :n], exp[:n, n]


def _radius(matrix: np.ndarray) -> float:
    """Spectral radius (inf when the matrix is not finite)."""
    if not np.all(np.isfinite(matrix)):
        return math.inf
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


FLOW_SLACK = 1e-6
"""Excess of a transition's radius over the exact one (relative) that tries the Schur form."""


class _FineGrid:
    """Sub-stepped times of one output time grid and, cached, each response's states on it.

    The sub-step is the output step cut so that the fastest mode of the responses turns
    by at most ``FINE_PHASE`` between points (at most ``MAX_SUBSTEPS`` cuts).
    """

    def __init__(self, responses: tuple[StepResponse, ...]) -> None:
        time = responses[0].time
        radius = max(
            (float(np.max(np.abs(r.system.poles()))) for r in responses if _exact(r)),
            default=0.0,
        )
        dt = time[1] - time[0]
        self.steps = int(np.clip(np.ceil(dt * radius / FINE_PHASE), 1, MAX_SUBSTEPS))
        offsets = np.arange(self.steps) * dt / self.steps
        self.times = np.append((time[:-1, None] + offsets).ravel(), time[-1])
        self._states: dict[int, np.ndarray] = {}

    def states(self, response: StepResponse) -> np.ndarray:
        """Return the exact states at :attr:`times` (rows)."""
        if id(response) not in self._states:
            system, dt = response.system, response.time[1] - response.time[0]
            phi, gamma = _flow(system.A, system.B[:, 0] * response.amplitude, dt / self.steps)
            x = response.states[:-1]
            rows = [x]
            for _ in range(self.steps - 1):
                x = x @ phi.T + gamma
                rows.append(x)
            fine = np.stack(rows, axis=1).reshape(-1, system.order)
            self._states[id(response)] = np.vstack([fine, response.states[-1:]])
        return self._states[id(response)]


def _exact(response: StepResponse) -> bool:
    return response.system is not None and response.states is not None


class _Signal:
    """A weighted sum of outputs of step responses on one time grid: ``sum w_i y_i(t)``.

    Exact between the samples when every response carries its system and states.
    """

    def __init__(self, parts: tuple[tuple[StepResponse, int, float], ...], grid: _FineGrid):
        self.parts, self.grid = parts, grid
        self.time = parts[0][0].time
        self.exact = all(_exact(r) for r, _, _ in parts)

    @classmethod
    def of(cls, response: StepResponse, name: str, grid: _FineGrid, weight: float = 1.0):
        """Return ``weight`` times the output ``name`` of ``response``."""
        return cls(((response, response.names.index(name), weight),), grid)

    def samples(self) -> np.ndarray:
        return sum(w * r.outputs[:, i] for r, i, w in self.parts)

    def at(self, t: float) -> np.ndarray:
        """Return the exact value and its first two time derivatives at ``t``."""
        result = np.zeros(3)
        for r, i, w in self.parts:
            A, b = r.system.A, r.system.B[:, 0] * r.amplitude
            k = min(max(int(np.searchsorted(self.time, t, "right")) - 1, 0), len(self.time) - 2)
            phi, gamma = _flow(A, b, t - self.time[k])
            x = phi @ r.states[k] + gamma
            c, velocity = r.system.C[i], A @ x + b
            result += w * np.array([c @ x + r.system.D[i, 0] * r.amplitude, c @ velocity,
                                    c @ A @ velocity])  # fmt: skip
        return result

    @cached_property
    def fine(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return (times, values, |second derivative|) on the sub-stepped grid."""
        values = curvature = 0.0
        for r, i, w in self.parts:
            A, b, c = r.system.A, r.system.B[:, 0] * r.amplitude, r.system.C[i]
            x = self.grid.states(r)
            values = values + w * (x @ c + r.system.D[i, 0] * r.amplitude)
            curvature = curvature + w * (x @ (c @ A @ A) + c @ A @ b)
        return self.grid.times, values, np.abs(curvature)

    def maximum(self, absolute: bool = True) -> float:
        """Return ``max |y(t)|`` (or ``max y(t)``) over the run, continuous when exact."""
        if not self.exact:
            values = self.samples()
            return float(np.max(np.abs(values) if absolute else values))
        values = self.fine[1]
        level = np.abs(values) if absolute else values
        candidates = self.candidates(level, level.max())[-MAX_CANDIDATES:]
        return float(max([level.max()] + [self.refine(j, absolute)[1] for j in candidates]))

    def candidates(self, level: np.ndarray, floor: float) -> np.ndarray:
        """Return the fine-grid local maxima of ``level`` that may reach ``floor``.

        A maximum between grid points exceeds its grid neighbours by at most the grid's
        interpolation error ``h^2/8 max |y''|`` (``|y''|`` taken as twice its largest value at
        the point and its neighbours); sorted by level.
        """
        times, _, curvature = self.fine
        near = np.max([curvature, np.roll(curvature, 1), np.roll(curvature, -1)], axis=0)
        margin = 2.0 * (times[1] - times[0]) ** 2 / 8.0 * near
        padded = np.concatenate([[-np.inf], level, [-np.inf]])
        local = (padded[1:-1] >= padded[:-2]) & (padded[1:-1] > padded[2:])
        found = np.nonzero(local & (level >= floor - margin))[0]
        return found[np.argsort(level[found], kind="stable")]

    def refine(self, j: int, absolute: bool, offset: float = 0.0) -> tuple[float, float]:
        """Return (time, value) of the maximum of ``|y - offset|`` (or ``y``) near grid point j."""
        times, values, _ = self.fine
        sign = float(np.sign(values[j] - offset)) if absolute else 1.0
        best = sign * (values[j] - offset)
        if not 0 < j < len(times) - 1:
            return float(times[j]), float(best)
        t = _root(lambda t: sign * self.at(t)[1:], times[j - 1], times[j + 1])
        if t is None:
            return float(times[j]), float(best)
        return t, max(float(sign * (self.at(t)[0] - offset)), float(best))


def _root(function, low: float, high: float) -> float | None:
    """Return the root of ``g`` in [low, high], ``(g, g') = function(t)``, g(low) > 0 > g(high).

    Newton steps, bisection whenever a step leaves the bracket; None when not bracketed.
    """
    g_low, g_high = function(low)[0], function(high)[0]
    if not g_low > 0 > g_high:
        return None
    t = 0.5 * (low + high)
    for _ in range(100):
        g, slope = function(t)
        low, high = (t, high) if g > 0 else (low, t)
        step = t - g / slope if slope else np.nan
        t_next = step if low < step < high else 0.5 * (low + high)
        if abs(t_next - t) <= 4 * np.finfo(float).eps * max(abs(t), high - low) or g == 0:
            return float(t_next)
        t = t_next
    return float(t)


def _settling_time(q: _Signal, final: float, tolerance: float, held: bool) -> float | None:
    """Return the time after which ``|q - final| <= tolerance`` forever, or None.

    Inside the run the last exit is found on the fine grid (refined maxima, bisected
    crossing); after the run the modal bound of :func:`~sea_hinf.tail.tail_settles` must prove
    the rest, unless ``held`` is False (an admittance target's velocity, which the loop does
    not hold: then the last exit within the run).
    """
    if not q.exact:
        outside = np.nonzero(np.abs(q.samples() - final) > tolerance)[0]
        if outside.size == 0:
            return 0.0
        return None if outside[-1] == len(q.time) - 1 else float(q.time[outside[-1] + 1])
    response, index, _ = q.parts[0]
    system = response.system
    if held and not system.is_stable():
        return None
    c, b = system.C[index], system.B[:, 0] * response.amplitude
    if held and not tail_settles(system.A, b, c, response.states[-1], tolerance):
        return None
    times, values, _ = q.fine
    distance = np.abs(values - final)
    outside = np.nonzero(distance > tolerance)[0]
    last, t_last = (outside[-1], times[outside[-1]]) if outside.size else (-1, None)
    late = q.candidates(distance, tolerance)
    for j in np.sort(late[late > last])[::-1]:  # a hidden exit after the last one seen
        t, value = q.refine(j, True, final)
        if value > tolerance:
            last, t_last = j, t
            break
    if t_last is None:
        return 0.0
    if last == len(times) - 1:
        return None
    sign = float(np.sign(q.at(t_last)[0] - final))
    crossing = _root(
        lambda t: q.at(t)[:2] * sign - [final * sign + tolerance, 0.0], t_last, times[last + 1]
    )
    return float(times[last + 1] if crossing is None else crossing)
