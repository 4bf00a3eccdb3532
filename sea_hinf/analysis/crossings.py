"""Where a real function of frequency changes sign: sampled, refined, never only trusted.

The exact tests (the Popov pencil of the positive-real test, the bounded-real Hamiltonian of
the gain crossovers) find sign changes as imaginary-axis eigenvalues. On high-order loops
their accuracy drops exactly where it matters: two crossings close together are a
near-double eigenvalue, and rounding moves it off the axis by about the square root of the
rounding (a 56-state passive design's negative band 241.05 to 241.50 rad/s came out as the
quartet +-3.7 +- 241.3j, a relative real part of 0.015, and the test called the design
positive real). So every verdict that rests on a sign is also sampled: on a log grid, on
scans around every eigenvalue's frequency (whatever its real part), and with every local
extremum of the samples refined between its neighbours (a band narrower than the grid's
spacing is still a local minimum there). A sign change found any of these ways is real
(the function is evaluated, not estimated), and the exact test's crossings are only added
to it. This is the rule of docs/design-note.md, "Verdicts": a verdict holds only when
nothing the analysis computed contradicts it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Function = Callable[[np.ndarray], np.ndarray]
"""A real function of frequency, vectorized: ``f(omega) -> values`` of the same shape."""

SCAN_WIDTH = 0.02
"""Half-width of the scan around an eigenvalue's frequency, relative, at least 4 real parts."""
SCAN_POINTS = 33
"""Points of each scan around an eigenvalue."""
REFINE_STEPS = 48
"""Golden-section steps of each local extremum (the bracket shrinks by 0.618^48 ~ 1e-10)."""
BISECTION_STEPS = 60
"""Bisection steps of each sign change, in log frequency."""


def scan_around(eigenvalues: np.ndarray, width: float = SCAN_WIDTH) -> np.ndarray:
    """Return log-spaced frequencies around each eigenvalue's ``|Im|``, rad/s, sorted.

    The window is ``|Im z| (1 +- max(width, 4 |Re z| / |z|))`` (at most a factor 2 either
    way): a near-double root pushed off the axis by rounding sits within a few real parts of
    the true pair. Eigenvalues on or near the real axis (``|Im z| <= 1e-9 |z|``) have no
    frequency to scan.
    """
    z = np.asarray(eigenvalues, dtype=complex)
    size = np.abs(z)
    keep = np.abs(z.imag) > 1e-9 * np.maximum(size, 1e-300)
    z, size = z[keep], size[keep]
    if not z.size:
        return np.zeros(0)
    w = np.abs(z.imag)
    half = np.minimum(np.maximum(width, 4.0 * np.abs(z.real) / size), 0.5)
    steps = np.linspace(-1.0, 1.0, SCAN_POINTS)
    return np.unique((w[:, None] * np.exp(np.log1p(half)[:, None] * steps[None, :])).ravel())


POLISH_WIDTH = 1e-6
"""Relative half-width in which a sampled root is bisected again on the accurate function."""


def find_roots(
    function: Function, omega: np.ndarray, accurate: Function | None = None
) -> np.ndarray:
    """Return every frequency in the range of ``omega`` where ``function`` changes sign.

    ``omega`` is sampled; each interior local minimum of ``|f|`` whose neighbours have its
    sign is refined by golden section between them (a pair of roots closer than the
    spacing shows there as a dip that does not reach zero); then each sign change of the
    augmented samples is bisected in log frequency. Roots of even multiplicity (touching
    zeros) are found only when the refinement reaches the other sign.

    Parameters
    ----------
    accurate
        The same function evaluated more accurately (and more slowly): each root is then
        bisected again on it within ``POLISH_WIDTH`` where it changes sign there.
    """
    omega, values = _augmented(function, np.unique(np.asarray(omega, dtype=float)))
    change = np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)
    if not change.size:
        return np.zeros(0)
    roots = _bisect(function, omega[change], omega[change + 1], values[change])
    if accurate is None:
        return roots
    low, high = roots * (1 - POLISH_WIDTH), roots * (1 + POLISH_WIDTH)
    at_low = accurate(low)
    changes = np.sign(at_low) * np.sign(accurate(high)) < 0
    roots[changes] = _bisect(accurate, low[changes], high[changes], at_low[changes])
    return roots


def negative_intervals(function: Function, omega: np.ndarray) -> list[tuple[float, float]]:
    """Return the intervals of ``omega``'s range where ``function < 0``, edges bisected.

    As :func:`find_roots`; an interval open at either end of the range ends there.
    """
    omega, values = _augmented(function, np.unique(np.asarray(omega, dtype=float)))
    negative = values < 0
    if not negative.any():
        return []
    change = np.flatnonzero(negative[:-1] != negative[1:])
    edges = _bisect(function, omega[change], omega[change + 1], values[change])
    starts = list(edges[negative[change + 1]])
    ends = list(edges[negative[change]])
    if negative[0]:
        starts.insert(0, float(omega[0]))
    if negative[-1]:
        ends.append(float(omega[-1]))
    return [(float(a), float(b)) for a, b in zip(starts, ends, strict=True)]


def _augmented(function: Function, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``omega`` and ``f(omega)`` with every same-sign local extremum's refined point added."""
    values = np.asarray(function(omega), dtype=float)
    if omega.size < 3:
        return omega, values
    inner, left, right = values[1:-1], values[:-2], values[2:]
    sign = np.sign(inner)
    same = (sign == np.sign(left)) & (sign == np.sign(right)) & (sign != 0)
    extremum = same & (sign * inner <= sign * left) & (sign * inner <= sign * right)
    index = np.flatnonzero(extremum) + 1
    if not index.size:
        return omega, values
    sign = np.sign(values[index])
    points, refined = _golden(function, omega[index - 1], omega[index + 1], sign)
    crossed = np.sign(refined) != sign
    omega = np.concatenate([omega, points[crossed]])
    values = np.concatenate([values, refined[crossed]])
    order = np.argsort(omega, kind="stable")
    return omega[order], values[order]


def _golden(
    function: Function, low: np.ndarray, high: np.ndarray, sign: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Minima of ``sign * f`` on each ``[low, high]``, in log frequency, all brackets at once."""
    ratio = (np.sqrt(5.0) - 1) / 2
    a, b = np.log(low), np.log(high)
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = sign * function(np.exp(c)), sign * function(np.exp(d))
    for _ in range(REFINE_STEPS):  # one new point per bracket and step
        left = fc < fd
        b, a = np.where(left, d, b), np.where(left, a, c)
        c, d = np.where(left, b - ratio * (b - a), d), np.where(left, c, a + ratio * (b - a))
        probe = sign * function(np.exp(np.where(left, c, d)))
        fc, fd = np.where(left, probe, fd), np.where(left, fc, probe)
    best = np.where(fc < fd, c, d)
    return np.exp(best), sign * np.minimum(fc, fd)


def _bisect(
    function: Function, low: np.ndarray, high: np.ndarray, low_values: np.ndarray
) -> np.ndarray:
    """The sign change inside each ``[low, high]`` (the ends of opposite signs), all at once."""
    a, b, fa = np.log(low), np.log(high), np.sign(low_values)
    for _ in range(BISECTION_STEPS):
        middle = 0.5 * (a + b)
        same = np.sign(function(np.exp(middle))) == fa
        a, b = np.where(same, middle, a), np.where(same, b, middle)
    return np.exp(0.5 * (a + b))
