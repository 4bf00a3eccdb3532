"""H-infinity norms of stable systems, verified: SLICOT AB13DD on an equilibrated realization.

Every norm seahinf reports rests on :func:`hinf_norm`. AB13DD (the Bruinsma-Steinbuch
algorithm: N. A. Bruinsma, M. Steinbuch, Systems & Control Letters 14:287-293, 1990) is run
on a realization balanced by :func:`balance_states` with inputs and outputs scaled by powers
of two, undone exactly on the result: unbalanced, it was off by -100 % to +142 % on badly
scaled systems (docs/design-note.md, section "Verification").
"""

from __future__ import annotations

import math

import numpy as np
import slycot

from sea_hinf.lti import Lti
from sea_hinf.sampled_plant import bound_spectral_radius

NORM_TOLERANCE = 1e-10
"""AB13DD's relative accuracy (its default); raise it only to trade accuracy for speed."""


def hinf_norm(system: Lti, sample_time: float | None = None) -> float:
    """Return the H-infinity norm of a stable system (SLICOT AB13DD).

    See :func:`peak_gain`; ``sample_time`` given: a discrete-time system.

    Raises
    ------
    ValueError
        The system is not stable (its H-infinity norm is infinite).
    """
    return peak_gain(system, sample_time)[0]


def peak_gain(system: Lti, sample_time: float | None = None) -> tuple[float, float]:
    """Return the H-infinity norm of a stable system and a frequency (rad/s) attaining it.

    ``sample_time`` None: ``system`` is continuous (stable: poles in the left half-plane,
    peak over the imaginary axis). Given (s): ``system`` is discrete, ``x[k+1] = A x[k] +
    B u[k]`` (stable: spectral radius below 1, peak over the unit circle, AB13DD with
    DICO = 'D'), and the frequency is ``theta / sample_time``.

    The realization is equilibrated first: states by :func:`balance_states`, inputs and
    outputs by one power of two each (undone exactly on the result). Unequilibrated,
    AB13DD was off by -100 % to +142 % on systems with state scalings of 10^+-4.

    Raises
    ------
    ValueError
        The system is not stable (its H-infinity norm is infinite).
    """
    discrete = sample_time is not None
    if not (is_schur_stable(system) if discrete else system.is_stable()):
        raise ValueError("the H-infinity norm of an unstable system is infinite")
    n, m, p = system.order, system.B.shape[1], system.C.shape[0]
    if n == 0:
        return float(np.linalg.norm(system.D, 2)), 0.0
    eq = system.rescaled(balance_states(system))
    b, c = (2.0 ** np.round(np.log2(max(np.linalg.norm(x), 1e-300))) for x in (eq.B, eq.C))
    gpeak, fpeak = slycot.ab13dd(
        "D" if discrete else "C", "I", "N", "D", n, m, p, eq.A, np.eye(n), eq.B / b, eq.C / c,
        eq.D / (b * c), NORM_TOLERANCE,
    )  # fmt: skip
    return float(gpeak * b * c), float(fpeak / sample_time if discrete else fpeak)


def is_schur_stable(system: Lti) -> bool:
    """True when a discrete system's spectral radius is below 1 (every pole inside |z| = 1)
    by more than its rounding bound (:func:`sea_hinf.sampled_plant.bound_spectral_radius`)."""
    return bool(bound_spectral_radius(system.A) < 1.0)


def balance_states(system: Lti, sweeps: int = 50) -> np.ndarray:
    """Return state scalings s (powers of two) that balance ``[A B; C 0]``.

    In coordinates ``x = diag(s) xt``, every state's row norm (in A and B) and column norm
    (in A and C) are within a factor of about two, as in MATLAB's ``ssbal``. This matters:
    the SEA's positions are 1e-3 m while the error weight's state is of order 1e2, and
    SB10FD returned unstable controllers at achievable gammas on the unscaled plant.

    Sweeps over the states in order, each state's scaling set from the others' (diagonal
    excluded). A state is evaluated again only when a state it is coupled to (through A)
    has changed since: otherwise its norms, hence its verdict "no change", are the same
    bits. On the synthesis's closed loops (14 states, 8 sweeps) that skips about half the
    evaluations, with the same result.
    """
    A2 = system.A**2
    np.fill_diagonal(A2, 0.0)
    columns, rows = list(A2.T), list(A2)  # views: the very vectors A2[:, i] and A2[i, :]
    coupled = [np.flatnonzero(line).tolist() for line in A2 + A2.T]  # through A, per state
    b2 = np.sum(system.B**2, axis=1).tolist()
    c2 = np.sum(system.C**2, axis=0).tolist()
    s = [1.0] * system.order  # Python floats: the same IEEE arithmetic, without numpy's
    square, inverse = np.ones(system.order), np.ones(system.order)  # per-scalar overhead
    stale = [True] * system.order  # may have changed since the state's last "no change"
    dot = np.dot  # a local name: the loop runs about a hundred times per call
    for _ in range(sweeps):
        changed = False
        for i in range(system.order):
            if not stale[i]:
                continue
            scale = s[i] * s[i]  # squared norms in the new coordinates (powers of two: exact)
            col = scale * (float(dot(columns[i], inverse)) + c2[i])
            row = (float(dot(rows[i], square)) + b2[i]) / scale
            exponent = _quarter_log2(row / col) if col and row else 0
            if exponent:
                s[i] *= 2.0**exponent
                square[i], inverse[i] = s[i] ** 2, s[i] ** -2.0
                for j in coupled[i]:
                    stale[j] = True
                changed = True
            else:
                stale[i] = False
        if not changed:
            break
    return np.array(s)


def _quarter_log2(ratio: float) -> int:
    """Return ``round(log2(ratio) / 4)``, ties to even, from the binary exponent (no log).

    With ``ratio = m 2^e``, ``0.5 <= m < 1``: ``log2(ratio) = (e - 1) + t``, ``0 <= t < 1``,
    so a quarter of it is ``q + (rho + t) / 4`` with ``e - 1 = 4 q + rho``. Exact, where
    ``round(0.25 * log2(ratio))`` could round a ratio within a few ulps of ``2^(4q+2)``
    either way. An infinite or zero ratio (norms past the float range) gives 0, the state
    left as it is: no power of two balances it, and the callers check what stays finite.
    """
    if not 0.0 < ratio < math.inf:
        return 0
    m, e = math.frexp(ratio)
    q, rho = divmod(e - 1, 4)
    if rho < 2:
        return q
    if rho == 3 or m != 0.5:
        return q + 1
    return q + (q & 1)  # exactly q + 1/2: to even
