"""Margins of the loop that runs: discrete controller, ZOH-sampled SEA, computation delay.

The loop is broken at the commanded motor force, as the continuous margins are
(:mod:`sea_hinf.analysis.margins`): ``L(z) = -K(z) z^-d P(z)`` with ``P`` the SEA
ZOH-sampled from the motor force to the sensors and ``d`` the samples of computation delay.
It is evaluated on the unit circle ``z = exp(j w T)``, ``0 < w <= pi / T``: gain crossovers
where ``|L| = 1`` and phase crossovers where ``L`` is real are the sign changes of
``log |L|`` and ``Im L / |L|``, sampled on a log grid and around every loop pole's
frequency, every local extremum refined and every sign change bisected
(:func:`sea_hinf.analysis.crossings.find_roots`); the Nyquist frequency, where ``L`` is
real, is a phase crossover of its own. The delay margin is the phase margin over its
crossover frequency, in seconds and in samples (a delay of a fraction of a sample counts:
the hold and the computation add such delays). Stability: the spectral radius of the
closed loop.
"""

from __future__ import annotations

import numpy as np

from sea_hinf.analysis.crossings import find_roots, scan_around
from sea_hinf.analysis.margins import CHECK_TOLERANCE, Margins, collect_margins
from sea_hinf.lti import Lti
from sea_hinf.sampled_plant import SampledLti, sample_sea
from sea_hinf.spec import Spec

METHOD = (
    "loop broken at the commanded motor force, L(z) = -K(z) z^-d P(z) with the SEA "
    "ZOH-sampled; crossovers on the unit circle z = exp(j w T) up to the Nyquist frequency, "
    "sampled (log grid, scans around every pole, refined extrema, bisected sign changes) "
    "and checked against L; closed-loop stability by the spectral radius"
)
SAMPLE_POINTS = 2000
"""Log-spaced points from 1e-4 times the Nyquist frequency to it (plus the pole scans)."""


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
    return collect_margins(gains, gain_crossovers, response(gain_crossovers), phase_crossovers,
                           closed.is_stable(), METHOD)  # fmt: skip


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
