"""The generalized plant of Fig. 4 as the controller sees it: sampled, with computation delay.

A controller running at ``rate_hz`` reads its sensors at ``t_k = k T`` (``T = 1/rate_hz``),
computes ``u[k]`` and the motor force is held (zero-order hold) from then on. When the
computation takes most of a period, ``u[k]`` is applied only ``d`` samples later (the
spec's ``implementation.computation_delay``; ``d = 1``: computed from sample k, applied at
k + 1). This module builds that loop's generalized plant in discrete time:

- the continuous generalized plant of :func:`sea_hinf.plant.build_generalized_plant` (the
  SEA and the weights) is sampled with every input held over the period, its motor force
  renamed ``u_applied`` (``expm([[A, B], [0, 0]] T)``: exact for held inputs);
- ``d`` delay states carry the commanded force to the sample where it is applied:
  ``u_1[k+1] = u[k]``, ``u_i[k+1] = u_{i-1}[k]``, ``u_applied[k] = u_d[k]``;
- the control weight ``z_u = W_u u`` reads the commanded force (so that D12 keeps full
  column rank, as H-infinity synthesis needs).

The blocks are joined by name (:func:`sea_hinf.lti.connect`): the LFT algebra is the same
in discrete time. A controller designed on this plant is discrete,
``x[k+1] = A x[k] + B y[k]``, ``u[k] = C x[k] + D y[k]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace

import numpy as np
from scipy import linalg

from sea_hinf.hurwitz import is_exactly_schur
from sea_hinf.lti import Lti, bound_eigenvalues, connect, static_gain
from sea_hinf.plant import (
    CONTROL,
    PERFORMANCE,
    GeneralizedPlant,
    build_generalized_plant,
    build_physical_loop_plant,
)
from sea_hinf.spec import Spec
from sea_hinf.spec_fields import STATE_NAMES


@dataclass(frozen=True)
class SampledLti(Lti):
    """``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]``, every ``sample_time`` s.

    The discrete counterpart of :class:`~sea_hinf.lti.Lti`, so that whoever asks a loop
    whether it is stable, for its DC gain or its frequency response gets the discrete
    answer: stable means spectral radius below 1, the DC gain is ``D + C (I - A)^-1 B``,
    and the response at ``omega`` (rad/s) is taken at ``z = exp(j omega T)`` (periodic
    beyond the Nyquist frequency ``pi / T``). Its poles are the z-plane eigenvalues.
    """

    sample_time: float = 1.0

    def is_stable(self) -> bool:
        """True when the spectral radius is below 1 by more than its rounding bound."""
        return bool(self.spectral_radius() < 1.0)

    def growth_rate(self) -> float:
        """``log(spectral radius) / T``, 1/s: the continuous growth rate of the slowest-
        decaying mode, from the rounding-bounded radius (``-inf`` for radius 0)."""
        radius = self.spectral_radius()
        return math.log(radius) / self.sample_time if radius > 0.0 else -math.inf

    def spectral_radius(self) -> float:
        """Largest eigenvalue magnitude of A (0 without states); where rounding could put
        it on or beyond the unit circle, its upper bound (:func:`bound_spectral_radius`)."""
        return bound_spectral_radius(self.A)

    def dc_gain(self) -> np.ndarray:
        """Return ``D + C (I - A)^-1 B``, the gain at z = 1."""
        if not self.order:
            return self.D.copy()
        return self.D + self.C @ np.linalg.solve(np.eye(self.order) - self.A, self.B)

    def freqresp(self, omega: np.ndarray) -> np.ndarray:
        """Return the response at ``z = exp(j omega T)``, shape (len(omega), p, m)."""
        omega = np.asarray(omega, dtype=float).reshape(-1)
        if not self.order:
            return np.broadcast_to(self.D.astype(complex), (len(omega), *self.D.shape)).copy()
        z = np.exp(1j * omega * self.sample_time)[:, None, None]
        B = np.broadcast_to(self.B, (len(omega), *self.B.shape))
        return self.C @ np.linalg.solve(z * np.eye(self.order) - self.A, B) + self.D

    def select(self, outputs: list[str] | None = None, inputs: list[str] | None = None) -> Lti:
        """Return the discrete subsystem from the named inputs to the named outputs."""
        return as_sampled(super().select(outputs, inputs), self.sample_time)

    def similar(self, T: np.ndarray) -> Lti:
        """Return the discrete system in coordinates ``x = T xt``."""
        return as_sampled(super().similar(T), self.sample_time)

    def to_control(self):  # -> control.StateSpace, imported lazily (slow import)
        """Return a discrete ``control.StateSpace`` (``dt = sample_time``)."""
        import control

        return control.ss(
            self.A, self.B, self.C, self.D, self.sample_time,
            inputs=list(self.inputs), outputs=list(self.outputs), states=list(self.states),
        )  # fmt: skip


NEAR_CIRCLE = 1e-5
"""Radii this close below 1 get their rounding bound (an eigen-decomposition with left
vectors). In the batch rule (:func:`bound_spectral_radii`, the class test at the rate)
farther ones are taken as certain (a verdict on one loop, :func:`bound_spectral_radius`,
bounds them too): a bound reaching 1e-5 needs ``n ||A|| / rcond`` above 4.5e10, and the
largest measured is 3.7e9 (the shipped ``k300-passive`` spec's class test at 50 kHz, a
57-state loop), 2.4e6 on the paper's sampled loops at 1 and 5 kHz and on six random sampled
designs (eigenvalues within 1e-2 of the circle). Raising it costs time: at 1e-4 the shipped
spec's class test took 6.0 s of CPU instead of 1.3 s."""


def bound_spectral_radii(matrices: np.ndarray) -> np.ndarray:
    """Return each matrix's spectral radius, or, where rounding could put it on or beyond
    the unit circle, the radius plus its rounding bound (at least 1: in doubt, unstable).

    A conservative loop (no damping) has its poles on the circle and a free SEA its
    rigid-body pole at z = 1; computed, they can fall 1e-15 below 1, and a verdict "stable"
    would rest on rounding alone. Every discrete stability verdict therefore reads this
    radius, never the computed one: the class test at the rate this batch rule, a verdict
    on one loop :func:`bound_spectral_radius`, which bounds its farther eigenvalues too. The
    bound is LAPACK's first-order one for the balanced matrix numpy's eigenvalue call works
    on, ``p(n) eps ||A_bal||_1 / rcond`` with
    ``rcond = |y^H x|`` of the unit left and right eigenvectors (LAPACK Users' Guide,
    "Error Bounds for the Nonsymmetric Eigenproblem"), and ``p(n) = n``: with ``p = 1`` the
    free SEA's rigid-body pole, computed 1 - 1.6e-15, was not in doubt. A defective
    eigenvalue on the circle (a Jordan block) has ``rcond`` near 0: in doubt. Only radii
    within :data:`NEAR_CIRCLE` of 1 are bounded, and in them only the eigenvalues that
    close to the circle: a delay line's ``z = 0``, defective, moves by
    ``(eps ||A||)^(1/d)``, far less than its first-order bound says.

    Parameters
    ----------
    matrices
        One square matrix ``(n, n)`` or a stack ``(..., n, n)``; ``n = 0`` has radius 0.

    Returns
    -------
    numpy.ndarray
        The radii, shape ``matrices.shape[:-2]`` (a 0-d array for one matrix).
    """
    stack = np.asarray(matrices, dtype=float)
    n = stack.shape[-1]
    if n == 0:
        return np.zeros(stack.shape[:-2])
    radii = np.max(np.abs(np.linalg.eigvals(stack)), axis=-1)
    flat, bounded = stack.reshape(-1, n, n), radii.reshape(-1).copy()
    for i in np.flatnonzero((bounded < 1.0) & (bounded > 1.0 - NEAR_CIRCLE)):
        balanced = linalg.matrix_balance(flat[i], permute=True, separate=False)[0]
        values, bound = bound_eigenvalues(balanced, np.linalg.norm(balanced, 1))
        near = np.abs(values) > 1.0 - NEAR_CIRCLE
        upper = float(np.max(np.abs(values[near]) + bound[near], initial=0.0))
        if upper >= 1.0:
            bounded[i] = upper
    return bounded.reshape(radii.shape)


def bound_spectral_radius(matrix: np.ndarray) -> float:
    """Return one loop's spectral radius as its stability verdict reads it: that of
    :func:`bound_spectral_radii`, or 1 (in doubt) where an eigenvalue farther inside than
    :data:`NEAR_CIRCLE` has a first-order bound reaching the circle and the exact Schur
    test (:func:`sea_hinf.hurwitz.is_exactly_schur`) fails.

    An eigenvalue on the circle of condition 1e7 or more can be computed beyond
    ``NEAR_CIRCLE`` inside it: a pair at ``+-j`` or at 1 and -1 coupled by 2^12 to 2^16 to a
    twin at radius ``1 - 2^-10`` was, on 11 to 20 of 200 matrices, all called stable by the
    batch rule. Every discrete verdict on one loop reads this radius. The class test at the
    rate (:mod:`sea_hinf.analysis.rate_coupling`, 2625 loops of up to 135 states a design)
    reads the batch rule, whose gate its loops' conditioning is measured far from
    (``tests/test_rate_coupling.py``); bounding every eigenvalue there would cost two to
    three eigenvalue solves a loop. The exact test runs where the bound of a delay line's
    defective ``z = 0`` reaches the circle too (its error is far smaller), and confirms it.
    """
    radius = float(bound_spectral_radii(matrix))
    A = np.asarray(matrix, dtype=float)
    if not radius < 1.0 or A.size == 0:
        return radius
    balanced = linalg.matrix_balance(A, permute=True, separate=False)[0]
    values, bound = bound_eigenvalues(balanced, np.linalg.norm(balanced, 1))
    if np.any(np.abs(values) + bound >= 1.0) and not is_exactly_schur(A):
        return 1.0
    return radius


def as_sampled(system: Lti, sample_time: float) -> SampledLti:
    """Return ``system``'s matrices and names as a discrete system of ``sample_time``."""
    names = {f.name: getattr(system, f.name) for f in fields(Lti)}
    return SampledLti(**names, sample_time=sample_time)


APPLIED = "u_applied"
"""The motor force the SEA receives: the commanded ``u`` after the computation delay."""


def build_sampled_plant(spec: Spec, rate_hz: float, delay: int) -> GeneralizedPlant:
    """Return the generalized plant sampled at ``rate_hz`` with ``delay`` samples of delay.

    Its state is ``[sampled plant (7 for the paper's problem), u_1 .. u_delay]``: the
    controller's order is the continuous one plus ``delay``.
    """
    plant = build_generalized_plant(spec)
    sampled = sample_system(plant.system, 1.0 / rate_hz)
    rename = {CONTROL: APPLIED, PERFORMANCE[1]: "z_u_unused"}
    held = replace(
        sampled,
        inputs=tuple(rename.get(n, n) for n in sampled.inputs),
        outputs=tuple(rename.get(n, n) for n in sampled.outputs),
    )
    blocks = [
        held,
        build_delay(delay),
        static_gain([[spec.weights.control]], (CONTROL,), (PERFORMANCE[1],)),
    ]
    inputs = plant.exogenous + plant.control
    outputs = plant.performance + plant.measurements
    return plant.with_system(connect(blocks, inputs, outputs))


def zoh_matrices(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(Phi, Gamma)`` of the zero-order-hold discretization with step ``h``.

    Exact for inputs held constant over each step: ``expm([[A, B], [0, 0]] h)``.
    """
    n, m = A.shape[0], B.shape[1]
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A * h, B * h
    exp = linalg.expm(block)
    return exp[:n, :n], exp[:n, n:]


def sample_system(system: Lti, sample_time: float) -> Lti:
    """Return the zero-order-hold sampled system (exact for inputs held between samples)."""
    A, B = zoh_matrices(system.A, system.B, sample_time)
    return Lti(A, B, system.C, system.D, system.inputs, system.outputs, system.states)


def build_delay(delay: int) -> Lti:
    """Return the ``delay``-sample shift register from ``u`` to ``u_applied`` (discrete)."""
    if delay == 0:
        return static_gain([[1.0]], (CONTROL,), (APPLIED,))
    A = np.eye(delay, k=-1)
    B = np.zeros((delay, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, delay))
    C[0, -1] = 1.0
    states = tuple(f"{CONTROL}_{i + 1}" for i in range(delay))
    return Lti(A, B, C, np.zeros((1, 1)), (CONTROL,), (APPLIED,), states)


@dataclass(frozen=True)
class SampledSea:
    """The noise-free SEA under zero-order hold: ``x <- Phi x + Gamma [u; F_ext]``, ``y = Cy x``.

    Attributes
    ----------
    Phi, Gamma
        The exact transition over one ``sample_time`` (inputs held).
    Cy
        The rows of the controller's measurements ``y_<sensor>``.
    delay
        Samples from commanding ``u[k]`` to applying it.
    """

    Phi: np.ndarray
    Gamma: np.ndarray
    Cy: np.ndarray
    sample_time: float
    delay: int


def sample_sea(
    spec: Spec, measurements: Sequence[str], sample_time: float, delay: int
) -> SampledSea:
    """Return the spec's SEA sampled at ``sample_time`` with ``delay`` samples of delay."""
    plant = build_physical_loop_plant(spec)
    Phi, Gamma = zoh_matrices(plant.A, plant.B, sample_time)
    columns = [plant.inputs.index(CONTROL), plant.inputs.index("F_ext")]
    Cy = plant.C[[plant.outputs.index(name) for name in measurements]]
    return SampledSea(Phi, Gamma[:, columns], Cy, sample_time, delay)


def sampled_loop_matrices(sea: SampledSea, controller: Lti) -> tuple[np.ndarray, ...]:
    """Return ``(A, B, C)`` of the sampled loop ``F_ext -> [q, u]`` with a discrete controller.

    State ``[x_SEA, u_1 .. u_delay, x_K]``: the sampled SEA, the commanded forces waiting
    for their sample (``u[k]`` applied at ``k + delay``) and the controller's state last,
    the part carried over at a switch. ``u = C_K x_K + D_K y``. ``Phi`` and ``Gamma`` may
    carry leading dimensions (a stack of SEAs, e.g. one per environment): ``A`` and ``B``
    then carry the same.
    """
    n, d, nk = sea.Phi.shape[-1], sea.delay, controller.order
    batch = sea.Phi.shape[:-2]
    force_row = np.hstack([controller.D @ sea.Cy, np.zeros((1, d)), controller.C])
    A = np.zeros((*batch, n + d + nk, n + d + nk))
    A[..., :n, :n] = sea.Phi
    if d:
        A[..., :n, n + d - 1] = sea.Gamma[..., :, 0]
        A[..., n + 1 : n + d, n : n + d - 1] = np.eye(d - 1)
        A[..., n, :] = force_row[0]
    else:
        A[..., :n, :] += sea.Gamma[..., :, :1] @ force_row
    A[..., n + d :, :n] = controller.B @ sea.Cy
    A[..., n + d :, n + d :] = controller.A
    B = np.zeros((*batch, A.shape[-1], 1))
    B[..., :n, 0] = sea.Gamma[..., :, 1]
    q = np.zeros((1, A.shape[-1]))
    q[0, STATE_NAMES.index("link_position")] = 1.0
    return A, B, np.vstack([q, force_row])
