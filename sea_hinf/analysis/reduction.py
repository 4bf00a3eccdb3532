"""Controller order reduction by balanced truncation, and what each order costs.

The full-order H-infinity controller has the generalized plant's order (7 for the paper's
problem). A lower order is cheaper to run and to audit; balanced truncation removes the
states that are both hard to reach from the measurements and weakly visible in the motor
force, with the classical bound ``||K - K_r||_inf <= 2 * (sum of the discarded Hankel
singular values)`` on the stable part.

Unstable controller poles have no Hankel singular values (their Gramians do not exist), so
the controller is split additively into its stable and antistable parts
(``K = K_s + K_u``, by an ordered Schur form and a Sylvester equation); only ``K_s`` is
truncated and ``K_u`` is kept whole. An order below the number of unstable poles is
therefore not reachable and is refused. Every reduced controller is then checked where it
matters, in closed loop: stability, the verified H-infinity norm of the generalized loop,
and the step tracking.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from sea_hinf.analysis.timing import fastest_pole
from sea_hinf.lti import Lti, lower_lft
from sea_hinf.plant import GeneralizedPlant
from sea_hinf.simulate import StepMetrics
from sea_hinf.synthesis import hinf_norm

METHOD = (
    "square-root balanced truncation of the controller's stable part (unstable part kept), "
    "each reduced controller verified in closed loop (AB13DD norm, step simulation)"
)


@dataclass(frozen=True)
class ReducedOrder:
    """One reduced controller and its closed-loop cost.

    Attributes
    ----------
    order
        Number of controller states.
    controller
        The reduced controller ``u = K_r y``.
    stable
        True when the generalized closed loop with ``K_r`` is stable.
    norm
        Its verified H-infinity norm (None when unstable: the norm is infinite).
    norm_ratio
        ``norm`` divided by the full-order controller's norm.
    noise_free_norm
        Norm of the channel F_ext -> z alone (None when unstable): where a reduction
        costs little here, its cost is in the sensor-noise channels.
    fastest_pole
        Largest pole magnitude of ``K_r``, rad/s: sets the loop rate it needs.
    error_bound
        ``2 * sum`` of the discarded Hankel singular values: bound on ``||K - K_r||_inf``.
    metrics
        Step metrics of the physical loop with ``K_r`` (None when unstable).
    """

    order: int
    controller: Lti
    stable: bool
    norm: float | None
    norm_ratio: float | None
    noise_free_norm: float | None
    fastest_pole: float
    error_bound: float
    metrics: StepMetrics | None


@dataclass(frozen=True)
class ReductionResult:
    """All orders tried and the one selected.

    Attributes
    ----------
    hankel_singular_values
        Of the controller's stable part, largest first.
    unstable_poles
        Number of controller poles kept whole (not truncatable).
    orders
        One :class:`ReducedOrder` per order, ascending, the full order last.
    selected
        The chosen order: ``reduce_to``, or the smallest whose verified norm is within
        ``tolerance`` times the full-order norm (the full order if none is).
    tolerance
        The norm ratio asked for (None when an order was given).
    method
        How the reduction was done.
    """

    hankel_singular_values: tuple[float, ...]
    unstable_poles: int
    orders: tuple[ReducedOrder, ...]
    selected: ReducedOrder
    tolerance: float | None
    method: str


def split_stable(controller: Lti) -> tuple[Lti, Lti]:
    """Return ``(K_s, K_u)`` with ``K = K_s + K_u``, ``K_s`` stable, ``K_u`` the rest.

    ``D`` goes with the stable part. Poles with a zero real part count as unstable.
    """
    A = controller.A
    T, U, n_stable = linalg.schur(A, output="real", sort="lhp")
    n = A.shape[0]
    T11, T12, T22 = T[:n_stable, :n_stable], T[:n_stable, n_stable:], T[n_stable:, n_stable:]
    # [I X; 0 I] block-diagonalizes T when T11 X - X T22 = -T12 (spectra are disjoint).
    X = linalg.solve_sylvester(T11, -T22, -T12) if 0 < n_stable < n else np.zeros_like(T12)
    B = U.T @ controller.B
    C = controller.C @ U
    B1 = B[:n_stable] - X @ B[n_stable:]
    C2 = C[:, n_stable:] + C[:, :n_stable] @ X
    stable = Lti(T11, B1, C[:, :n_stable], controller.D, controller.inputs, controller.outputs)
    rest = Lti(
        T22, B[n_stable:], C2, np.zeros_like(controller.D), controller.inputs, controller.outputs
    )
    return stable, rest


def hankel_singular_values(stable: Lti) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (sigma, Lc, Lo): Hankel singular values and Gramian factors of a stable system."""
    P = linalg.solve_continuous_lyapunov(stable.A, -stable.B @ stable.B.T)
    Q = linalg.solve_continuous_lyapunov(stable.A.T, -stable.C.T @ stable.C)
    Lc, Lo = _psd_factor(P), _psd_factor(Q)
    sigma = linalg.svdvals(Lo.T @ Lc)
    return sigma, Lc, Lo


def reduce_controller(controller: Lti, order: int) -> Lti:
    """Return the controller reduced to ``order`` states by balanced truncation.

    ``order`` at or above the controller's order returns it unchanged (nothing is removed).

    Raises
    ------
    ValueError
        ``order`` is below the number of unstable controller poles, or below 1.
    """
    if order >= controller.order:
        return controller
    stable, rest = split_stable(controller)
    if order < max(rest.order, 1):
        raise ValueError(
            f"cannot reduce to order {order}: the controller has {rest.order} unstable "
            "poles, which balanced truncation keeps, and at least one state is kept"
        )
    keep = order - rest.order
    _, Lc, Lo = hankel_singular_values(stable)
    U, s, Vt = linalg.svd(Lo.T @ Lc)
    scale = 1.0 / np.sqrt(s[:keep])
    T = Lc @ Vt[:keep].T * scale  # reduced states -> original stable states
    Ti = (U[:, :keep] * scale).T @ Lo.T
    Ar = linalg.block_diag(Ti @ stable.A @ T, rest.A)
    Br = np.vstack([Ti @ stable.B, rest.B])
    Cr = np.hstack([stable.C @ T, rest.C])
    states = tuple(f"xk{i}" for i in range(order))
    return Lti(Ar, Br, Cr, controller.D.copy(), controller.inputs, controller.outputs, states)


def assess_reduction(
    plant: GeneralizedPlant,
    controller: Lti,
    evaluate: Callable[[Lti], StepMetrics],
    order: int | None = None,
    tolerance: float | None = None,
) -> ReductionResult:
    """Reduce ``controller`` to every reachable order and verify each in closed loop.

    Parameters
    ----------
    plant
        The generalized plant the controller was designed for (its norm is the cost).
    controller
        The full-order controller.
    evaluate
        Step metrics of the physical loop with a given controller
        (:func:`sea_hinf.pipeline.evaluate_controller`'s, passed in to keep layers apart).
    order
        Select this order (raise it if the report shows a too costly reduction).
    tolerance
        Or select the smallest order whose norm is at most ``tolerance`` times the
        full-order norm (e.g. 1.05 for 5 %).
    """
    stable, rest = split_stable(controller)
    sigma = hankel_singular_values(stable)[0] if stable.order else np.array([])
    full_norm = _closed_loop_norms(plant, controller)[0]
    rows = []
    for r in range(max(rest.order, 1), controller.order + 1):
        reduced = reduce_controller(controller, r)
        norm, noise_free = _closed_loop_norms(plant, reduced)
        rows.append(
            ReducedOrder(
                order=r,
                controller=reduced,
                stable=norm is not None,
                norm=norm,
                norm_ratio=None if norm is None or full_norm is None else norm / full_norm,
                noise_free_norm=noise_free,
                fastest_pole=fastest_pole(reduced.poles()),
                error_bound=float(2 * np.sum(sigma[r - rest.order :])),
                metrics=evaluate(reduced) if norm is not None else None,
            )
        )
    if order is not None:
        if order < rows[0].order:
            reduce_controller(controller, order)  # raises with the reason
        selected = rows[min(order, controller.order) - rows[0].order]
    else:
        ratio = np.inf if tolerance is None else tolerance
        selected = next(
            (row for row in rows if row.norm_ratio is not None and row.norm_ratio <= ratio),
            rows[-1],
        )
    return ReductionResult(
        hankel_singular_values=tuple(float(s) for s in sigma),
        unstable_poles=rest.order,
        orders=tuple(rows),
        selected=selected,
        tolerance=tolerance if order is None else None,
        method=METHOD,
    )


def _closed_loop_norms(
    plant: GeneralizedPlant, controller: Lti
) -> tuple[float | None, float | None]:
    """Return the verified norms (all inputs, F_ext only), None for an unstable loop."""
    loop = lower_lft(plant.system, controller, plant.n_control, plant.n_measurements)
    if not loop.is_stable():
        return None, None
    return hinf_norm(loop), hinf_norm(loop.select(inputs=[loop.inputs[0]]))


def _psd_factor(gramian: np.ndarray) -> np.ndarray:
    """Return L with ``L L^T = gramian`` for a symmetric positive semidefinite matrix."""
    values, vectors = linalg.eigh((gramian + gramian.T) / 2)
    return vectors * np.sqrt(np.clip(values, 0.0, None))
