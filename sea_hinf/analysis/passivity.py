"""Coupled stability: is the rendered driving-point admittance at the link passive?

An actuator whose port admittance ``Y(s)`` (external force F_ext to link velocity q') is
positive real is stable when coupled to *any* passive environment (a wall, a spring, a
human arm): this is the guarantee the passivity-based controller of the paper's [17] is
built for, and the paper's H-infinity design does not ask for it. For a SISO ``Y``,
positive real means: ``Y`` stable and ``Re Y(jw) >= 0`` at every frequency.

The frequency condition is decided exactly, not on a grid. ``2 Re Y(jw)`` is the Popov
function ``Phi(s) = Y(s) + Y(-s)`` on the imaginary axis; it is rational in ``w``, so it
can change sign only at its imaginary-axis zeros. Those are the purely imaginary
eigenvalues of ``Phi``'s zero pencil (the Hamiltonian of the KYP lemma; a pencil because
``Y`` is strictly proper, ``D + D^T = 0``, and the Hamiltonian matrix itself does not
exist), computed from a balanced realization. A zero where ``Re Y`` neither changes sign
nor touches zero (an infinite eigenvalue rounded to a huge finite one) is dropped. Between
consecutive crossings ``Re Y`` has one sign, tested at several log-spaced points against the
local ``|Y(jw)|`` (a band can span decades in which ``|Y|`` falls by orders of magnitude),
and a strictly proper ``Y`` of relative degree above one is never positive real. A frequency
grid is then used only to locate the minimum of ``Re Y`` for the report and the plot.

References: B. D. O. Anderson, S. Vongpanitlerd, *Network Analysis and Synthesis: A Modern
Systems Theory Approach*, Prentice-Hall, 1973 (positive-real functions and lemma); S. Boyd,
L. El Ghaoui, E. Feron, V. Balakrishnan, *Linear Matrix Inequalities in System and Control
Theory*, SIAM, 1994 (the KYP lemma and its Hamiltonian test). docs/design-note.md, section
"Positive-real test", has the measurements.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

from sea_hinf.analysis.crossings import negative_intervals, scan_around
from sea_hinf.analysis.frequency import frequency_grid
from sea_hinf.lti import Lti

METHOD = (
    "positive-real test: stability of Y plus the sign of Re Y(jw) between the imaginary-axis "
    "zeros of the Popov function Y(s) + Y(-s) (generalized eigenvalues of its zero pencil), "
    "tested relative to |Y(jw)|, and relative degree at most one; contradicted by any "
    "negative Re Y found on a log grid, on scans around every Popov zero (a close pair of "
    "crossings can come out as an off-axis quartet) or at a refined local minimum"
)
IMAGINARY_TOLERANCE = 1e-7
"""Relative size of the real part below which a Popov zero counts as on the imaginary axis."""
SIGN_TOLERANCE = 1e-9
"""``Re Y(jw)`` above ``-SIGN_TOLERANCE * |Y(jw)|`` counts as non-negative (rounding)."""
SAMPLE_POINTS = 600
"""Log-spaced points of the sampled check (plus scans around every Popov zero)."""
POINTS_PER_DECADE = 8
"""Sign-test points per decade of an interval between crossings (at least 8 per interval)."""
RELATIVE_DEGREE_TOLERANCE = 1e-12
"""``|C B|`` below this times ``|C| |B|`` (with ``D = 0``) means relative degree above one."""


@dataclass(frozen=True)
class PassivityResult:
    """Verdict of the positive-real test on a driving-point admittance.

    Attributes
    ----------
    passive
        True when ``Y`` is stable and ``Re Y(jw) >= 0`` at every frequency.
    stable
        True when every pole of ``Y``'s closed loop has a negative real part.
    min_real
        Minimum of ``Re Y(jw)`` over ``w >= 0``, (m/s)/N; negative means the port
        generates energy at ``at_frequency``.
    at_frequency
        Frequency of that minimum, rad/s.
    crossings
        Frequencies where ``Re Y(jw)`` is zero (the Popov function's imaginary zeros), rad/s.
    negative_bands
        ``(start, end)`` frequency intervals where ``Re Y(jw) < 0``, rad/s.
    method
        How the verdict was reached.
    omega, real_part
        A log grid and ``Re Y`` on it, for plots.
    """

    passive: bool
    stable: bool
    min_real: float
    at_frequency: float
    crossings: tuple[float, ...]
    negative_bands: tuple[tuple[float, float], ...]
    method: str
    omega: np.ndarray
    real_part: np.ndarray


def driving_point_admittance(loop: Lti) -> Lti:
    """Return ``Y``: the loop's first input (F_ext) to its ``link_velocity`` output."""
    return loop.select(outputs=["link_velocity"], inputs=[loop.inputs[0]])


def assess_passivity(loop: Lti) -> PassivityResult:
    """Decide whether the closed loop's admittance F_ext -> link velocity is positive real.

    Parameters
    ----------
    loop
        A closed loop with F_ext as first input and a ``link_velocity`` output, such as
        :attr:`sea_hinf.pipeline.Evaluation.loop` (any controller: H-infinity, baseline,
        reduced).
    """
    admittance = driving_point_admittance(loop)
    stable = admittance.is_stable()
    zeros = popov_zeros(admittance)
    crossings = _sign_changes(admittance, on_axis_frequencies(zeros))
    grid = frequency_grid(admittance, points=SAMPLE_POINTS)
    omega = np.union1d(grid, crossings)
    response = admittance.freqresp(omega)[:, 0, 0]  # once, for Re Y and its scale
    real_part = response.real
    scale = float(np.max(np.abs(response))) or 1.0
    top = 10.0 * max(omega[-1], *crossings, 1.0)
    edges = np.concatenate([[0.0], crossings, [top]])
    bands: list[tuple[float, float]] = []
    bottom = 1e-3 * np.min(np.append(crossings, grid[0]))  # Re Y(0) may be a rounded zero
    for low, high in itertools.pairwise(edges):
        if _negative_between(admittance, max(low, bottom), high, open_end=high == top):
            if bands and bands[-1][1] == low:  # a touching zero inside a negative band
                low = bands.pop()[0]
            bands.append((float(low), float(high)))
    sampled = _sampled_bands(admittance, np.union1d(grid, scan_around(zeros)))
    missed = [band for band in sampled if not any(_overlap(band, other) for other in bands)]
    bands = _merge_bands(bands + sampled)
    crossings = np.union1d(crossings, [w for band in missed for w in band if w < grid[-1]])
    min_real, at = _minimum(admittance, omega, real_part, bands, SIGN_TOLERANCE * scale)
    return PassivityResult(
        passive=bool(stable and not bands and _relative_degree_at_most_one(admittance)),
        stable=stable,
        min_real=min_real,
        at_frequency=at,
        crossings=tuple(float(w) for w in crossings),
        negative_bands=tuple(bands),
        method=METHOD,
        omega=omega,
        real_part=real_part,
    )


def _negative_between(admittance: Lti, low: float, high: float, open_end: bool) -> bool:
    """True when ``Re Y(jw) < -SIGN_TOLERANCE |Y(jw)|`` somewhere strictly inside (low, high).

    ``Re Y`` has one sign between crossings, but near a crossing or where ``|Y|`` is small it
    is small too: several log-spaced points (``POINTS_PER_DECADE``) are tested, each against
    the local ``|Y|``, so that a band spanning decades is not judged by one rounded value
    against the global maximum. The last interval reaches ``1e3`` times its start, where
    ``Re Y`` already follows its high-frequency asymptote.
    """
    high = 1e3 * high if open_end else high
    count = max(8, int(np.ceil(POINTS_PER_DECADE * np.log10(high / low))))
    points = np.geomspace(low, high, count + 2)[1:-1]
    response = admittance.freqresp(points)[:, 0, 0]
    return bool(np.any(response.real < -SIGN_TOLERANCE * np.abs(response)))


def _sampled_bands(admittance: Lti, omega: np.ndarray) -> list[tuple[float, float]]:
    """Bands where ``Re Y < -SIGN_TOLERANCE |Y|`` found by sampling, each confirmed exactly.

    The pencil's eigenvalues lose accuracy with the order: a pair of crossings a fraction
    of a percent apart is a near-double zero, and rounding splits it into an off-axis
    quartet (a 56-state design's band 241.05 to 241.50 rad/s came out as +-3.7 +- 241.3j),
    so the sign test between crossings never looks inside the band. ``omega`` (a log grid
    and scans around every Popov zero, :func:`sea_hinf.analysis.crossings.scan_around`) is
    sampled on the Schur form (fast, about 2e-8 of the value), every local minimum is
    refined (:func:`sea_hinf.analysis.crossings.negative_intervals`), and a band counts
    when the balanced solve (:meth:`sea_hinf.lti.Lti.freqresp`, 1e-10) confirms it.
    """

    def ratio(w: np.ndarray) -> np.ndarray:
        response = admittance.scan_response(w)[:, 0, 0]
        return response.real / np.maximum(np.abs(response), np.finfo(float).tiny) + SIGN_TOLERANCE

    bands = []
    for low, high in negative_intervals(ratio, omega):
        points = np.geomspace(low, high, 9) if high > low else np.array([low])
        response = admittance.freqresp(points)[:, 0, 0]
        if np.any(response.real < -SIGN_TOLERANCE * np.abs(response)):
            bands.append((low, high))
    return bands


def _overlap(band: tuple[float, float], other: tuple[float, float]) -> bool:
    return band[0] <= other[1] and other[0] <= band[1]


def _merge_bands(bands: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Sorted, overlapping or touching bands joined."""
    merged: list[tuple[float, float]] = []
    for low, high in sorted(bands):
        if merged and low <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], high))
        else:
            merged.append((low, high))
    return merged


def _sign_changes(admittance: Lti, candidates: np.ndarray) -> np.ndarray:
    """Keep the Popov zeros where ``Re Y`` crosses or touches zero; drop spurious ones.

    Infinite eigenvalues of the zero pencil can come out as huge finite ones on the axis
    (2.3e10 rad/s for an admittance of relative degree 3): there ``Re Y`` has the same sign
    and about the same size, relative to ``|Y|``, on both sides and at the point. A true
    crossing changes sign across ``w (1 +- 1e-4)``; a touching zero is far smaller at the
    point than beside it.
    """
    kept = []
    for w in candidates:
        response = admittance.freqresp(w * np.array([1 - 1e-4, 1.0, 1 + 1e-4]))[:, 0, 0]
        below, at, above = response.real / np.maximum(np.abs(response), np.finfo(float).tiny)
        if np.sign(below) != np.sign(above) or abs(at) <= 1e-2 * min(abs(below), abs(above)):
            kept.append(w)
    return np.array(kept)


def _relative_degree_at_most_one(admittance: Lti) -> bool:
    """False for a strictly proper ``Y`` with ``C B = 0``: such a ``Y`` is never positive real.

    A positive-real function has relative degree -1, 0 or 1 (e.g. Anderson and Vongpanitlerd,
    *Network Analysis and Synthesis*, Prentice-Hall, 1973, sec. 2.7); this guards the
    frequency test where ``Re Y`` is too small to be seen at high frequency.
    """
    B, C, D = admittance.B, admittance.C, admittance.D
    gain = np.linalg.norm(C) * np.linalg.norm(B)
    return bool(abs(D[0, 0]) > 0 or abs((C @ B)[0, 0]) > RELATIVE_DEGREE_TOLERANCE * gain)


def popov_crossings(admittance: Lti) -> np.ndarray:
    """Return the distinct frequencies ``w > 0`` at which ``Re Y(jw) = 0``, sorted, rad/s.

    They are the imaginary-axis zeros of ``Phi(s) = Y(s) + Y(-s)``, realized as
    ``A_p = diag(A, -A^T)``, ``B_p = [B; C^T]``, ``C_p = [C, -B^T]``, ``D_p = D + D^T``;
    its zeros are the finite generalized eigenvalues of ``([A_p B_p; C_p D_p], diag(I, 0))``,
    computed from a balanced realization (LAPACK's ``gebal`` scaling of ``A``).
    """
    return on_axis_frequencies(popov_zeros(admittance))


def on_axis_frequencies(zeros: np.ndarray) -> np.ndarray:
    """The distinct positive frequencies of the zeros on the imaginary axis, sorted."""
    on_axis = np.abs(zeros.real) <= IMAGINARY_TOLERANCE * np.maximum(1.0, np.abs(zeros))
    frequencies = np.sort(np.abs(zeros[on_axis].imag))
    frequencies = frequencies[frequencies > IMAGINARY_TOLERANCE]
    if frequencies.size == 0:
        return frequencies
    distinct = [frequencies[0]]
    for w in frequencies[1:]:  # +-jw give the same w; two close crossings stay two
        if w - distinct[-1] > 1e-12 * w:
            distinct.append(w)
    return np.array(distinct)


def popov_zeros(admittance: Lti) -> np.ndarray:
    """All finite zeros of ``Y(s) + Y(-s)``, on the axis or not (see :func:`popov_crossings`)."""
    n = admittance.order
    if n == 0:
        return np.array([], dtype=complex)
    # Balanced A and unit-norm B, C (Y times a positive constant: the same zeros of Re Y).
    # Unbalanced, coefficients from 1 to 5e9 moved a crossing at 27 rad/s off the axis.
    scaling = balance(admittance.A)[3]
    A = admittance.A * scaling[None, :] / scaling[:, None]
    B, C = admittance.B / scaling[:, None], admittance.C * scaling[None, :]
    size = np.linalg.norm(B) * np.linalg.norm(C) or 1.0
    B, C, D = B / (np.linalg.norm(B) or 1.0), C / (np.linalg.norm(C) or 1.0), admittance.D / size
    pencil = np.zeros((2 * n + 1, 2 * n + 1))
    pencil[:n, :n], pencil[n : 2 * n, n : 2 * n] = A, -A.T
    pencil[:n, -1], pencil[n : 2 * n, -1] = B[:, 0], C[0]
    pencil[-1, :n], pencil[-1, n : 2 * n], pencil[-1, -1] = C[0], -B[:, 0], (D + D.T)[0, 0]
    # Balancing (a diagonal similarity, which leaves the diagonal mass matrix alone) keeps
    # the zeros accurate when the scales differ widely, e.g. a 3e4 rad/s controller pole.
    pencil = balance(pencil)[0]
    mass = np.diag(np.append(np.ones(2 * n), 0.0))
    return _finite_eigenvalues(pencil, mass)


def balance(matrix: np.ndarray) -> tuple:
    """LAPACK xGEBAL scaling only (no permutation): ``(balanced, lo, hi, scaling, info)``.

    What ``scipy.linalg.matrixbalance(matrix, permute=False)`` computes, called directly:
    the coupled-stability analysis balances two small matrices per environment line, where
    the wrapper's checks cost more than the balancing.
    """
    return lapack.dgebal(matrix, scale=1, permute=0)


def _finite_eigenvalues(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The finite generalized eigenvalues of ``(a, b)``, by LAPACK xGGEV.

    The same workspace query and call as ``scipy.linalg.eigvals(a, b)`` (the same values),
    without its wrapper's overhead; infinite eigenvalues (``beta = 0``) are dropped.
    """
    lwork = _ggev_workspace(a.shape[0])
    alphar, alphai, beta, *_, info = lapack.dggev(a, b, compute_vl=0, compute_vr=0, lwork=lwork)
    if info != 0:
        raise np.linalg.LinAlgError(f"generalized eigenvalues (xGGEV) failed: info {info}")
    alpha = alphar + 1j * alphai
    finite = beta != 0
    zeros = alpha[finite] / beta[finite]
    return zeros[np.isfinite(zeros)]


@functools.cache
def _ggev_workspace(n: int) -> int:
    """xGGEV's optimal workspace for order ``n``: scipy's query, as scipy asks it, once per order.

    LAPACK's DGGEV sizes it from ``n`` and the block sizes of ILAENV alone, never from the
    matrices, so one query per order gives every call the workspace it had before.
    """
    eye = np.eye(n)
    return int(lapack.dggev(eye, eye, lwork=-1)[-2][0].real)


def _real_part(admittance: Lti, omega: np.ndarray) -> np.ndarray:
    return admittance.freqresp(omega)[:, 0, 0].real


def _minimum(
    admittance: Lti,
    omega: np.ndarray,
    real_part: np.ndarray,
    bands: list[tuple[float, float]],
    tolerance: float,
) -> tuple[float, float]:
    """Return (min Re Y, frequency): refined inside the negative bands, else from the grid.

    Values within ``tolerance`` of zero count as zero (rounding), and the first such
    frequency is reported: without a negative band the minimum is 0 at w = 0 for every
    loop with a finite static stiffness (no velocity at DC).
    """
    values = np.concatenate([[_real_part(admittance, np.array([0.0]))[0]], real_part])
    values[np.abs(values) <= tolerance] = 0.0
    points = np.concatenate([[0.0], omega])
    best = int(np.argmin(values))
    minimum, at = float(values[best]), float(points[best])
    for low, high in bands:
        w, value = golden_minimum(
            lambda w: _real_part(admittance, np.array([w]))[0], max(low, omega[0]), high
        )
        if value < minimum:
            minimum, at = value, w
    return minimum, at


def golden_minimum(
    function: Callable[[float], float], low: float, high: float, iterations: int = 60
) -> tuple[float, float]:
    """Return (w, f(w)) at the minimum of a unimodal ``f`` on [low, high], in log w.

    Golden-section search (avoids importing scipy.optimize for one scalar minimum); 60
    steps shrink the bracket by 0.618^60, far below the frequency resolution that matters.
    """
    ratio = (np.sqrt(5.0) - 1) / 2
    a, b = np.log(low), np.log(high)
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = function(np.exp(c)), function(np.exp(d))
    for _ in range(iterations):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = function(np.exp(c))
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = function(np.exp(d))
    return (float(np.exp(c)), float(fc)) if fc < fd else (float(np.exp(d)), float(fd))
