"""A certificate for every stiffness between the grid points of the class test at the rate.

The class test at the rate (:mod:`sea_hinf.analysis.rate_coupling`) samples each (mass,
damping) line of the class on a stiffness grid: an unstable band narrower than a grid
interval would be missed. This module proves a whole stiffness interval ``[c - h, c + h]``
stable at once, with one quadratic Lyapunov function ``V(x) = x' P x`` that decreases along
the sampled loop at every stiffness of the interval (then no eigenvalue of any of those
loops reaches the unit circle, defective ones included):

1. the loop depends on the stiffness only through the SEA's held transition, the top rows
   of ``expm(X + delta N)`` (``N``: the stiffness's one entry), and affinely. Its Taylor
   coefficients ``F_0 .. F_ORDER`` in ``delta`` come exact from one exponential of a block
   bidiagonal matrix (C. F. Van Loan, "Computing integrals involving the matrix
   exponential", IEEE TAC 23(3), 1978), so the loop is ``M(delta) = sum delta^j M_j + R``;
2. the tail ``R`` past ``ORDER`` is bounded from the Dyson series,
   ``||F_j|| <= g^(j+1) ||N||^j / j!`` with ``g = exp(max(mu(X), 0))`` and ``mu`` the
   logarithmic norm, in the better of two balanced scalings, plus an allowance for the
   exponential's rounding; the terms past :data:`KEPT` join it through their norms;
3. ``P`` makes the loop contract: ``P(t) = W(t)^H W(t)`` with ``W(t)`` the loop's inverse
   eigenvectors followed to first order in the stiffness (the least conservative where they
   are well conditioned: the poles may move along the circle across the interval), else a
   fixed ``P``, the Stein solution for ``M / r`` at the centre with ``r`` between the
   spectral radius and 1 (robust where two poles meet). ``P(t)`` may depend on the
   stiffness, which does not change with time: one ``P`` per stiffness suffices;
4. with ``G(t) = M_KEPT(t h)' P(t) M_KEPT(t h) - P(t) + sigma I`` (``sigma`` bounds what the
   tail and the rounding can add) and ``-G(0) = U diag(l) U'``, the interval is certified
   when the spectral norms of ``diag(l)^-1/2 U' G_k U diag(l)^-1/2`` (``G_k`` the
   coefficient of ``t^k``, ``k >= 1``) sum below 1: then ``G(t)`` is negative definite for
   every ``|t| <= 1``.

An interval that fails is halved, down to :data:`NARROWEST` of its stiffness (near 0, of the
grid's first positive one: :func:`cover_lines`). Everything is
evaluated in floating point with the rounding allowances above: a certificate of the
algebra, not of interval arithmetic. It cannot certify the stiffness where a pole reaches
the circle (the wall), so a line is certified up to a stiffness just below its wall.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np
from scipy import linalg

ORDER = 6
"""Taylor terms of the held transition in the stiffness computed (one exponential of a
``7 (n + 1)`` square matrix): the terms past :data:`KEPT` enter by their norms, the tail past
this by its bound."""
KEPT = 4
"""Taylor terms kept as a polynomial in the Lyapunov test (the rest enter through their
norms, isotropically, which an ill-conditioned ``P`` pays for): the test's matrix polynomial
has degree ``2 KEPT + 2``. On a class the paper's k_des 300 N/m sampled design meets at
1 kHz on the grid (contact damping from 1 N s/m), 4 proves every line in 6,484 intervals
(2.0 s); 2 takes 25,942 (7.9 s), and 3 and 5 take more time than 4."""
FRONT = 8
"""Intervals tested per line and round: more rounds with fewer, or fewer with more."""
MOST_TESTS = 4000
"""Intervals tested per line at most. The paper's sampled designs at 1 kHz never use them
up (the k_des 300 N/m design's hardest line takes 3,890; its median, 52)."""
NARROWEST = 1e-9
"""Intervals narrower than this fraction of their stiffness are not split further: what
stays uncertified next to a wall."""
STEIN_RADIUS = 0.5
"""Where ``P`` from the eigenvectors fails, the Stein solution for ``M / r`` is tried, with
``r = rho + theta (1 - rho)`` at this theta: on the paper's k_des 3000 N/m design at 1 kHz it
certifies 5,692 of the 14,167 intervals the eigenvectors do not (9,815 of 18,290)."""
DOUBLINGS = 40
"""Most squarings of Smith's iteration for the Stein solution (it stops once the powers of
``M / r`` are negligible; any truncation still gives a ``P > 0`` that the test then checks)."""
_EPS = float(np.finfo(float).eps)

Loops = Callable[[np.ndarray], np.ndarray]
"""``S (batch, n, n + 1) -> loop matrices (batch, nl, nl)``: affine in the held transition
``S = [Phi, Gamma_u]``."""


def certify_intervals(
    transitions: np.ndarray,
    direction: np.ndarray,
    half_widths: np.ndarray,
    loops: Loops,
    held: np.ndarray,
) -> np.ndarray:
    """Return, per interval, whether every stiffness in it gives a stable loop.

    Parameters
    ----------
    transitions
        ``X`` at each interval's centre, ``(batch, s, s)``: ``[[A T, B_u T], [0, 0]]``, the
        SEA with its environment and the held force, one sample.
    direction
        ``N``, ``(batch, s, s)``: the change of ``X`` per unit of stiffness.
    half_widths
        ``h``, ``(batch,)``, in stiffness.
    loops
        The loop matrix of a held transition (affine in it).
    held
        ``W``, ``(s, nl)``: what the held transition acts on, ``[x_SEA; u_applied] = W x``
        for the loop's state ``x`` (so that the remainder is measured in the loop's scaling).
    """
    s = transitions.shape[-1]
    n = s - 1
    batch = transitions.shape[0]
    p = ORDER
    big = np.zeros((batch, (p + 1) * s, (p + 1) * s))
    for j in range(p + 1):
        big[:, j * s : (j + 1) * s, j * s : (j + 1) * s] = transitions
        if j < p:
            big[:, j * s : (j + 1) * s, (j + 1) * s : (j + 2) * s] = direction
    flow = linalg.expm(big)
    origin = loops(np.zeros((batch, n, s)))
    M = [loops(flow[:, :n, :s])]
    M += [loops(flow[:, :n, j * s : (j + 1) * s]) - origin for j in range(1, p + 1)]
    scale = _balance(M[0])
    ratio = scale[:, None, :] / scale[:, :, None]
    h = np.asarray(half_widths, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):  # too wide: not finite, refused
        terms = [M[j] * ratio * (h**j)[:, None, None] for j in range(p + 1)]  # in t = delta / h
        norms = np.stack([np.linalg.norm(term, axis=(-2, -1)) for term in terms], axis=-1)
        remainder = _remainder(transitions, direction, h, scale, held) + 8 * _EPS * norms.sum(-1)
        remainder += norms[:, KEPT + 1 :].sum(-1)  # the terms past KEPT, bounded by their norms
        terms = terms[: KEPT + 1]
        reach = norms[:, : KEPT + 1].sum(-1)  # ||M_KEPT(delta)|| for |delta| <= h
        nl = terms[0].shape[-1]
        sigma = 2 * reach * remainder + remainder**2 + 10 * nl * _EPS * (reach**2 + 1)
    values, vectors = np.linalg.eig(terms[0])
    rho = np.abs(values).max(-1)
    certified = np.zeros(batch, dtype=bool)
    pending = (rho < 1.0) & np.isfinite(sigma)  # an interval too wide for the bound: refused
    for theta in (None, STEIN_RADIUS):
        index = np.flatnonzero(pending)
        if not index.size:
            break
        mine = [term[index] for term in terms]
        if theta is None:
            P = _following(mine[:2], values[index], vectors[index])
        else:
            P = [_stein(mine[0], rho[index], theta)]
        ok = _decreases(P, mine, sigma[index])
        certified[index[ok]] = True
        pending[index[ok]] = False
    return certified


def cover_lines(
    certify: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    grids: list[np.ndarray],
) -> np.ndarray:
    """Certify each line from its grid's first point to its last; return how far each got.

    ``certify(line, centre, half_width) -> ok`` takes arrays, one interval per entry, every
    line's in one batch. A line's intervals start as its grid's; each round tests the
    :data:`FRONT` leftmost untested intervals of every line (only the part certified
    without a gap from the first point counts), and an interval that fails is replaced by
    its halves until it is :data:`NARROWEST` of its stiffness wide (near 0: of the grid's
    first positive stiffness, so that a line unprovable from 0 stops there): there the line
    stops.
    A line also stops after :data:`MOST_TESTS` intervals. The result is, per line, the end
    of its certified part.
    """
    queues = [[(float(a), float(b)) for a, b in itertools.pairwise(grid)] for grid in grids]
    floors = [float(grid[grid > 0][0]) if np.any(grid > 0) else 0.0 for grid in grids]
    done: list[list[tuple[float, float]]] = [[] for _ in grids]
    tests = [0 for _ in grids]
    while any(queues):
        batch = [(line, *item) for line, queue in enumerate(queues) for item in queue[:FRONT]]
        line = np.array([item[0] for item in batch])
        a = np.array([item[1] for item in batch])
        b = np.array([item[2] for item in batch])
        ok = certify(line, (a + b) / 2, (b - a) / 2)
        for which in set(line.tolist()):
            mine = np.flatnonzero(line == which)
            tested = queues[which][: len(mine)]
            rest = queues[which][len(mine) :]
            tests[which] += len(mine)
            halves: list[tuple[float, float]] = []
            for index, (lo, hi) in zip(mine, tested, strict=True):
                if ok[index]:
                    done[which].append((lo, hi))
                elif hi - lo > NARROWEST * max(hi, floors[which]):
                    halves += [(lo, (lo + hi) / 2), ((lo + hi) / 2, hi)]
                else:  # too narrow to split: the line's certified part ends at lo
                    rest = []
                    break
            queues[which] = sorted(halves + rest) if tests[which] < MOST_TESTS else []
    return np.array([_reach(parts, grid[0]) for parts, grid in zip(done, grids, strict=True)])


def _reach(parts: list[tuple[float, float]], start: float) -> float:
    """The end of the certified part without a gap from ``start`` (``start`` itself when
    nothing from it is certified)."""
    end = start
    for a, b in sorted(parts):
        if a > end:
            break
        end = max(end, b)
    return end


def _remainder(
    transitions: np.ndarray,
    direction: np.ndarray,
    h: np.ndarray,
    scale: np.ndarray,
    held: np.ndarray,
) -> np.ndarray:
    """Bound ``||sum_{j > ORDER} delta^j F_j||`` for ``|delta| <= h``, mapped into the loop
    in its scaling ``scale``: the transition's rows are the loop's first, its columns are
    scaled by ``W``'s rows (each of unit norm in the loop's scaling) and the map's norm
    ``||W||`` multiplies the bound.

    The Dyson bound is taken in two scalings of the transition, the loop's and the
    transition's own balancing (then carried into the loop's by the scalings' ratio), and
    the smaller kept: either can be orders of magnitude the smaller.
    """
    n = transitions.shape[-1] - 1
    weighted = held[None] * scale[:, None, :]
    loop = np.linalg.norm(weighted, axis=-1)  # D_s: W's rows in the loop's scaling
    loop[:, :n] = scale[:, :n]
    loop[loop == 0.0] = 1.0
    spread = np.linalg.norm(weighted / loop[:, :, None], 2, axis=(-2, -1))
    own = _balance(transitions)
    carried = (own / loop).max(-1) * (loop / own).max(-1)  # ||D_s^-1 D|| ||D^-1 D_s||
    bounds = [_dyson_tail(transitions, direction, h, loop), carried * _dyson_tail(
        transitions, direction, h, own)]  # fmt: skip
    return spread * np.minimum(*bounds)


def _dyson_tail(X: np.ndarray, N: np.ndarray, h: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``g sum_{j > ORDER} (h ||N|| g)^j / j!`` in the scaling ``D^-1 X D``, with
    ``g = exp(max(mu(X), 0))`` bounding ``||exp(X t)||`` for ``0 <= t <= 1``."""
    ratio = scale[:, None, :] / scale[:, :, None]
    X, N = X * ratio, N * ratio
    with np.errstate(over="ignore", invalid="ignore"):  # a wide interval's bound: inf, refused
        g = np.exp(np.maximum(np.linalg.eigvalsh(_symmetric(X))[:, -1], 0.0))
        step = h * np.linalg.norm(N, 2, axis=(-2, -1)) * g
        tail = g * step ** (ORDER + 1) / math.factorial(ORDER + 1) * np.exp(step)
    return np.where(np.isnan(tail), np.inf, tail)


def _balance(matrices: np.ndarray, sweeps: int = 20) -> np.ndarray:
    """Diagonal scalings (powers of 2) that balance each matrix's rows against its columns
    (Osborne's iteration one index at a time, as LAPACK's gebal without permutations; all
    at once it cycles): ``D^-1 M D`` is balanced for ``D = diag(scale)``."""
    M = np.abs(matrices)
    M[..., np.arange(M.shape[-1]), np.arange(M.shape[-1])] = 0.0
    scale = np.ones(M.shape[:-1])
    for _ in range(sweeps):
        moved = False
        for i in range(M.shape[-1]):
            rows, cols = M[..., i, :].sum(-1), M[..., :, i].sum(-1)
            both = (rows > 0) & (cols > 0)
            ratio = np.where(both, rows, 1.0) / np.where(both, cols, 1.0)
            d = 2.0 ** np.round(0.5 * np.log2(ratio))  # row i / d and column i * d meet
            if np.all(d == 1.0):
                continue
            moved = True
            scale[..., i] *= d
            M[..., i, :] /= d[..., None]
            M[..., :, i] *= d[..., None]
        if not moved:
            break
    return scale


def _following(
    terms: list[np.ndarray], values: np.ndarray, vectors: np.ndarray
) -> list[np.ndarray]:
    """``P(t) = P_0 + t P_1 + t^2 P_2 = W(t)^H W(t)``, ``W(t) = (I - t C) V^-1``: the inverse
    eigenvectors of the loop ``M_0 + t M_1`` to first order in ``t`` (``C_ij = E_ij / (l_j -
    l_i)``, ``E = V^-1 M_1 V``), so that ``W M W^-1`` stays diagonal to first order while the
    poles move along the circle: a ``P`` fixed over the interval would have to absorb that
    motion in its margin. Poles that meet are not followed (their ``C_ij`` is not finite);
    near-singular eigenvectors give an ill-conditioned ``P(t)``, which the test refuses."""
    with np.errstate(all="ignore"):
        inverse = np.linalg.pinv(vectors)
        E = inverse @ terms[1] @ vectors
        gap = values[:, None, :] - values[:, :, None]
        C = E / gap
        C[~np.isfinite(C) | np.eye(values.shape[-1], dtype=bool)] = 0.0  # met poles: not followed
        moved = C @ inverse
        P0 = np.conj(np.swapaxes(inverse, -1, -2)) @ inverse
        P1 = -np.conj(np.swapaxes(inverse, -1, -2)) @ moved
        P2 = np.conj(np.swapaxes(moved, -1, -2)) @ moved
    return [_symmetric(np.real(P0)), _symmetric(np.real(P1 + np.conj(np.swapaxes(P1, -1, -2)))),
            _symmetric(np.real(P2))]  # fmt: skip


def _stein(M0: np.ndarray, rho: np.ndarray, theta: float) -> np.ndarray:
    """The Stein solution of ``(M / r)' P (M / r) - P = -I`` with ``r = rho + theta (1 -
    rho)`` per loop (Smith's doubling: ``P = sum_k (A')^k A^k``, ``A = M / r``; robust where
    two poles meet and the eigenvectors are not; ``nan`` where it overflows)."""
    A = M0 / (rho + theta * (1.0 - rho))[:, None, None]
    P = np.repeat(np.eye(M0.shape[-1])[None], len(M0), axis=0)
    with np.errstate(over="ignore", invalid="ignore"):  # overflowed: not finite, refused
        for _ in range(DOUBLINGS):  # P_k: the first 2^k terms
            P = P + np.swapaxes(A, -1, -2) @ P @ A
            A = A @ A
            if np.all(np.abs(A).max(axis=(-2, -1)) < 1e-18):
                break
    return _symmetric(P)


def _decreases(P: list[np.ndarray], terms: list[np.ndarray], sigma: np.ndarray) -> np.ndarray:
    """Whether ``x' P(t) x``, ``P(t) = sum t^k P_k``, decreases along every loop
    ``sum t^j terms_j + R``, ``|t| <= 1`` (``||R||`` bounded through ``sigma``, for a ``P`` of
    unit norm). ``P(t)`` is then positive definite on the whole interval, since ``P_0`` is: at
    a first ``t`` where it turned singular, ``x' G(t) x >= 0`` for ``x`` in its kernel."""
    eye = np.eye(P[0].shape[-1])
    ok = np.all([np.isfinite(p).all(axis=(-2, -1)) for p in P], axis=0)
    P = [np.where(ok[:, None, None], p, eye if k == 0 else 0.0) for k, p in enumerate(P)]
    spectrum = np.linalg.eigvalsh(P[0])
    ok &= spectrum[:, 0] > 0
    top = np.abs(spectrum).max(-1)
    P = [p / top[:, None, None] for p in P]
    size = 1.0 + sum(np.linalg.norm(p, 2, axis=(-2, -1)) for p in P[1:])  # ||P(t)|| at most
    G = [np.zeros_like(P[0]) for _ in range(2 * len(terms) + len(P) - 2)]
    with np.errstate(over="ignore", invalid="ignore"):  # overflowed: not finite, refused
        for k, p in enumerate(P):
            G[k] -= p
            for i, term in enumerate(terms):
                weighted = p @ term
                for j, other in enumerate(terms):
                    G[i + j + k] += np.swapaxes(other, -1, -2) @ weighted
    G[0] += (sigma * size)[:, None, None] * eye
    ok &= np.all([np.isfinite(g).all(axis=(-2, -1)) for g in G], axis=0)
    G = [np.where(ok[:, None, None], g, -eye if k == 0 else 0.0) for k, g in enumerate(G)]
    values, vectors = np.linalg.eigh(-_symmetric(G[0]))  # -G(0) = U diag(values) U'
    ok &= values[:, 0] > 0
    index = np.flatnonzero(ok)
    if not index.size:
        return ok
    total = _whitened_sum([g[index] for g in G[1:]], vectors[index], values[index])
    rounding = 1e3 * _EPS * values[index, -1] / values[index, 0]  # of the whitening
    ok[index] = total < 1.0 - rounding
    return ok


def _whitened_sum(G: list[np.ndarray], basis: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``sum_k ||D^-1/2 U' G_k U D^-1/2||`` for ``U diag(D) U'`` (the first two terms in the
    spectral norm, the rest, orders of magnitude smaller, in Frobenius: an upper bound)."""
    whiten = np.swapaxes(basis, -1, -2) / np.sqrt(values)[:, :, None]
    total = np.zeros(len(values))
    for k, g in enumerate(G, start=1):
        white = whiten @ _symmetric(g) @ np.swapaxes(whiten, -1, -2)
        if k <= 2:
            total += np.abs(np.linalg.eigvalsh(white)).max(-1)
        else:
            total += np.linalg.norm(white, axis=(-2, -1))
    return total


def _symmetric(matrices: np.ndarray) -> np.ndarray:
    return (matrices + np.swapaxes(matrices, -1, -2)) / 2
