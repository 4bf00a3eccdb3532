"""Online redesign: one new member of a sampled schedule in about a millisecond.

The paper leaves changing the impedance at run time open because it "requires solving the
optimization problem in real time". On a :class:`~sea_hinf.sampled_schedule.SampledSchedule`
a new target needs no Riccati solve and no new states: only new coefficients of Q on the
shared basis, and any coefficients give a member of the same cascade, so the new member
inherits the switching guarantee by construction (its stability needs no check). What costs
is the fit; :func:`prepare_redesign` moves everything that does not depend on the target out
of it:

- the terms ``T_zv Q_i T_ew`` on the unit-circle grid: the target enters the sampled
  weighted channels only through ``P_des`` and the error weight's gain ``g`` (the default
  ``W_e = dc_gain_factor k_des / (s / cutoff + 1)``), so the terms of a new target are the
  base terms with the error row scaled by ``g / g_0`` (measured: equal to 5e-16);
- their whitening and per-frequency Gram matrices;
- each member's minimax frequency weights.

A redesign (:func:`redesign_member`) then samples the new target's own path
``-W_e P_des W_ext`` (three states), forms the offset, and minimizes the grid peak by
Lawson's iteratively reweighted least squares (C. L. Lawson, "Contributions to the theory
of linear least maximum approximation", PhD thesis, UCLA, 1961; for complex minimax fits,
J. R. Rice and K. H. Usow, "The Lawson algorithm and extensions", Mathematics of
Computation 22(101), 118-127, 1968), started half from the nearest member's weights and
half uniform (a weight Lawson has driven to zero never recovers). Measured on the paper's
actuator at 10 kHz (members 300/2400/4500 N/m; new members at 700, 3130, 4000 N/m): 10
iterations gave verified norms 1.085, 1.0007 and 1.003 times each value's own SB10DD
optimum (the cone program: 1.074, 0.998, 0.999) in about 2 to 10 ms (the cone program:
0.3 to 0.6 s). Weights other than a gain times a fixed shape fall back to the cone program
(:func:`sea_hinf.sampled_schedule.fit_sampled_member`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from sea_hinf.analysis.sweep import swept_spec
from sea_hinf.lti import connect, static_gain
from sea_hinf.plant import (
    EXTERNAL_INPUT,
    PERFORMANCE,
    build_desired,
    build_error_weight,
    build_external_weight,
    desired_name,
)
from sea_hinf.sampled_plant import build_sampled_plant, sample_system
from sea_hinf.sampled_schedule import (
    SampledSchedule,
    fit_sampled_member,
    respond_sampled,
    unit_circle_grid,
)
from sea_hinf.schedule import build_output_map
from sea_hinf.spec import Spec
from sea_hinf.youla import build_affine_maps

REDESIGN_ITERATIONS = 10
"""Lawson iterations of an online redesign (0.2 to 1 ms each on 200 frequencies): 10 came
within 1 % of the cone program's verified norm at 700, 3130 and 4000 N/m; more get closer."""
PREPARE_ITERATIONS = 300
"""Lawson iterations that find each grid member's minimax weights once, in preparation."""
WHITENING_CUTOFF = 1e-9
"""Singular values of the stacked terms below this share of the largest are dropped: the
basis' responses are nearly collinear (as in :func:`sea_hinf.passive_design.solve_cones`)."""


@dataclass(frozen=True)
class Redesigner:
    """What every redesign on one schedule reuses (:func:`prepare_redesign`).

    Attributes
    ----------
    schedule
        The sampled schedule the new members join.
    gain
        The base spec's error-weight gain ``g_0`` (the numerator's leading coefficient).
    closed
        The base offset without the target's own path, (n_w, 2 p m) real: the central loop.
    error_rows
        Which of the stacked rows belong to the error output (scaled by ``g / g_0``).
    whitened
        The stacked terms in whitened coordinates (n_w, rows, n_p).
    to_coefficients
        ``q = to_coefficients @ p``.
    grams
        Per frequency the Gram matrices of the error rows and of the other rows.
    weights
        Per member, its minimax frequency weights (n_members, n_w).
    """

    schedule: SampledSchedule
    gain: float
    closed: np.ndarray
    error_rows: np.ndarray
    whitened: np.ndarray
    to_coefficients: np.ndarray
    grams: tuple[np.ndarray, np.ndarray]
    weights: np.ndarray


def prepare_redesign(schedule: SampledSchedule) -> Redesigner:
    """Return the target-independent part of every redesign on ``schedule`` (once, ~0.5 s)."""
    spec, h, delay = schedule.spec, schedule.sample_time, schedule.delay
    plant = build_sampled_plant(spec, 1.0 / h, delay)
    maps = build_affine_maps(plant.system, schedule.observer, schedule.basis)
    omega = unit_circle_grid(h)
    z, w = list(plant.performance), list(plant.exogenous)
    left = respond_sampled(maps.to_outputs.select(outputs=z), omega, h)
    right = respond_sampled(maps.innovation.select(inputs=w), omega, h)
    terms = np.stack([left @ respond_sampled(q, omega, h) @ right for q in schedule.basis])
    offset = respond_sampled(maps.offset.select(z, w), omega, h)
    offset[:, 0, 0] -= own_path(spec, omega, h)  # the central loop alone
    scale = 1.0 / np.maximum(np.max(np.abs(terms), axis=(1, 2, 3)), 1e-300)
    stacked = _stack(terms.transpose(1, 2, 3, 0)) * scale  # (n_w, rows, n_q), unit terms
    _, sigma, vt = np.linalg.svd(stacked.reshape(-1, stacked.shape[2]), full_matrices=False)
    keep = sigma > WHITENING_CUTOFF * sigma[0]
    to_coefficients = scale[:, None] * (vt[keep].T / sigma[keep])
    whitened = stacked @ (vt[keep].T / sigma[keep])
    p, m = terms.shape[2], terms.shape[3]
    error_rows = np.zeros(2 * p * m, dtype=bool)
    error_rows[[i for part in (0, p * m) for i in range(part, part + m)]] = True
    grams = (
        np.einsum("wrn,wrk->wnk", whitened[:, error_rows], whitened[:, error_rows]),
        np.einsum("wrn,wrk->wnk", whitened[:, ~error_rows], whitened[:, ~error_rows]),
    )
    redesigner = Redesigner(schedule, error_gain(spec), _stack(offset), error_rows, whitened,
                            to_coefficients, grams, np.zeros((0, len(omega))))  # fmt: skip
    start = np.full(len(omega), 1.0 / len(omega))
    weights = np.array([
        _lawson(redesigner, swept(schedule, m.value), start, PREPARE_ITERATIONS)[1]
        for m in schedule.members
    ])  # fmt: skip
    return replace(redesigner, weights=weights)


def redesign_member(
    redesigner: Redesigner, value: float, iterations: int = REDESIGN_ITERATIONS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(C, D, coefficients)`` of a new member at target ``value``, fast.

    The new member shares the schedule's ``A`` and ``B``: switching to it keeps the
    guarantee whatever its coefficients, so nothing is verified here. Its matching is
    not checked either: call :func:`sea_hinf.sampled_schedule.verify_sampled` (about
    50 ms) when it matters, or raise ``iterations`` for a closer fit.
    """
    schedule = redesigner.schedule
    spec = swept(schedule, value)
    if redesigner.gain == 0.0 or not _gain_only(schedule.spec, spec):
        h, delay = schedule.sample_time, schedule.delay
        q = fit_sampled_member(spec, schedule.observer, schedule.basis, h, delay)
    else:
        nearest = int(np.argmin(np.abs(schedule.values - value)))
        start = 0.5 * redesigner.weights[nearest] + 0.5 / redesigner.weights.shape[1]
        p, _ = _lawson(redesigner, spec, start, iterations)
        q = redesigner.to_coefficients @ p
    C, D = build_output_map(schedule.observer, schedule.basis, q)
    return C, D, q


def swept(schedule: SampledSchedule, value: float) -> Spec:
    """Return the schedule's spec with its swept target field at ``value``."""
    return swept_spec(schedule.spec, ((schedule.parameter, float(value)),))


def error_gain(spec: Spec) -> float:
    """Return the error weight's leading numerator coefficient (its gain for a fixed shape)."""
    num, _ = spec.weights.error.transfer_function(spec.target.error_scale()).coefficients()
    return float(num[np.flatnonzero(num)[0]]) if np.any(num) else 0.0


def own_path(spec: Spec, omega: np.ndarray, sample_time: float) -> np.ndarray:
    """Return the target's own path ``F_ext -> z_error`` sampled, ``W_e (-P_des) W_ext``."""
    desired = desired_name(spec.target.matched_signal)
    path = connect(
        [build_external_weight(spec), build_desired(spec), build_error_weight(spec),
         static_gain([[-1.0]], (desired,), ("e",))],
        (EXTERNAL_INPUT,), (PERFORMANCE[0],),
    )  # fmt: skip
    return respond_sampled(sample_system(path, sample_time), omega, sample_time)[:, 0, 0]


def _gain_only(base: Spec, spec: Spec) -> bool:
    """True when ``spec``'s weights are ``base``'s with only the error weight's gain changed."""
    (n0, d0), (n1, d1) = (
        s.weights.error.transfer_function(s.target.error_scale()).coefficients()
        for s in (base, spec)
    )
    same_shape = np.allclose(d0, d1) and np.allclose(n0 * error_gain(spec), n1 * error_gain(base))
    return same_shape and base.target.matched_signal == spec.target.matched_signal


def _lawson(
    redesigner: Redesigner, spec: Spec, weights: np.ndarray, iterations: int
) -> tuple[np.ndarray, np.ndarray]:
    """Return whitened coefficients and weights after ``iterations`` Lawson steps for ``spec``."""
    h = redesigner.schedule.sample_time
    ratio = error_gain(spec) / redesigner.gain
    offset = redesigner.closed.copy()
    offset[:, redesigner.error_rows] *= ratio
    path = own_path(spec, unit_circle_grid(h), h)
    error = np.flatnonzero(redesigner.error_rows)
    offset[:, error[0]] += path.real  # z_error / F_ext: real part, then imaginary
    offset[:, error[len(error) // 2]] += path.imag
    rows = np.where(redesigner.error_rows, ratio, 1.0)  # the error rows' gain, per row
    terms, gram = redesigner.whitened, ratio**2 * redesigner.grams[0] + redesigner.grams[1]
    right = np.einsum("wrn,wr->wn", terms, offset * rows)
    p = np.zeros(terms.shape[2])
    for _ in range(iterations):
        p = -np.linalg.solve(np.tensordot(weights, gram, 1), weights @ right)
        residual = np.linalg.norm(offset + (terms @ p) * rows, axis=1)
        weights = weights * residual
        weights = weights / np.sum(weights)
    return p, weights


def _stack(response: np.ndarray) -> np.ndarray:
    """Return complex ``(n_w, p, m, ...)`` as real ``(n_w, 2 p m, ...)``: real, then imaginary."""
    flat = response.reshape(response.shape[0], -1, *response.shape[3:])
    return np.concatenate([flat.real, flat.imag], axis=1)
