"""Gain-scheduled impedance: one controller realization for a family of targets, any switching.

Switching among independently designed stable loops can destabilize the loop. Here every
member is the observer controller of :mod:`sea_hinf.youla` closed by a Youla parameter
``Q = sum_i q_i Q_i`` on one fixed stable basis: the observer, the state feedback and the
basis' dynamics are shared, and a member is only its coefficients ``q``, i.e. the output map
of ``Q``. The observer is driven by the applied motor force ``u`` (an input of the common
realization), so in the common coordinates ``x_K = [x_hat, x_Q]``::

    x_K' = A x_K + B [y; u],    u = C_i x_K + D_i [y; u]    (D_i's u column is 0)

with ``A`` and ``B`` the same for every member and only ``C_i``, ``D_i`` its own. The loop
is then a cascade of fixed stable systems: the observer error (``A - L C2``, blind to ``u``),
Q's states driven by the innovations (``A_Q``), and the state-feedback loop (``A - B2 F``)
driven by both through member-dependent but bounded gains. A cascade of exponentially stable
systems with bounded switched couplings is exponentially stable for every switching
sequence, however fast (J. P. Hespanha and A. S. Morse, "Switching between stabilizing
controllers", Automatica 38(11), 1905-1917, 2002).

The basis holds first-order terms (:func:`sea_hinf.youla.build_basis`) and, as "anchors",
the Youla parameters of the independently designed H-infinity controllers at the grid
values (:func:`sea_hinf.youla.youla_parameter`), so that each member can reach its own
optimum; its coefficients minimize the weighted model-matching norm of Fig. 4 on a
frequency grid (a second-order cone program, solved by
:func:`sea_hinf.passive_design.solve_cones`), and every member is then verified exactly:
its closed loop stable, its norm by SLICOT AB13DD, against its own optimum.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from sea_hinf.analysis.sweep import swept_spec
from sea_hinf.errors import DesignError
from sea_hinf.loop import evaluate_controller
from sea_hinf.lti import Lti
from sea_hinf.passive_design import solve_cones
from sea_hinf.plant import CONTROL, build_generalized_plant
from sea_hinf.simulate import StepMetrics
from sea_hinf.spec import Spec
from sea_hinf.synthesis import hinf_norm, synthesize
from sea_hinf.youla import Observer, build_affine_maps, build_basis, build_observer, youla_parameter

SCHEDULE_POLES = tuple(np.geomspace(1.0, 2e4, 12))
"""First-order basis poles, rad/s: 12 per innovation over the loop's bandwidth. They let an
off-grid member (an online redesign) fit between the anchors; more cost controller states."""
REGULATOR_SPEEDUP = 30.0
"""The shared state feedback's bandwidth over the spring-motor resonance ``sqrt(k / m_m)``
(:func:`sea_hinf.youla.build_observer`). A switch excites the shared cascade, and its slowest
modes set how fast the switching transient dies. Measured on the paper's actuator (members
300, 1500, 3000 N/m, a 300 -> 4500 N/m ramp in 50 ms): at 1x the spring's resonance kept a
real part of -3.4 rad/s and the link was still 85 % off its target 0.15 s after the ramp; at
30x 0.2 % off, with peak force 6.2 N (ramp) and 7.4 N (random switching every sample); at
100x faster still, but random switching then peaked at 28 N, above the 22 N limit."""
SCHEDULE_GRID = (1e-1, 1e6, 200)
"""Frequency grid of the fit ``(low, high, points)``, rad/s, log-spaced; fewer points make
the online redesign faster and its verified norm less close to the grid's."""


@dataclass(frozen=True)
class FittedMember:
    """One target fitted on a shared realization: its output map and its verified norm.

    Attributes
    ----------
    value
        The swept target field's value (model units).
    coefficients
        ``q``: Q's coefficients on the shared basis.
    C, D
        ``u = C x_K + D [y; u]`` (D's last column, the ``u`` input, is 0); in the sampled
        schedule ``u[k] = C x[k] + D [y[k]; u[k]]``.
    norm
        Verified H-infinity norm of the generalized closed loop (Fig. 4) with this member
        (the discrete norm of the sampled loop in the sampled schedule).
    optimum
        The same norm of the member's own H-infinity design (SB10DD in the sampled schedule).
    design_time
        Seconds to fit this member on the shared basis (the online redesign's cost).
    """

    value: float
    coefficients: np.ndarray
    C: np.ndarray
    D: np.ndarray
    norm: float
    optimum: float
    design_time: float

    @property
    def cost_ratio(self) -> float:
        """``norm / optimum``: what the common realization costs in matching (>= ~1)."""
        return self.norm / self.optimum


@dataclass(frozen=True)
class Member(FittedMember):
    """A member of the continuous schedule, with its force step.

    Attributes
    ----------
    metrics
        The force step (:func:`sea_hinf.loop.evaluate_controller`).
    """

    metrics: StepMetrics


@dataclass(frozen=True)
class Schedule:
    """A family of controllers in one realization: shared ``A``, ``B``, per-member ``C``, ``D``.

    Attributes
    ----------
    parameter
        The swept target field (``stiffness``, ``damping`` or ``mass``).
    spec
        The spec the family was designed from.
    observer, basis
        The shared observer controller and Youla basis.
    A, B
        The common realization; inputs :attr:`inputs` (the measurements, then ``u``).
    members
        One per grid value, in grid order.
    optima
        The independently designed H-infinity controllers (own realizations), for comparison.
    """

    parameter: str
    spec: Spec
    observer: Observer
    basis: tuple[Lti, ...]
    A: np.ndarray
    B: np.ndarray
    members: tuple[Member, ...]
    optima: tuple[Lti, ...]

    @property
    def inputs(self) -> tuple[str, ...]:
        """The common realization's inputs: ``y_<sensor>..`` and the applied ``u``."""
        return (*self.observer.measurements, CONTROL)

    def controller(self, index: int) -> Lti:
        """Return member ``index`` as ``u = K y`` (its ``u`` input closed), common coordinates."""
        member = self.members[index]
        return close_force_input(self.A, self.B, member.C, member.D, self.observer.measurements)


def build_common_realization(observer: Observer, basis: Sequence[Lti]) -> tuple[np.ndarray, ...]:
    """Return the shared ``(A, B)``: the observer driven by ``[y; u]``, and every ``Q_i``'s states.

    ``x_hat' = (A - L C2) x_hat + L y + B2 u``, ``x_Q' = A_Q x_Q + B_Q (y - C2 x_hat)``.
    """
    A, B2, C2, L = observer.A, observer.B2, observer.C2, observer.gain
    Aq = linalg.block_diag(*(q.A for q in basis if q.order))
    Bq = np.vstack([q.B for q in basis if q.order])
    top = np.hstack([A - L @ C2, np.zeros((A.shape[0], Aq.shape[0]))])
    return (
        np.vstack([top, np.hstack([-Bq @ C2, Aq])]),
        np.block([[L, B2], [Bq, np.zeros((Bq.shape[0], 1))]]),
    )


def build_output_map(
    observer: Observer, basis: Sequence[Lti], coefficients: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Return a member's ``(C, D)``: ``u = -F x_hat + C_Q x_Q + D_Q (y - C2 x_hat)``."""
    Cq = np.hstack([c * q.C for c, q in zip(coefficients, basis, strict=True) if q.order])
    Dq = sum((c * q.D for c, q in zip(coefficients, basis, strict=True)), np.zeros((1, 1)))
    C = np.hstack([-observer.feedback - Dq @ observer.C2, Cq])
    return C, np.hstack([Dq, np.zeros((1, 1))])


def close_force_input(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, measurements: Sequence[str]
) -> Lti:
    """Return ``u = K y`` from the common realization (``u`` fed back; same coordinates)."""
    By, Bu, Dy = B[:, :-1], B[:, -1:], D[:, :-1]
    return Lti(A + Bu @ C, By + Bu @ Dy, C, Dy, tuple(measurements), (CONTROL,))


def fit_member(
    spec: Spec, observer: Observer, basis: Sequence[Lti], grid: tuple = SCHEDULE_GRID
) -> tuple[np.ndarray, float]:
    """Return the coefficients minimizing the weighted matching norm on a grid, and seconds.

    This is the online redesign: for a new target on an existing schedule it needs no
    Riccati solve and no new states, only the affine maps of :mod:`sea_hinf.youla` on the
    grid and one cone program (minimize ``t`` with ``||T_zw(j w_k)||_F <= t``, the
    Frobenius norm bounding the largest singular value), so the new member joins the family
    under the same switching guarantee. Use :func:`verify_member` before switching to it.
    """
    start = time.perf_counter()
    plant = build_generalized_plant(spec)
    maps = build_affine_maps(plant.system, observer, basis)
    omega = np.geomspace(grid[0], grid[1], int(grid[2]))
    offset, terms = maps.freqresp(omega, plant.performance, plant.exogenous)
    return solve_matching(offset, terms), time.perf_counter() - start


def solve_matching(offset: np.ndarray, terms: np.ndarray) -> np.ndarray:
    """Return the real ``q`` minimizing ``max_k ||offset_k + sum_i q_i terms_ik||_F``.

    ``offset`` (n_w, p, m) and ``terms`` (n_q, n_w, p, m) are frequency responses (of a
    continuous or a sampled loop): one second-order cone per frequency, the Frobenius norm
    bounding the largest singular value; each term is scaled to unit peak first, which is
    what keeps the cone program well conditioned.
    """
    n, w = terms.shape[0], terms.shape[1]
    scale = 1.0 / np.maximum(np.max(np.abs(terms), axis=(1, 2, 3)), 1e-300)
    flat = terms.reshape(n, w, -1) * scale[:, None, None]
    G = np.concatenate([flat.real, flat.imag], axis=2).transpose(1, 2, 0)  # (w, r, n)
    h = np.concatenate([offset.reshape(w, -1).real, offset.reshape(w, -1).imag], axis=1)
    top = np.zeros((w, 1, n + 1))
    top[:, 0, n] = -1.0
    rows = np.concatenate([top, -np.concatenate([G, np.zeros((w, G.shape[1], 1))], 2)], 1)
    right = np.concatenate([np.zeros((w, 1)), h], axis=1)
    coefficients, _ = solve_cones([], [(rows.reshape(-1, n + 1), right.ravel(), w, h.shape[1] + 1)])
    return coefficients * scale


def verify_member(spec: Spec, controller: Lti) -> float:
    """Return the member's verified weighted norm (AB13DD) on the generalized plant.

    Raises
    ------
    DesignError
        The member does not stabilize the generalized plant.
    """
    loop = build_generalized_plant(spec).close(controller)
    if not loop.is_stable():
        raise DesignError("a schedule member does not stabilize its loop", "widen the basis")
    return hinf_norm(loop)


MAX_MEMBERS = 16
"""Most members of a schedule: each adds 11 shared states (28 + 11 N in all), and time and
memory grow with the cube and square of the order (16 members: 204 states)."""


def check_grid(values: Sequence[float]) -> None:
    """Raise ``ValueError`` unless ``values`` are finite, strictly increasing and at most
    :data:`MAX_MEMBERS`."""
    grid = np.asarray(values, dtype=float)
    if len(grid) > MAX_MEMBERS:
        raise ValueError(
            f"at most {MAX_MEMBERS} members (each adds 11 shared states), got {len(grid)}; "
            "redesign a member online for values between them (sea_hinf.online_redesign)"
        )
    if not np.all(np.isfinite(grid)) or np.any(np.diff(grid) <= 0):
        raise ValueError(
            "a schedule's values must be finite and strictly increasing (START < STOP), got "
            + ", ".join(f"{v:g}" for v in grid)
        )


def design_schedule(
    spec: Spec, parameter: str, values: Sequence[float], poles: Sequence[float] = SCHEDULE_POLES
) -> Schedule:
    """Design a family over the target's ``parameter`` in one common realization.

    Parameters
    ----------
    parameter
        ``stiffness``, ``damping`` or ``mass`` of the target (model units, as ``values``).
    poles
        First-order basis poles (:data:`SCHEDULE_POLES`); the anchors are added to them.

    Raises
    ------
    ValueError
        ``values`` are not strictly increasing (the interpolation between neighbouring
        members divides by their distance: equal values made a NaN output map).
    DesignError
        A member's H-infinity design fails, or a member does not stabilize its loop.
    """
    check_grid(values)
    specs = [swept_spec(spec, ((parameter, float(v)),)) for v in values]
    resonance = np.sqrt(spec.sea.spring_stiffness / spec.sea.motor_mass)
    observer = build_observer(spec, regulator_bandwidth=REGULATOR_SPEEDUP * resonance)
    optima = [synthesize(build_generalized_plant(s), s.synthesis) for s in specs]
    anchors = tuple(youla_parameter(observer, o.controller) for o in optima)
    basis = build_basis(observer, poles) + anchors
    A, B = build_common_realization(observer, basis)
    members = []
    for value, variant, optimum in zip(values, specs, optima, strict=True):
        coefficients, seconds = fit_member(variant, observer, basis)
        C, D = build_output_map(observer, basis, coefficients)
        controller = close_force_input(A, B, C, D, observer.measurements)
        norm = verify_member(variant, controller)
        metrics = evaluate_controller(variant, controller).metrics
        members.append(Member(float(value), coefficients, C, D, norm, optimum.norm, seconds,
                              metrics))  # fmt: skip
    return Schedule(parameter, spec, observer, basis, A, B, tuple(members),
                    tuple(o.controller for o in optima))  # fmt: skip
