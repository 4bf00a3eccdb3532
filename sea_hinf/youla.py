"""Every stabilizing controller of the SEA: an observer plus a stable Youla parameter Q(s).

An observer-based controller with state feedback ``F`` and observer gain ``L`` (both
stabilizing) gets one extra input ``v`` added to the motor force and one extra output, the
innovations ``e = y - C2 x_hat``::

    x_hat' = A x_hat + B2 u + L e,    u = -F x_hat + v,    e = y - C2 x_hat.

Closing ``v = Q(s) e`` with any stable ``Q`` gives a stabilizing controller, and every
stabilizing controller arises this way (D. C. Youla, H. A. Jabr and J. J. Bongiorno,
"Modern Wiener-Hopf design of optimal controllers, part II: the multivariable case", IEEE
Transactions on Automatic Control 21(3), 319-338, 1976; in this observer form, J. C. Doyle,
"Lecture notes in advanced multivariable control", ONR/Honeywell workshop, 1984, and
S. P. Boyd and C. H. Barratt, *Linear Controller Design: Limits of Performance*,
Prentice-Hall, 1991, ch. 7). Because ``v`` cannot reach ``e`` (the observer error does not
see ``v``), every closed-loop map is affine in Q: ``T = T_0 + T_zv Q T_ew``. With
``Q = sum_i q_i Q_i`` on a fixed stable basis the maps are affine in the coefficients
``q``, which is what makes matching, passivity and force limits convex constraints
(:mod:`sea_hinf.passive_design`).

The observer is built on the SEA alone (4 states): the weights' states are stable and
neither measured nor actuated, so they add nothing to the set of stabilizing controllers.
Nothing here is specific to one design: :func:`build_affine_maps` takes any plant with a
``u`` input and the observer's ``y_<sensor>`` outputs (the generalized plant of Fig. 4, the
physical loop, a perturbed actuator) and any basis of stable ``Q_i``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from sea_hinf.lti import Lti, connect
from sea_hinf.plant import CONTROL, build_sea
from sea_hinf.settings import Simulation
from sea_hinf.simulate import simulate_step
from sea_hinf.spec import Spec
from sea_hinf.spec_fields import SIGNAL_ROWS

OBSERVER_DISTURBANCE = 1.0
"""Default observer disturbance as a share of ``max_force``. A smaller one gives a slower
observer: at k_des 3000 N/m the passive design's weighted norm fell from 161 (share 1) to 9.4
(share 0.005) with the same basis, while at k_des 300 share 0.005 did not converge."""
PARAMETER_INPUT = "v"
"""The observer controller's extra input: ``Q``'s output, added to the motor force."""


@dataclass(frozen=True)
class Observer:
    """The central controller: SEA model ``(A, B2, C2)``, state feedback and observer gain.

    Attributes
    ----------
    A, B2, C2
        The SEA's state matrix, motor-force column and sensor rows (model units).
    feedback
        ``F`` (1 x 4): ``u = -F x_hat + v``; ``A - B2 F`` is stable.
    gain
        ``L`` (4 x n_y): ``A - L C2`` is stable.
    measurements
        The controller's inputs ``y_<sensor>``.
    """

    A: np.ndarray
    B2: np.ndarray
    C2: np.ndarray
    feedback: np.ndarray
    gain: np.ndarray
    measurements: tuple[str, ...]

    @property
    def innovations(self) -> tuple[str, ...]:
        """The innovation signals ``e_<sensor>``, Q's inputs."""
        return tuple(f"e_{name[2:]}" for name in self.measurements)

    def central(self) -> Lti:
        """Return the observer controller: inputs ``(y.., v)``, outputs ``(u, e..)``."""
        A, B2, C2, F, L = self.A, self.B2, self.C2, self.feedback, self.gain
        n_y = C2.shape[0]
        return Lti(
            A - B2 @ F - L @ C2,
            np.hstack([L, B2]),
            np.vstack([-F, -C2]),
            np.block([[np.zeros((1, n_y)), np.ones((1, 1))], [np.eye(n_y), np.zeros((n_y, 1))]]),
            (*self.measurements, PARAMETER_INPUT),
            (CONTROL, *self.innovations),
            tuple(f"observer_x{i}" for i in range(A.shape[0])),
        )


def build_observer(
    spec: Spec,
    sensors: Sequence[str] | None = None,
    regulator_bandwidth: float | None = None,
    disturbance: float | None = None,
) -> Observer:
    """Return an LQR state feedback and a Kalman observer for the spec's SEA.

    The feedback minimizes ``integral (k x_q)^2 + (omega_r u / k)^2``-like costs: state weight
    ``C2^T C2`` times ``k^2`` and control weight ``(k / omega_r)^2 / k^2``, so that the
    regulator's bandwidth is about ``regulator_bandwidth`` (default: the spring-motor
    resonance ``sqrt(k / m_m)``). The observer is the Kalman filter for a force disturbance of
    size ``disturbance`` (default :data:`OBSERVER_DISTURBANCE` times ``max_force``) on the
    motor and the link, against the spec's sensor noise. Any stabilizing pair gives the same
    set of controllers; the pair matters only for which of them a finite basis reaches, so
    raise the bandwidth (or lower the disturbance) if the basis' fastest pole cannot reach the
    closed loop the target needs.

    Parameters
    ----------
    sensors
        Signals measured (keys of :data:`~sea_hinf.spec.SIGNAL_ROWS`); default the spec's.
    """
    sea = spec.sea
    model = build_sea(sea)
    A, B2, Bw = model.A, model.B[:, :1], model.B[:, 1:]
    if sensors is None:
        C2, names = spec.weights.sense_matrix(), spec.weights.sense_names()
    else:
        C2, names = np.array([SIGNAL_ROWS[s] for s in sensors]), list(sensors)
    noise = spec.synthesis.noise_levels(len(names))
    k = sea.spring_stiffness
    bandwidth = regulator_bandwidth or np.sqrt(k / sea.motor_mass)
    X = linalg.solve_continuous_are(A, B2, k**2 * C2.T @ C2, np.array([[(k / bandwidth) ** 2]]))
    F = B2.T @ X / (k / bandwidth) ** 2
    size = disturbance or OBSERVER_DISTURBANCE * sea.max_force
    G = np.hstack([B2, Bw]) * size
    # The Kalman filter on unit-noise measurements y / noise: the same gain as with the
    # noise covariance diag(noise^2), but scipy's pencil is no longer scaled by 1e-12 (with
    # a 10 N s/m spring damper it failed: "Reordering of (A, B) failed").
    unit = C2 / noise[:, None]
    P = linalg.solve_continuous_are(A.T, unit.T, G @ G.T, np.eye(len(noise)))
    L = P @ unit.T / noise
    return Observer(A, B2, C2, F, L, tuple(f"y_{n}" for n in names))


def build_basis(observer: Observer, poles: Sequence[float]) -> tuple[Lti, ...]:
    """Return the basis ``Q_i``: per innovation, a constant and ``a / (s + a)`` per pole ``a``.

    Poles (rad/s, positive) log-spaced over the loop's bandwidth make a rich and
    well-conditioned family; more poles or a wider span buy closer matching at the price of
    a larger convex problem and a higher controller order.
    """
    basis = []
    n_y = len(observer.innovations)
    for j in range(n_y):
        row = np.eye(n_y)[j : j + 1]
        basis.append(Lti(np.zeros((0, 0)), np.zeros((0, n_y)), np.zeros((1, 0)), row,
                         observer.innovations, (PARAMETER_INPUT,)))  # fmt: skip
        for a in poles:
            basis.append(Lti(np.array([[-a]]), a * row, np.ones((1, 1)), np.zeros((1, n_y)),
                             observer.innovations, (PARAMETER_INPUT,)))  # fmt: skip
    return tuple(basis)


def youla_parameter(observer: Observer, controller: Lti) -> Lti:
    """Return the ``Q`` that makes the observer controller equal to ``controller``.

    With ``u = K y`` in place of ``u = -F x_hat + v``, ``Q`` is the map from ``e`` to
    ``v = u + F x_hat``: stable exactly when ``controller`` stabilizes the SEA. Adding it to
    a basis puts that controller (e.g. the passivity-based baseline) among those searched.
    """
    A, B2, C2, F, L = observer.A, observer.B2, observer.C2, observer.feedback, observer.gain
    K = controller.select(outputs=[CONTROL], inputs=list(observer.measurements))
    Ak, Bk, Ck, Dk = K.A, K.B, K.C, K.D
    n, nk = A.shape[0], Ak.shape[0]
    Aq = np.block([[A + B2 @ Dk @ C2, B2 @ Ck], [Bk @ C2, Ak]])
    Bq = np.vstack([B2 @ Dk + L, Bk])
    Cq = np.hstack([Dk @ C2 + F, Ck])
    states = tuple(f"seed_x{i}" for i in range(n + nk))
    return Lti(Aq, Bq, Cq, Dk.copy(), observer.innovations, (PARAMETER_INPUT,), states)


@dataclass(frozen=True)
class AffineMaps:
    """Closed-loop maps ``T(q) = T_0 + sum_i q_i T_zv Q_i T_ew`` of one plant.

    Attributes
    ----------
    offset
        ``T_0``: the plant closed by the central controller (``Q = 0``).
    to_outputs
        ``T_zv``: from ``v`` to the plant's other outputs.
    innovation
        ``T_ew``: from the plant's other inputs to the innovations.
    basis
        The ``Q_i``.
    """

    offset: Lti
    to_outputs: Lti
    innovation: Lti
    basis: tuple[Lti, ...]

    def freqresp(
        self, omega: np.ndarray, outputs: Sequence[str], inputs: Sequence[str]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return ``T_0(jw)`` (n_w, p, m) and every ``T_i(jw)`` (n_q, n_w, p, m)."""
        offset = self.offset.select(list(outputs), list(inputs)).freqresp(omega)
        left = self.to_outputs.select(outputs=list(outputs)).freqresp(omega)
        right = self.innovation.select(inputs=list(inputs)).freqresp(omega)
        terms = np.stack([left @ q.freqresp(omega) @ right for q in self.basis])
        return offset, terms

    def step(
        self, settings: Simulation, outputs: Sequence[str], source: str
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the step responses in ``source`` of ``T_0`` (n_t, p) and each ``T_i``."""
        offset = simulate_step(self.offset.select(list(outputs), [source]), settings)
        left = self.to_outputs.select(outputs=list(outputs))
        right = self.innovation.select(inputs=[source])
        terms = [simulate_step(_cascade(right, q, left), settings).outputs for q in self.basis]
        return offset.outputs, np.stack(terms)


def _cascade(*blocks: Lti) -> Lti:
    """Return ``blocks[-1] ... blocks[0]`` in series (each one's outputs feed the next's inputs).

    Written out rather than through :func:`sea_hinf.lti.connect`: the product has no
    algebraic loop, and a seed with a large feedthrough (the baseline's filtered velocity
    gain, 1e4 N/m and more) made ``connect``'s loop test report one.
    """
    system = blocks[0]
    for block in blocks[1:]:
        block = block.select(inputs=list(system.outputs))
        n, m = system.order, block.order
        system = Lti(
            np.block([[system.A, np.zeros((n, m))], [block.B @ system.C, block.A]]),
            np.vstack([system.B, block.B @ system.D]),
            np.hstack([block.D @ system.C, block.C]),
            block.D @ system.D,
            system.inputs,
            block.outputs,
        )
    return system


def build_affine_maps(plant: Lti, observer: Observer, basis: Sequence[Lti]) -> AffineMaps:
    """Return the closed-loop maps of ``plant`` affine in the coefficients of ``basis``.

    ``plant`` needs a ``u`` input and the observer's ``y_<sensor>`` outputs (other inputs and
    outputs are kept, in order), e.g. :attr:`sea_hinf.plant.GeneralizedPlant.system` or
    :func:`sea_hinf.plant.build_physical_loop_plant`.
    """
    inputs = tuple(n for n in plant.inputs if n != CONTROL)
    outputs = tuple(n for n in plant.outputs if n not in observer.measurements)
    central = observer.central()
    plant = plant.select(outputs=[n for n in plant.outputs if n != CONTROL])  # u: central's
    loop = connect([plant, central], (*inputs, PARAMETER_INPUT), (*outputs, *central.outputs[1:]))
    return AffineMaps(
        offset=loop.select(list(outputs), list(inputs)),
        to_outputs=loop.select(list(outputs), [PARAMETER_INPUT]),
        innovation=loop.select(list(observer.innovations), list(inputs)),
        basis=tuple(basis),
    )


def realize_controller(
    observer: Observer, basis: Sequence[Lti], coefficients: np.ndarray, tolerance: float = 0.0
) -> Lti:
    """Return ``u = K y``: the observer controller closed by ``Q = sum_i q_i Q_i``.

    Terms with ``|q_i|`` at most ``tolerance`` times the largest are left out (their states
    too), so the order is 4 plus the states of the terms used. Inputs are the observer's
    ``y_<sensor>``, output ``u``: the form of the H-infinity controller.
    """
    coefficients = np.asarray(coefficients, dtype=float)
    scale = float(np.max(np.abs(coefficients))) if coefficients.size else 0.0
    used = [(c, q) for c, q in zip(coefficients, basis, strict=True) if abs(c) > tolerance * scale]
    A, B2, C2, F, L = observer.A, observer.B2, observer.C2, observer.feedback, observer.gain
    n_y = C2.shape[0]
    Aq = linalg.block_diag(*(q.A for _, q in used)) if used else np.zeros((0, 0))
    Bq = np.vstack([q.B for _, q in used]) if used else np.zeros((0, n_y))
    Cq = np.hstack([c * q.C for c, q in used]) if used else np.zeros((1, 0))
    Dq = sum((c * q.D for c, q in used), np.zeros((1, n_y)))
    # e = y - C2 x_hat, v = Cq x_q + Dq e, u = -F x_hat + v (written out: the gains can be
    # large enough that a generic interconnection's algebraic-loop test misreads them)
    return Lti(
        np.block([[A - B2 @ F - (B2 @ Dq + L) @ C2, B2 @ Cq], [-Bq @ C2, Aq]]),
        np.vstack([B2 @ Dq + L, Bq]),
        np.hstack([-F - Dq @ C2, Cq]),
        Dq,
        observer.measurements,
        (CONTROL,),
    )
