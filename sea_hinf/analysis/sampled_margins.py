"""Margins of the loop that runs: discrete controller, ZOH-sampled SEA, computation delay.

The loop is broken at the commanded motor force, as the continuous margins are
(:mod:`sea_hinf.analysis.margins`): ``L(z) = -K(z) z^-d P(z)`` with ``P`` the SEA
ZOH-sampled from the motor force to the sensors and ``d`` the samples of computation delay.
It is evaluated on the unit circle ``z = exp(j w T)``, ``0 < w <= pi / T``: gain crossovers
where ``|L| = 1`` and phase crossovers where ``L`` is real are the sign changes of
``log |L|`` and ``Im L / |L|``, sampled on a log grid and around every loop pole's
frequency, every local extremum refined and every sign change bisected
(:func:`sea_hinf.analysis.crossings.find_roots`); the Nyquist frequency, where ``L`` is
real, is a phase crossover of its own. The delay margin is the smallest extra delay, in
seconds and in samples, at which a closed-loop pole reaches the unit circle, a fraction of a
sample included: the hold then switches inside the period, which is not a phase of
``exp(-j w tau)`` on ``L`` (that is only its first estimate, the phase margin over the
crossover frequency: within 0.05 % of the exact figure on the sampled designs of the tests,
but 37 % low on one of the baseline's loops there, 0.055 ms against 0.088 ms at 5 kHz).
From each gain crossover's estimate, Newton's method solves ``1 + L_tau(exp(j theta)) = 0``
for the angle and the delay, ``L_tau`` the loop with that longer delay; the spectral radius of
the closed loop with the extra delay is scanned up to the least solution where a branch
does not converge (a loop near -1 over a band leaves Newton wandering), and an
instability found there is solved by Brent's method (:func:`find_delay_margin`).
Stability: the spectral radius of the closed loop.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import optimize

from sea_hinf.analysis.crossings import find_roots, scan_around
from sea_hinf.analysis.margins import CHECK_TOLERANCE, Margins, collect_margins, estimate_delays
from sea_hinf.errors import DesignError
from sea_hinf.lti import Lti
from sea_hinf.plant import CONTROL, build_physical_loop_plant
from sea_hinf.sampled_plant import (
    SampledLti,
    SampledSea,
    as_sampled,
    bound_spectral_radius,
    sample_sea,
    zoh_matrices,
)
from sea_hinf.spec import Spec

METHOD = (
    "loop broken at the commanded motor force, L(z) = -K(z) z^-d P(z) with the SEA "
    "ZOH-sampled; crossovers on the unit circle z = exp(j w T) up to the Nyquist frequency, "
    "sampled (log grid, scans around every pole, refined extrema, bisected sign changes) "
    "and checked against L; the delay margin solved for the loop with the longer delay (a "
    "fraction of a sample: the hold switching inside the period) by Newton's method from "
    "each crossover's phase estimate; where a branch does not converge, the spectral radius "
    "with the extra delay scanned up to the least solution in steps of 1/8 sample (sampled), "
    "its crossing of the circle solved by Brent's method; closed-loop stability by the "
    "spectral radius"
)
SAMPLE_POINTS = 2000
"""Log-spaced points from 1e-4 times the Nyquist frequency to it (plus the pole scans)."""
NEWTON_STEPS, NEWTON_TOLERANCE = 20, 1e-8
"""Newton steps on ``1 + L_tau = 0`` from each crossover's estimate (1 to 4 are taken on the
tests' families), and the residual at which a delay is solved; a branch that does not
converge (or whose Jacobian is singular) is dropped, never kept at its estimate."""
DELAY_SCAN_STEP, DELAY_SCAN_MIN, DELAY_SCAN_MAX = 0.125, 32, 256
"""The scan of the spectral radius over the extra delay: a step of at most this many
samples, with at least and at most this many steps (:func:`find_delay_margin`; a step
grows past 1/8 sample beyond 32 samples of reach). Lower the step to look for narrower
bands of instability."""
DELAY_SCAN_REACH = 2.0
"""With no branch solved, the scan reaches this factor times the largest phase estimate
(the estimate was 37 % low on one baseline loop of the tests)."""


def assess_sampled_margins(spec: Spec, controller: Lti, sample_time: float, delay: int) -> Margins:
    """Return the gain, phase and delay margins of the sampled loop.

    Parameters
    ----------
    spec
        The SEA and its sensors (those of ``controller``: for the baseline, the spec with
        the baseline's sensors, :meth:`sea_hinf.spec.Spec.with_sensors`).
    controller
        ``x[k+1] = A x[k] + B y[k]``, ``u[k] = C x[k] + D y[k]`` on ``y_<sensor>``, run
        every ``sample_time`` s, ``u[k]`` applied ``delay`` samples late.
    """
    loop = sampled_loop_transfer(spec, controller, sample_time, delay)
    nyquist = np.pi / sample_time
    eigenvalues = np.linalg.eigvals(loop.A).astype(complex) if loop.order else np.zeros(0)
    eigenvalues = eigenvalues[np.abs(eigenvalues) > 1e-12]  # the delay line's zeros
    poles = np.log(eigenvalues) / sample_time
    grid = np.geomspace(1e-4 * nyquist, nyquist * (1 - 1e-12), SAMPLE_POINTS)
    scans = scan_around(np.asarray(poles))
    points = np.union1d(grid, scans[(scans > grid[0]) & (scans < grid[-1])])

    def response(w: np.ndarray) -> np.ndarray:
        return loop.freqresp(np.asarray(w, dtype=float))[:, 0, 0]

    def gain(w: np.ndarray) -> np.ndarray:
        return np.log(np.maximum(np.abs(response(w)), np.finfo(float).tiny))

    def phase(w: np.ndarray) -> np.ndarray:
        values = response(w)
        return values.imag / np.maximum(np.abs(values), np.finfo(float).tiny)

    gain_crossovers = find_roots(gain, points)
    gain_crossovers = gain_crossovers[np.abs(np.abs(response(gain_crossovers)) - 1.0)
                                      <= CHECK_TOLERANCE]  # fmt: skip
    crossings = find_roots(phase, points)
    phase_crossovers = np.append(crossings[np.abs(phase(crossings)) <= CHECK_TOLERANCE], nyquist)
    values = response(phase_crossovers).real
    gains = [(float(-1.0 / v), float(w)) for v, w in zip(values, phase_crossovers, strict=True)
             if v < 0]  # fmt: skip
    closed = SampledLti(loop.A - loop.B @ loop.C, loop.B, loop.C, loop.D, sample_time=sample_time)
    margins = collect_margins(gains, gain_crossovers, response(gain_crossovers), phase_crossovers,
                              closed.is_stable(), METHOD)  # fmt: skip
    if not (margins.closed_loop_stable and gain_crossovers.size):
        return margins  # an unstable loop's margins mean nothing (Margins)
    guesses = estimate_delays(response(gain_crossovers), gain_crossovers)
    extra, frequency = find_delay_margin(
        DelayedLoop(spec, controller, sample_time, delay), gain_crossovers, guesses
    )
    return dataclasses.replace(margins, delay_margin=extra, delay_margin_frequency=frequency)


class DelayedLoop:
    """The loop that runs with a longer computation delay, a fraction of a sample included.

    Parameters
    ----------
    spec, controller, sample_time, delay
        As for :func:`assess_sampled_margins`; extra delays are added to ``delay``.
    """

    def __init__(self, spec: Spec, controller: Lti, sample_time: float, delay: int) -> None:
        self.sea = sample_sea(spec, controller.inputs, sample_time, 0)  # the period, once
        plant = build_physical_loop_plant(spec)
        self.A = plant.A
        self.force = plant.B[:, [plant.inputs.index(CONTROL)]]
        self.controller = as_sampled(controller, sample_time)
        self.sample_time, self.delay = sample_time, delay

    def residual(self, angle: float, extra: float) -> complex:
        """``1 + L`` at ``z = exp(j angle)`` with ``extra`` samples more delay."""
        T = self.sample_time
        return 1.0 + delayed_response(self.A, self.force, self.controller, self.sea,
                                      self.delay + max(extra, 0.0), angle / T)  # fmt: skip

    def closed_loop(self, extra: float) -> np.ndarray:
        """The closed loop's matrix with ``extra`` samples more delay: state ``[x_SEA,
        u[k-1] .. u[k-N-1], x_K]`` for a delay of ``N + f`` samples, ``u[k-N-1]`` held for
        the first ``f T`` of the period and ``u[k-N]`` after it (see :func:`delayed_response`)."""
        total = self.delay + max(extra, 0.0)
        whole, fraction = int(total // 1), total % 1
        T, sea, K = self.sample_time, self.sea, self.controller
        late_Phi, late_Gamma = zoh_matrices(self.A, self.force, (1.0 - fraction) * T)
        older = late_Phi @ zoh_matrices(self.A, self.force, fraction * T)[1][:, 0]
        n, lags = sea.Phi.shape[0], whole + 1
        size = n + lags + K.order
        command = np.concatenate([(K.D @ sea.Cy)[0], np.zeros(lags), K.C[0]])  # u[k]
        M = np.zeros((size, size))
        M[:n, :n] = sea.Phi
        for column, lag in ((late_Gamma[:, 0], whole), (older, whole + 1)):
            if lag:
                M[:n, n + lag - 1] += column
            else:
                M[:n] += np.outer(column, command)
        M[n] = command  # u[k-1] <- u[k]
        M[n + 1 : n + lags, n : n + lags - 1] = np.eye(lags - 1)
        M[n + lags :, :n] = K.B @ sea.Cy
        M[n + lags :, n + lags :] = K.A
        return M

    def radius(self, extra: float) -> float:
        """The closed loop's spectral radius with ``extra`` samples more delay, rounding-
        bounded (:func:`sea_hinf.sampled_plant.bound_spectral_radius`)."""
        return bound_spectral_radius(self.closed_loop(extra))


def find_delay_margin(
    loop: DelayedLoop, crossovers: np.ndarray, guesses: np.ndarray
) -> tuple[float, float]:
    """Return ``(extra delay, s; frequency, rad/s)``: the least extra delay at which the
    closed loop turns unstable, and the frequency of the pole that reaches the circle.

    Newton's method solves ``1 + L_tau = 0`` from each gain crossover's phase estimate
    (:func:`solve_delay`). A branch that does not converge is dropped (on loops whose
    ``|L|`` stays near 1 over a band, every delay has a near-solution and Newton wanders),
    and its margin is then sought by scanning the spectral radius with the extra delay
    (:data:`DELAY_SCAN_STEP`) up to the least solution, or, with none, to
    :data:`DELAY_SCAN_REACH` times the largest estimate: an instability before it is a
    margin the branches missed, its crossing of the circle solved by Brent's method.
    Sampled in the delay, as the walls are in stiffness: a band of instability narrower
    than a step would be missed. Only then: the loop with a long delay has a state per
    sample of it (at 20 kHz, 250 and more), and a scan of every design took minutes.

    Raises
    ------
    DesignError
        No branch converged and the scan found no instability: the margin is not known.
    """
    T = loop.sample_time
    branches = [solve_delay(loop, w, g) for w, g in zip(crossovers, guesses, strict=True)]
    solved = [s for s in branches if s is not None]
    if solved and len(solved) == len(branches):
        return min(solved)
    reach = min(solved)[0] / T if solved else DELAY_SCAN_REACH * float(np.max(guesses)) / T
    steps = int(min(max(np.ceil(reach / DELAY_SCAN_STEP), DELAY_SCAN_MIN), DELAY_SCAN_MAX))
    grid = np.linspace(0.0, reach * (1.0 - 1e-6), steps + 1)
    stable = grid[0]
    for extra in grid[1:]:
        if loop.radius(extra) >= 1.0:
            return _crossing(loop, stable, extra)
        stable = extra
    if solved:
        return min(solved)
    raise DesignError(
        f"the delay margin of the loop at {1.0 / T:.6g} Hz could not be solved: Newton's "
        "method converged from none of the gain crossovers' phase estimates "
        f"({', '.join(f'{g:.4g} s' for g in guesses)}), and the loop stays stable up to "
        f"{reach * T:.4g} s more delay",
        "report this spec; a design whose margins are unknown is not delivered",
    )


def _crossing(loop: DelayedLoop, stable: float, unstable: float) -> tuple[float, float]:
    """The extra delay, s, between ``stable`` and ``unstable`` samples at which the
    spectral radius reaches 1 (Brent's method), and the frequency of that pole, rad/s."""

    def excess(extra: float) -> float:
        return loop.radius(extra) - 1.0

    extra = optimize.brentq(excess, stable, unstable, xtol=1e-12, rtol=1e-10)
    eigenvalues = np.linalg.eigvals(loop.closed_loop(extra))
    pole = eigenvalues[np.argmax(np.abs(eigenvalues))]
    return float(extra * loop.sample_time), float(abs(np.angle(pole)) / loop.sample_time)


def solve_delay(loop: DelayedLoop, frequency: float, guess: float) -> tuple[float, float] | None:
    """Return ``(extra delay, s; frequency, rad/s)`` at which the loop with about ``guess``
    s more delay (the phase estimate at the gain crossover ``frequency``) has a pole on the
    circle, by Newton's method on ``1 + L_tau = 0``; None when it does not converge."""
    T = loop.sample_time

    def residual(x: np.ndarray) -> np.ndarray:
        value = loop.residual(x[0], x[1])
        return np.array([value.real, value.imag])

    x = np.array([frequency * T, guess / T])  # angle, samples
    for _ in range(NEWTON_STEPS):
        r = residual(x)
        if np.max(np.abs(r)) <= NEWTON_TOLERANCE:
            return float(max(x[1], 0.0) * T), float(x[0] / T)
        steps = 1e-7 * np.maximum(1.0, np.abs(x))
        jacobian = np.column_stack([(residual(x + h * e) - r) / h
                                    for h, e in zip(steps, np.eye(2), strict=True)])  # fmt: skip
        try:
            x = x - np.linalg.solve(jacobian, r)
        except np.linalg.LinAlgError:  # flat in the delay (a step below 0): no branch here
            return None
    return None


def sampled_loop_transfer(
    spec: Spec, controller: Lti, sample_time: float, delay: int
) -> SampledLti:
    """Return ``L(z) = -K(z) z^-d P(z)`` (input and output ``u``), strictly proper.

    State ``[x_SEA, u_1 .. u_d, x_K]``: the sampled SEA, the commanded forces waiting for
    their sample and the controller's state.
    """
    sea = sample_sea(spec, controller.inputs, sample_time, delay)
    n, d, k = sea.Phi.shape[0], delay, controller
    size = n + d + k.order
    A = np.zeros((size, size))
    B = np.zeros((size, 1))
    A[:n, :n] = sea.Phi
    if d:
        A[:n, n + d - 1] = sea.Gamma[:, 0]
        A[n + 1 : n + d, n : n + d - 1] = np.eye(d - 1)
        B[n, 0] = 1.0
    else:
        B[:n, 0] = sea.Gamma[:, 0]
    A[n + d :, :n] = k.B @ sea.Cy
    A[n + d :, n + d :] = k.A
    C = -np.hstack([k.D @ sea.Cy, np.zeros((1, d)), k.C])
    return SampledLti(A, B, C, np.zeros((1, 1)), ("u",), ("u",), sample_time=sample_time)


def delayed_response(
    A: np.ndarray,
    force: np.ndarray,
    controller: SampledLti,
    sea: SampledSea,
    delay: float,
    omega: float,
) -> complex:
    """Return ``L(exp(j omega T))`` with ``delay`` samples of delay, a fraction included.

    ``A``, ``force``: the continuous SEA and its motor-force column, sampled here over the
    two parts of the period; ``sea``: the SEA sampled over the whole period. A delay of
    ``N + f`` samples applies ``u[k-N-1]`` for the first ``f T`` of each period and ``u[k-N]``
    after it, so the sampled SEA's input matrix is
    ``z^-N Gamma((1-f)T) + z^-(N+1) Phi((1-f)T) Gamma(fT)``; the delay line is the powers of
    ``z``, so a long delay costs no larger matrices.
    """
    whole, fraction = int(delay // 1), delay % 1
    T = sea.sample_time
    late_Phi, late_Gamma = zoh_matrices(A, force, (1.0 - fraction) * T)
    early_Gamma = zoh_matrices(A, force, fraction * T)[1]
    z = np.exp(1j * omega * T)
    held = z**-whole * late_Gamma[:, 0] + z ** -(whole + 1) * (late_Phi @ early_Gamma[:, 0])
    plant = sea.Cy @ np.linalg.solve(z * np.eye(sea.Phi.shape[0]) - sea.Phi, held)
    return complex(-(controller.freqresp(np.array([omega]))[0] @ plant)[0])
