"""Passivity of the admittance as it runs: sampled controller, held force, computation delay.

The rendered admittance of a discrete controller (F_ext -> link velocity, with the
motor force held between samples and applied ``d`` samples late) is not an LTI system but
a periodic one: a force applied just after a sample is seen one period later than one
applied just before it. Its passivity (``int F_ext q' dt >= 0`` from rest, for every force
history) is decided by *lifting* (B. Bamieh, J. B. Pearson, B. A. Francis, A. Tannenbaum,
"A lifting technique for linear periodic systems with applications to sampled-data
control", Systems & Control Letters 17, 1991): the force over each period is a vector, here
its values on ``M`` equal sub-intervals (the fast-sampling approximation of the lifted
operator, Keller and Anderson's "fast-sample fast-hold"), and the period-to-period map is
a discrete LTI system ``G(z)`` of ``M`` inputs and ``M`` outputs, the average link velocity
on each sub-interval. For such forces the energy put in over a period is exactly
``h sum_i F_i v_i`` (``h = T / M``), so the loop is passive for them exactly when ``G`` is
stable and ``He G(e^jwT) = (G + G^H) / 2`` is positive semidefinite on the unit circle: the
sampled counterpart of ``Re Y(jw) >= 0``, with the same unit, (m/s)/N.

The frequency condition is checked on the unit circle: the smallest eigenvalue of ``He G``
on a log grid up to the Nyquist frequency, with scans around every pole, every local
minimum refined and every sign change bisected (:mod:`sea_hinf.analysis.crossings`), each
value relative to the local ``|G|``. The
zero pencil of ``G(z) + G(1/z)^T`` that makes the continuous test exact
(:mod:`sea_hinf.analysis.passivity`) is of no use here: a force pattern inside a period
that the link's mass absorbs without loss puts eigenvalues of ``D + D^T`` 13 orders of
magnitude below its largest, and ``det He G(z)`` is zero to rounding at every ``z``. A
negative minimum is a real force history that draws energy from the loop; a positive
verdict holds for every force resolved at ``T / M`` at the sampled frequencies (the figure
converges as ``M`` grows: the tests measure ``M`` = 8, 16 and 32, and hold the verdict
against the energy of an independent simulation over a long horizon). Colgate and
Schenkel's condition (J. Robotic Systems 14, 1997) is the closed form of the same test for
a rigid device under a virtual wall; the SEA's spring takes it out of reach.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sea_hinf.analysis.crossings import negative_intervals, scan_around
from sea_hinf.analysis.passivity import golden_minimum
from sea_hinf.lti import Lti
from sea_hinf.plant import build_physical_loop_plant
from sea_hinf.sampled_plant import (
    SampledLti,
    SampledSea,
    sample_sea,
    sampled_loop_matrices,
    zoh_matrices,
)
from sea_hinf.spec import Spec
from sea_hinf.spec_fields import STATE_NAMES

SUB_SAMPLES = 16
"""Sub-intervals per period on which a force history is resolved (``M``). Raise it for a
loop whose spring and link resonate near the sample rate; on the paper's cases at 1 kHz the
minimum at 8 and at 32 agrees with 16's to 0.2 %."""
SAMPLE_POINTS = 800
"""Log-spaced frequencies from 1e-6 times the Nyquist frequency to it (plus the scans)."""
SIGN_TOLERANCE = 1e-9
"""``min eig He G`` above ``-SIGN_TOLERANCE * |G|`` counts as non-negative (rounding)."""
METHOD = (
    "lifting: the force over each period resolved on {m} sub-intervals, the loop as a "
    "discrete {m}-input, {m}-output system G(z) to the average link velocities; passive when "
    "G is stable and the smallest eigenvalue of (G + G^H)/2 is >= 0 on the unit circle, "
    "sampled (log grid to the Nyquist frequency, scans around every pole, refined local "
    "minima, bisected sign changes) relative to |G|"
)


@dataclass(frozen=True)
class SampledPassivity:
    """Verdict on the passivity of the sampled loop's admittance F_ext -> link velocity.

    Attributes
    ----------
    passive
        True when the loop is stable and no force history resolved at ``T / sub_samples``
        draws energy from it.
    stable
        Spectral radius of the sampled loop below 1.
    min_real
        Minimum over the unit circle of the smallest eigenvalue of ``He G``, (m/s)/N: the
        sampled ``min Re Y``; negative means a force history draws energy (NaN when the
        loop is unstable, as ``at_frequency``).
    at_frequency
        The dominant frequency of that worst force history, rad/s (may exceed Nyquist: the
        lifted input resolves what happens between samples).
    negative_bands
        ``(start, end)`` of the lifted frequency ``w`` (``z = exp(j w T)``, up to Nyquist)
        where the smallest eigenvalue is negative, rad/s.
    rate_hz, delay, sub_samples, method
        The loop and how the verdict was reached.
    lifted_frequency
        The lifted frequency ``w`` of the minimum, rad/s (NaN when unstable).
    omega, smallest
        The lifted frequencies sampled, rad/s, and the smallest eigenvalue of ``He G`` at
        each, (m/s)/N, for plots (empty when the loop is unstable).
    """

    passive: bool
    stable: bool
    min_real: float
    at_frequency: float
    negative_bands: tuple[tuple[float, float], ...]
    rate_hz: float
    delay: int
    sub_samples: int
    method: str
    lifted_frequency: float = math.nan
    omega: np.ndarray = field(default_factory=lambda: np.zeros(0))
    smallest: np.ndarray = field(default_factory=lambda: np.zeros(0))


def assess_sampled_passivity(
    spec: Spec, controller: Lti, sample_time: float, delay: int, sub_samples: int = SUB_SAMPLES
) -> SampledPassivity:
    """Decide whether the sampled loop's admittance is passive (see the module docstring).

    Parameters
    ----------
    spec
        The SEA and the controller's sensors (for the baseline: the spec with the
        baseline's sensors, :meth:`sea_hinf.spec.Spec.with_sensors`).
    controller
        ``x[k+1] = A x[k] + B y[k]``, ``u[k] = C x[k] + D y[k]``, run every
        ``sample_time`` s, ``u[k]`` applied ``delay`` samples late.
    sub_samples
        ``M``: the resolution of the force histories, ``T / M``.
    """
    lifted = lift_admittance(spec, controller, sample_time, delay, sub_samples)
    timing = {"rate_hz": 1.0 / sample_time, "delay": delay, "sub_samples": sub_samples,
              "method": METHOD.format(m=sub_samples)}  # fmt: skip
    if not lifted.is_stable():  # no frequency condition means anything
        return SampledPassivity(False, False, math.nan, math.nan, (), **timing)
    nyquist = np.pi / sample_time

    def smallest(w: np.ndarray) -> np.ndarray:
        values, scale = _hermitian_minimum(lifted, np.asarray(w, dtype=float))
        relative = values / scale
        return np.where(relative >= -SIGN_TOLERANCE, np.abs(relative), relative)

    poles = np.log(np.linalg.eigvals(lifted.A).astype(complex) + 1e-300) / sample_time
    scans = scan_around(poles)
    grid = np.geomspace(1e-6 * nyquist, nyquist, SAMPLE_POINTS)
    points = np.union1d(grid, scans[(scans > grid[0]) & (scans < nyquist)])
    bands = negative_intervals(smallest, points)
    values, _ = _hermitian_minimum(lifted, points)
    best = int(np.argmin(values))
    minimum, at = float(values[best]), float(points[best])
    if 0 < best < len(points) - 1:  # refined between the grid's neighbours
        w, value = golden_minimum(lambda w: float(_hermitian_minimum(lifted, np.array([w]))[0][0]),
                                  float(points[best - 1]), float(points[best + 1]))  # fmt: skip
        if value < minimum:
            minimum, at = value, w
    return SampledPassivity(
        passive=not bands,
        stable=True,
        min_real=minimum if bands else max(minimum, 0.0),
        at_frequency=dominant_frequency(lifted, at) if bands else at,
        negative_bands=tuple(bands),
        **timing,
        lifted_frequency=at,
        omega=points,
        smallest=values,
    )


def lift_admittance(
    spec: Spec, controller: Lti, sample_time: float, delay: int, sub_samples: int
) -> SampledLti:
    """Return the lifted loop ``G(z)``: the force on ``M`` sub-intervals of each period to
    the average link velocity on each.

    State ``[x_SEA, u_1 .. u_d, x_K]`` at the samples, as
    :func:`sea_hinf.sampled_plant.sampled_loop_matrices`; inside a period the held force
    ``a`` (the delay line's last entry, or ``u[k]`` without delay) and the forces ``F_i``
    drive the SEA sampled at ``h = T / M``. The link's displacement over a sub-interval is
    computed as such (``Phi_h - I = A int_0^h e^(As) ds``), not as a difference of two
    positions: that difference lost ``eps / h`` of velocity, the size of the smallest
    energies a loop draws at 50 kHz.
    """
    step = sample_sea(spec, controller.inputs, sample_time / sub_samples, delay)
    period = SampledSea(
        np.linalg.matrix_power(step.Phi, sub_samples),
        sample_sea(spec, controller.inputs, sample_time, delay).Gamma,
        step.Cy, sample_time, delay,
    )  # fmt: skip
    A, _, C = sampled_loop_matrices(period, controller)
    n, size, m = step.Phi.shape[0], A.shape[0], sub_samples
    applied = np.zeros((1, size))
    if delay:
        applied[0, n + delay - 1] = 1.0
    else:
        applied = C[1:2]  # u[k] = D_K y[k] + C_K x_K[k]
    q = np.zeros(n)
    q[STATE_NAMES.index("link_position")] = 1.0
    h = sample_time / sub_samples
    plant = build_physical_loop_plant(spec)
    growth = plant.A @ zoh_matrices(plant.A, np.eye(n), h)[1]  # Phi_h - I, without cancelling
    state, forced = np.zeros((n, size)), np.zeros((n, m))  # x_i from the state and the forces
    state[:, :n] = np.eye(n)
    outputs, direct = np.zeros((m, size)), np.zeros((m, m))
    for i in range(m):
        step_state = growth @ state + step.Gamma[:, :1] @ applied
        step_forced = growth @ forced
        step_forced[:, i] += step.Gamma[:, 1]
        outputs[i], direct[i] = q @ step_state, q @ step_forced
        state, forced = state + step_state, forced + step_forced
    B = np.zeros((size, m))
    B[:n] = forced
    names = tuple(f"F_{i}" for i in range(m)), tuple(f"v_{i}" for i in range(m))
    return SampledLti(A, B, outputs / h, direct / h, *names, sample_time=sample_time)


def dominant_frequency(lifted: SampledLti, omega: float) -> float:
    """Return the strongest frequency of the worst force history at lifted frequency ``omega``.

    The eigenvector ``v`` of ``He G`` repeated over the periods with phase ``omega T`` is a
    force on the fine grid; its lines sit at ``omega + 2 pi k / T``, ``k`` = 0 .. M - 1
    (folded to the fine grid's Nyquist), the strongest chosen.
    """
    G = lifted.freqresp(np.array([omega]))[0]
    _, vectors = np.linalg.eigh((G + G.conj().T) / 2)
    v, m, T = vectors[:, 0], G.shape[0], lifted.sample_time
    lines = (omega * T + 2 * np.pi * np.arange(m)) / m  # per sub-interval
    amplitude = np.abs(np.exp(-1j * np.outer(lines, np.arange(m))) @ v)
    line = lines[int(np.argmax(amplitude))]
    folded = (line + np.pi) % (2 * np.pi) - np.pi
    return float(abs(folded) * m / T)


def _hermitian_minimum(lifted: SampledLti, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest eigenvalue of ``He G`` at each frequency, and ``|G|`` there (its scale)."""
    G = lifted.freqresp(omega)
    values = np.linalg.eigvalsh((G + np.conj(np.swapaxes(G, 1, 2))) / 2)[:, 0]
    scale = np.linalg.norm(G, ord=2, axis=(1, 2))
    return values, np.maximum(scale, np.finfo(float).tiny)
