"""Exact stability tests of a floating-point matrix, decided in exact integer arithmetic
with no eigenvalue solver: Hurwitz (every eigenvalue in the open left half-plane) and Schur
(every eigenvalue inside the unit circle).

A float is a dyadic rational, so a float matrix scaled by a power of two is an integer
matrix with the same eigenvalue signs. Its characteristic polynomial is computed exactly
(FLINT). For the Schur test the Cayley map ``z = (1 + s) / (1 - s)`` takes the unit disc onto
the left half-plane, so the same decision follows on the mapped polynomial (integer too).
FLINT's certified root enclosures (Arb) then decide each root whose enclosure lies
wholly on one side of the axis; where one touches it, Routh's array in exact rationals
decides: all its first-column entries positive (Hurwitz's criterion; a zero entry means a
root on or beyond the axis). The answer is exact for the matrix as it is stored, whatever
the condition of its eigenvalues; the enclosures only make it fast (Routh's array alone took
3.8 s on an 84-state passive design's loop whose entries span 16 decades, the enclosures
0.17 s).

They are the arbiters :func:`sea_hinf.lti.bound_growth_rates` and
:func:`sea_hinf.sampled_plant.bound_spectral_radius` call where an eigenvalue's
first-order error bound reaches the axis (the circle) but the rounding resolution there
does not. They add doubt, never remove it: a loop built in floating point carries the
rounding of its construction, so a pole within the resolution stays in doubt however the
stored matrix tests.
"""

from __future__ import annotations

import numpy as np


def is_exactly_hurwitz(matrix: np.ndarray) -> bool:
    """Return whether every eigenvalue of ``matrix``, exactly as stored, has a negative real
    part.

    Cost: FLINT's integer characteristic polynomial (0.03 s at 84 states) and root
    enclosures (0.17 s); Routh's array, run only where an enclosure touches the axis, takes
    seconds at that size (the bits grow with the entries' span), so the callers ask only
    where rounding leaves doubt.
    """
    A = np.asarray(matrix, dtype=float)
    if not np.all(np.isfinite(A)):
        return False
    if A.size == 0:
        return True
    if not np.any(A):
        return False  # the zero matrix: every eigenvalue at 0
    polynomial, _ = _integer_charpoly(A)
    return _is_hurwitz_polynomial(polynomial)


def is_exactly_schur(matrix: np.ndarray) -> bool:
    """Return whether every eigenvalue of ``matrix``, exactly as stored, lies inside the
    unit circle.

    The matrix is ``M 2^low`` with ``M`` integer and ``low <= 0``, so its eigenvalues are
    ``mu 2^low`` with ``mu`` those of ``M``: inside the circle when ``|mu| < R = 2^-low``. With
    ``mu = R (1 + s) / (1 - s)``, ``q(s) = (1 - s)^n p_M(mu)`` is an integer polynomial whose
    roots are in the open left half-plane exactly then; a degree below ``n`` is a root at
    ``z = -1``, on the circle. Cost as :func:`is_exactly_hurwitz`'s, with coefficients
    ``n log2 R`` bits larger: measured on random matrices with entries over 10 decades,
    0.06 s at 60 states and 1.2 s at 135.
    """
    import flint

    A = np.asarray(matrix, dtype=float)
    if not np.all(np.isfinite(A)):
        return False
    if not np.any(A):
        return True  # no states, or every eigenvalue at 0
    polynomial, low = _integer_charpoly(A)
    n, radius = polynomial.degree(), flint.fmpz(2) ** (-low)
    plus, minus = flint.fmpz_poly([1, 1]), flint.fmpz_poly([1, -1])
    mapped, power = flint.fmpz_poly([]), flint.fmpz_poly([1])  # power: (1 - s)^(n - k)
    for k in range(n, -1, -1):  # Horner in (1 + s), each term's (1 - s) power built up
        mapped = mapped * plus + polynomial[k] * radius**k * power
        power *= minus
    if mapped.degree() < n:
        return False
    return _is_hurwitz_polynomial(mapped if mapped[n] > 0 else -mapped)


def _integer_charpoly(A: np.ndarray):  # -> (flint.fmpz_poly, int)
    """The characteristic polynomial of ``A 2^-low``, an integer matrix, and ``low`` (at most
    0, every entry an integer times ``2^low``)."""
    import flint  # loaded only here: the arbiters run on few loops

    nonzero = A[A != 0.0]
    low = min(int(np.min(np.frexp(nonzero)[1])) - 53, 0)
    rows = [[_scaled(value, low) for value in row] for row in A.tolist()]
    return flint.fmpz_mat(rows).charpoly(), low


def _is_hurwitz_polynomial(polynomial) -> bool:
    """Every root of the integer polynomial (positive leading coefficient) in the open left
    half-plane: certified enclosures first, Routh's array where one touches the axis."""
    coefficients = [polynomial[k] for k in range(polynomial.degree(), -1, -1)]
    if any(c <= 0 for c in coefficients):  # Hurwitz polynomials have positive coefficients
        return False
    for root, _ in polynomial.complex_roots():  # certified enclosures of every root
        if root.real.lower() > 0:
            return False
        if not root.real.upper() < 0:  # an enclosure touching the axis: decide exactly
            return _routh_positive(coefficients)
    return True


def _scaled(value: float, low: int) -> int:
    """``value * 2^-low``, exactly (an integer, ``low`` being below every entry's last bit)."""
    numerator, denominator = value.as_integer_ratio()  # denominator a power of two
    return numerator * 2 ** (-low) // denominator


def _routh_positive(coefficients: list) -> bool:
    """Routh's first column of the monic-signed polynomial (highest power first) is all
    positive: every root in the open left half-plane (a zero entry: a root on the axis or a
    pair symmetric about it, never Hurwitz)."""
    import flint

    top = [flint.fmpq(c) for c in coefficients]
    if any(c <= 0 for c in top):  # Hurwitz polynomials have positive coefficients
        return False
    upper, lower = top[0::2], top[1::2]
    while lower:
        if lower[0] <= 0:
            return False
        ratio = upper[0] / lower[0]
        padded = [*lower[1:], *([flint.fmpq(0)] * len(upper))]
        upper, lower = lower, [upper[k + 1] - ratio * padded[k] for k in range(len(upper) - 1)]
    return True
