"""The step response after the run: its settling proven, its tracking error followed.

A run is finite; a loop's slowest mode need not be. :func:`tail_settles` proves from the
modes that the response stays in the settling band after the run (the settling time of
:mod:`sea_hinf.simulate`); :func:`error_after_run` follows the tracking error past the run,
so that a mode slower than the run cannot hide a large error (a ``passive: environment``
design read 0.97 % over 0.3 s and rendered 1912 N/m for a 3000 N/m target, 57 %).
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

from sea_hinf.lti import Lti

TAIL_POINTS = 200_000
"""Cap on the points of the modal tail check beyond the run; past it settling is not proven."""
TAIL_HORIZON = 30.0
"""Time constants of the slowest mode the error is followed for after the run (a cluster
of poles near the slowest one, as a Youla basis has, decays like ``t^k exp(-t / tau)``)."""
TAIL_STEPS = 32
"""Steps of each length in that follow-up (the length then doubles)."""
TAIL_MARGIN = 1e-3
"""Share of the settling band reserved for what the tail grid can miss between its points."""


def error_after_run(
    loop: Lti,
    model: Lti,
    ends: tuple[np.ndarray, np.ndarray],
    amplitude: float,
    sample_time: float,
    matched: str,
    final_error: float,
) -> tuple[float, float]:
    """``(max |y - y_des| after the run, slowest time constant)``, units of y and s.

    The loop and the model run on from their states at the end of the run (``ends``), as
    one system, under the step of ``amplitude``: the error's
    deviation from its final value ``c (x - x_inf)`` on steps that double every
    ``TAIL_STEPS`` steps (from the run's own sample step; each length's transition is its
    own matrix exponential), until ``TAIL_HORIZON`` time
    constants of the slowest mode have passed. Sampled, not bounded between points: the
    steps are short against the modes that are still there when they are taken.
    """
    A = linalg.block_diag(loop.A, model.A)
    b = np.concatenate([loop.B[:, 0], model.B[:, 0]]) * amplitude
    c = np.concatenate([loop.C[loop.outputs.index(matched)], -model.C[0]])
    x = np.concatenate(ends) + np.linalg.solve(A, b)
    slowest = 1.0 / float(np.min(-np.linalg.eigvals(A).real))
    horizon = TAIL_HORIZON * slowest
    largest = max(abs(final_error), abs(final_error + c @ x))  # the limit is approached too
    elapsed, step = 0.0, sample_time
    with np.errstate(over="ignore", invalid="ignore"):
        while elapsed < horizon and np.isfinite(largest):
            # each step length's transition afresh: squaring the last one overflowed on a
            # loop with modes 1e7 times apart (gear_ratio 1e-6)
            phi = linalg.expm(A * step)
            for _ in range(TAIL_STEPS):
                x = phi @ x
                value = abs(final_error + c @ x)
                if not value <= largest:  # larger, or NaN after an overflow
                    largest = value
            elapsed += TAIL_STEPS * step
            step *= 2.0
    # a transient that overflows double precision (a nearly defective loop) is no bound: inf
    return float(largest) if np.isfinite(largest) else np.inf, slowest


def tail_settles(
    A: np.ndarray, b: np.ndarray, c: np.ndarray, x_end: np.ndarray, tolerance: float
) -> bool:
    """True when ``|c (x(t) - x_inf)| <= tolerance`` is proven for every t after the run.

    From the state at the end, ``e(tau) = sum_i r_i exp(lambda_i tau)`` with modal residues
    ``r_i = (c v_i)(w_i^T z)``. ``sum |r_i| exp(Re lambda_i tau)`` bounds ``|e|`` from ``tau``
    on; until it falls below the band, ``e`` is checked on a grid fine enough that the rest
    of ``|e|`` between grid points (``h^2/8 sum |r_i||lambda_i|^2`` for the modes kept, all of
    ``|r_i|`` for the fastest modes left out) stays within ``TAIL_MARGIN`` of the band.
    """
    z = x_end + np.linalg.solve(A, b)
    lam, V = np.linalg.eig(A)
    residues = (c @ V) * np.linalg.solve(V, z)
    size = np.abs(residues)
    rounding = 1e-13 * np.linalg.cond(V) * np.linalg.norm(c) * np.linalg.norm(z)
    budget = tolerance - rounding
    if size.sum() <= budget:
        return True
    if budget <= 0:
        return False
    horizon = 1.0 / np.min(-lam.real)
    while np.sum(size * np.exp(lam.real * horizon)) > budget:
        horizon *= 2.0
    order = np.argsort(np.abs(lam))[::-1]  # fastest first: leave out a prefix of them
    left_out = np.concatenate([[0.0], np.cumsum(size[order])])
    kept = np.concatenate([np.cumsum((size * np.abs(lam) ** 2)[order][::-1])[::-1], [0.0]])
    room = TAIL_MARGIN * budget - left_out
    ok = room > 0
    h = np.max(np.sqrt(8.0 * room[ok] / np.maximum(kept[ok], 1e-300)))
    h = max(h, horizon / TAIL_POINTS)
    margin = np.min(left_out + h**2 / 8.0 * kept)
    for start in np.arange(0.0, horizon, 10_000 * h):
        tau = start + h * np.arange(10_000)
        e = (np.exp(np.outer(tau, lam)) @ residues).real
        if np.max(np.abs(e)) + margin > budget:
            return False
    return True
