"""Controller order reduction by balanced truncation, and what each order costs.

The full-order H-infinity controller has the generalized plant's order (7 for the paper's
problem). A lower order is cheaper to run and to audit; balanced truncation removes the
states that are both hard to reach from the measurements and weakly visible in the motor
force, with the classical bound ``||K - K_r||_inf <= 2 * (sum of the discarded Hankel
singular values)`` on the stable part.

Unstable controller poles have no Hankel singular values (their Gramians do not exist), so
the controller is split additively into its stable and antistable parts; only the stable
part is truncated and the antistable part is kept whole. An order below the number of
unstable poles is therefore not reachable and is refused. All of this is SLICOT's AB09MD
(square-root balance and truncate of the alpha-stable part, after an equilibrating
diagonal scaling): the Gramians are never formed, only their Cholesky factors, so the small
Hankel singular values keep their relative accuracy even when the controller's states have
wildly different scales (theta in metres beside gains of 1e7 N/m). Every reduced controller
is then checked where it matters, in closed loop: stability of the generalized loop and of
the physical loop (SEA and controller alone), the verified H-infinity norm of the
generalized loop, and the step tracking.

A discrete controller (``design: sampled``) is reduced the same way in discrete time
(AB09MD with ``DICO = 'D'``: the stable part is inside the unit circle) and each order is
verified in the loop that runs: the sampled generalized plant's norm on the unit circle,
and the continuous SEA with hold, sampler and computation delay (spectral radius, the step
between the samples).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import slycot

from sea_hinf.analysis.sampled_loop import evaluate_sampled
from sea_hinf.analysis.timing import fastest_pole
from sea_hinf.errors import DeploymentError
from sea_hinf.loop import close_physical_loop, evaluate_controller
from sea_hinf.lti import Lti
from sea_hinf.plant import GeneralizedPlant
from sea_hinf.sampled_plant import SampledLti, as_sampled
from sea_hinf.simulate import StepMetrics
from sea_hinf.spec import Spec
from sea_hinf.synthesis import hinf_norm

METHOD = (
    "square-root balanced truncation of the controller's stable part (SLICOT AB09MD, "
    "unstable part kept), each reduced controller verified in closed loop (generalized and "
    "physical loop stability, AB13DD norm, step simulation)"
)
SAMPLED_METHOD = (
    "square-root balanced truncation in discrete time of the controller's part inside the "
    "unit circle (SLICOT AB09MD, DICO = 'D', the rest kept), each reduced controller "
    "verified in the loop that runs (sampled generalized loop's spectral radius and AB13DD "
    "norm on the unit circle, the SEA with hold, sampler and computation delay, the step "
    "between the samples)"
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
        True when both closed loops with ``K_r`` are stable: the generalized loop (whose
        norm is the cost) and the physical loop, the SEA with ``K_r`` alone.
    norm
        Its verified H-infinity norm (None when unstable: the norm is infinite).
    norm_ratio
        ``norm`` divided by the full-order controller's norm.
    noise_free_norm
        Norm of the channel F_ext -> z alone (None when unstable): where a reduction
        costs little here, its cost is in the sensor-noise channels.
    fastest_pole
        Largest pole magnitude of ``K_r``, rad/s: sets the loop rate it needs (of a discrete
        controller, ``|log z| / T``, the continuous pole it stands for).
    error_bound
        ``2 * sum`` of the discarded Hankel singular values: bound on ``||K - K_r||_inf``.
    metrics
        Step metrics of the physical loop with ``K_r`` (None when unstable).
    growth_rate
        Largest real part of the closed-loop poles, 1/s (of both loops; discrete: the log of
        the spectral radius over the sample time): at or above 0 the loop is unstable, and
        this is how fast it diverges.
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
    growth_rate: float = -np.inf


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
        One :class:`ReducedOrder` per order, ascending, the full order last (orders above
        a minimal realization of the stable part are not listed: they remove nothing).
    selected
        The chosen order: ``reduce_to``, or the smallest *stable* order whose verified norm
        is within ``tolerance`` times the full-order norm (the full order if none is).
        ``selected.stable`` is the verdict on the controller that is deployed.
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


def hankel_singular_values(controller: Lti) -> np.ndarray:
    """Return the Hankel singular values of the controller's stable part, largest first.

    Square-root method (Cholesky factors of the Gramians by Hammarling's method, then an
    SVD of their product), SLICOT AB09MD; see :func:`reduce_controller` for references.
    """
    return _balance_truncate(controller, None)[1]


def reduce_controller(controller: Lti, order: int) -> Lti:
    """Return the controller reduced to ``order`` states by balanced truncation.

    ``order`` at or above the controller's order returns it unchanged (nothing is removed);
    an order above a minimal realization of the stable part returns that realization (the
    states it drops have zero Hankel singular values).

    Square-root balance and truncate of the stable part, antistable part kept, with a
    preliminary equilibrating scaling: SLICOT AB09MD (JOB = 'B', EQUIL = 'S'). Methods:
    B. C. Moore, "Principal component analysis in linear systems: controllability,
    observability, and model reduction", IEEE Trans. Automatic Control 26(1), 17-32, 1981;
    M. S. Tombs and I. Postlethwaite, "Truncated balanced realization of a stable
    non-minimal state-space system", Int. J. Control 46(4), 1319-1330, 1987 (the
    square-root method); S. J. Hammarling, "Numerical solution of the stable, non-negative
    definite Lyapunov equation", IMA J. Numerical Analysis 2(3), 303-323, 1982 (the
    Gramians' Cholesky factors).

    Raises
    ------
    ValueError
        ``order`` is below the number of unstable controller poles, or below 1.
    """
    if order >= controller.order:
        return controller
    minimal, sigma = _balance_truncate(controller, None)
    unstable = controller.order - len(sigma)
    if order < max(unstable, 1):
        raise ValueError(
            f"cannot reduce to order {order}: the controller has {unstable} unstable "
            "poles, which balanced truncation keeps, and at least one state is kept"
        )
    return minimal if order >= minimal.order else _balance_truncate(controller, order)[0]


def assess_reduction(
    spec: Spec,
    plant: GeneralizedPlant,
    controller: Lti,
    order: int | None = None,
    tolerance: float | None = None,
    delay: int = 0,
) -> ReductionResult:
    """Reduce ``controller`` to every reachable order and verify each in closed loop.

    Parameters
    ----------
    spec
        The design's spec: the physical loop and the step each order is evaluated with.
    plant
        The generalized plant the controller was designed for (its norm is the cost).
    controller
        The full-order controller.
    order
        Select this order (raise it if the report shows a too costly reduction).
    tolerance
        Or select the smallest stable order whose norm is at most ``tolerance`` times the
        full-order norm (e.g. 1.05 for 5 %).
    delay
        Samples of computation delay of a discrete controller's loop (``plant`` is then the
        sampled generalized plant, :func:`sea_hinf.sampled_plant.build_sampled_plant`).

    Raises
    ------
    DeploymentError
        ``order`` is below the controller's unstable poles (balanced truncation keeps them).
    """
    minimal, sigma = _balance_truncate(controller, None)
    unstable = controller.order - len(sigma)
    full_norm = _closed_loop_norms(_generalized(plant, controller))[0]
    orders = sorted({*range(max(unstable, 1), minimal.order + 1), controller.order})
    rows = [
        _assess_order(spec, plant, controller, r, sigma[r - unstable :], full_norm, delay)
        for r in orders
    ]
    if order is not None:
        if order < rows[0].order:
            raise DeploymentError(
                f"the controller cannot be reduced to order {order}: it has {unstable} "
                "unstable poles, which balanced truncation keeps (and at least one state "
                f"is kept), so its smallest order is {rows[0].order}",
                f"set implementation.reduce_to to {rows[0].order} or more, or use "
                "implementation.reduction_tolerance (it only selects reachable orders)",
            )
        selected = [row for row in rows if row.order <= order][-1]
    else:
        ratio = np.inf if tolerance is None else tolerance
        selected = next(
            (row for row in rows if row.norm_ratio is not None and row.norm_ratio <= ratio),
            rows[-1],
        )
    return ReductionResult(
        hankel_singular_values=tuple(float(s) for s in sigma),
        unstable_poles=unstable,
        orders=tuple(rows),
        selected=selected,
        tolerance=tolerance if order is None else None,
        method=SAMPLED_METHOD if isinstance(controller, SampledLti) else METHOD,
    )


def check_reduction(result: ReductionResult) -> None:
    """Raise :class:`DeploymentError` when the selected (deployed) order fails its loop."""
    reason = deployment_failure(result)
    if reason:
        raise DeploymentError(
            reason,
            "pick a stable order with implementation.reduce_to, or use "
            "implementation.reduction_tolerance (it only selects stable orders)",
        )


def deployment_failure(result: ReductionResult) -> str | None:
    """Return why the selected (deployed) reduced controller fails, or None if it is fine."""
    selected = result.selected
    if selected.stable:
        return None
    stable = [str(row.order) for row in result.orders if row.stable]
    return (
        f"the controller reduced to order {selected.order} destabilizes the closed loop "
        f"(pole with real part {selected.growth_rate:+.4g} 1/s); stable orders: "
        f"{', '.join(stable) if stable else 'none'}"
    )


def _assess_order(
    spec: Spec,
    plant: GeneralizedPlant,
    controller: Lti,
    order: int,
    discarded: np.ndarray,
    full_norm: float | None,
    delay: int,
) -> ReducedOrder:
    reduced = reduce_controller(controller, order)
    generalized, (physical, step) = _generalized(plant, reduced), _physical(spec, reduced, delay)
    loops = (generalized, physical)
    growth = max(loop.growth_rate() for loop in loops)
    stable = all(loop.is_stable() for loop in loops)
    norm, noise_free = _closed_loop_norms(generalized) if stable else (None, None)
    return ReducedOrder(
        order=order,
        controller=reduced,
        stable=stable,
        norm=norm,
        norm_ratio=None if norm is None or full_norm is None else norm / full_norm,
        noise_free_norm=noise_free,
        fastest_pole=fastest_pole(_continuous_poles(reduced)),
        error_bound=float(2 * np.sum(discarded)),
        metrics=step() if stable else None,
        growth_rate=growth,
    )


def _generalized(plant: GeneralizedPlant, controller: Lti) -> Lti:
    """The generalized loop, discrete when the controller is (the plant is then sampled)."""
    loop = plant.close(controller)
    return as_sampled(loop, controller.sample_time) if isinstance(controller, SampledLti) else loop


def _physical(spec: Spec, controller: Lti, delay: int) -> tuple[Lti, Callable[[], StepMetrics]]:
    """The SEA with the controller, and its step on demand (sampled, with the delay, when
    the controller is discrete: that loop and its step come together)."""
    if isinstance(controller, SampledLti):
        evaluation = evaluate_sampled(spec, controller, delay)
        return evaluation.loop, lambda: evaluation.metrics
    return close_physical_loop(spec, controller), lambda: evaluate_controller(
        spec, controller).metrics  # fmt: skip


def _continuous_poles(controller: Lti) -> np.ndarray:
    """The controller's poles, rad/s (a discrete controller's as ``log z / T``)."""
    poles = controller.poles()
    if isinstance(controller, SampledLti) and len(poles):
        return np.log(poles.astype(complex) + 1e-300) / controller.sample_time
    return poles


def _balance_truncate(controller: Lti, order: int | None) -> tuple[Lti, np.ndarray]:
    """Return (K_r, sigma): AB09MD's reduction to ``order`` (None: minimal) and the HSVs.

    ``equil="S"`` scales the states first (SLICOT TB01ID): without it the small Hankel
    singular values of a badly scaled realization lost all accuracy in measurements.
    """
    n, m, p = controller.order, controller.B.shape[1], controller.C.shape[0]
    if n == 0:
        return controller, np.array([])
    discrete = isinstance(controller, SampledLti)
    nr, Ar, Br, Cr, ns, hsv = slycot.ab09md(
        "D" if discrete else "C",
        "B",
        "S",
        n,
        m,
        p,
        controller.A.copy(),
        controller.B.copy(),
        controller.C.copy(),
        alpha=1.0 if discrete else 0.0,  # the stability boundary: the unit circle, the axis
        nr=order,
    )
    states = tuple(f"xk{i}" for i in range(nr))
    reduced = Lti(Ar, Br, Cr, controller.D.copy(), controller.inputs, controller.outputs, states)
    return (as_sampled(reduced, controller.sample_time) if discrete else reduced), hsv[:ns]


def _closed_loop_norms(loop: Lti) -> tuple[float | None, float | None]:
    """Return the verified norms (all inputs, F_ext only), None for an unstable loop."""
    if not loop.is_stable():
        return None, None
    T = loop.sample_time if isinstance(loop, SampledLti) else None
    return hinf_norm(loop, T), hinf_norm(loop.select(inputs=[loop.inputs[0]]), T)
