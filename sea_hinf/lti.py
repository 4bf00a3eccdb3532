"""A light continuous-time state-space container with named signals.

The core works on plain numpy matrices; importing python-control costs over a second,
so it is only used where users ask for ``control.StateSpace`` objects (:meth:`Lti.to_control`).
For the same reason transfer functions are realized here rather than by ``scipy.signal``,
whose import alone took over half a second of every ``seahinf synth`` (benchmarks/).
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field
from functools import cache, cached_property

import numpy as np
from scipy import linalg

from sea_hinf.hurwitz import is_exactly_hurwitz


@dataclass(frozen=True)
class Lti:
    """``x' = A x + B u``, ``y = C x + D u`` with names for inputs, outputs and states."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...] = field(default=())
    outputs: tuple[str, ...] = field(default=())
    states: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        n, m, p = self.A.shape[0], self.B.shape[1], self.C.shape[0]
        for name, names, size in (
            ("inputs", self.inputs, m),
            ("outputs", self.outputs, p),
            ("states", self.states, n),
        ):
            if not names:
                object.__setattr__(self, name, _default_names(name, size))
            elif len(names) != size:
                raise ValueError(f"{len(names)} {name} names for {size} {name}")

    @property
    def order(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    def poles(self) -> np.ndarray:
        """Eigenvalues of A, sorted by real part (computed once, kept with the system, read-only).

        Kept because a closed loop's stability is asked twice on the synthesis's every
        candidate: by the search, then by the norm that verifies it.
        """
        return self._poles

    @cached_property
    def _poles(self) -> np.ndarray:
        poles = np.linalg.eigvals(self.A) if self.order else np.array([], dtype=complex)
        poles = poles[np.argsort(poles.real)]
        poles.flags.writeable = False
        return poles

    def is_stable(self) -> bool:
        """True when every pole's real part is negative by more than its rounding resolution."""
        return bool(self.order == 0 or self.growth_rate() < 0)

    def growth_rate(self) -> float:
        """Largest real part of the poles, 1/s; where rounding could put it on or beyond the
        imaginary axis, its upper bound (:func:`bound_growth_rates`, from the kept poles)."""
        if not self.order:
            return -math.inf
        return float(_bound_rates(self.A[None], np.max(self.poles().real)[None])[0])

    def dc_gain(self) -> np.ndarray:
        """Return ``D - C A^-1 B``, the steady-state gain (requires a nonsingular A)."""
        if not self.order:
            return self.D.copy()
        return self.D - self.C @ np.linalg.solve(self.A, self.B)

    def freqresp(self, omega: np.ndarray) -> np.ndarray:
        """Return the frequency response as an array of shape (len(omega), p, m).

        ``A`` is balanced once (LAPACK's xGEBAL: a diagonal similarity by powers of 2, so
        exact; kept with the system), then every shifted solve ``(jw I - A) X = B`` runs as
        one batched LAPACK LU call. Why the balancing, and why no Hessenberg or Schur form:
        on a passive design's admittance (entries of ``A`` from 1 to 5e9) the unbalanced
        Hessenberg solve was off by 4e-7 ``|Y|`` and gave ``Re Y`` the wrong sign at 582
        rad/s; any orthogonal reduction mixes the scales again (1e-8 off on the paper's
        weighted loop at 1 rad/s), the balanced direct solve agrees with a 30-digit
        evaluation to 1e-10 or better (tests/test_lti.py). :meth:`scan_response` is the
        O(n^2)-per-frequency route for dense scans of large systems.
        """
        omega = np.asarray(omega, dtype=float).reshape(-1)
        if not self.order:
            return np.broadcast_to(self.D.astype(complex), (len(omega), *self.D.shape)).copy()
        A, B, C = self._balanced
        shifted = 1j * omega[:, None, None] * np.eye(self.order) - A
        # numpy's solve: scipy's would warn (LinAlgWarning) near a lightly damped pole,
        # where the response is large but still what the system does.
        solved = np.linalg.solve(shifted, B)  # B broadcast over the frequencies
        return C @ solved + self.D

    def scan_response(self, omega: np.ndarray) -> np.ndarray:
        """Return the frequency response (len(omega), p, m) for a dense scan of a larger system.

        The balanced ``A`` in complex Schur form ``Z T Z^H`` (once, kept with the system),
        then one back substitution per frequency, vectorized over the frequencies: O(n^2)
        per frequency where :meth:`freqresp`'s LU is O(n^3), 0.02 s against 1.4 s for
        4,001 frequencies of a 56-state passive design. Backward stable, but the unitary
        ``Z`` mixes the scales that balancing separated: errors of about 2e-8 of the value
        (where it is above a millionth of its peak) and 1e-8 of the peak, where
        :meth:`freqresp` reaches 1e-10 (tests/test_lti.py). For scans that look for signs
        and minima well above that (the passive design's guard against dips of ``Re Y``).
        """
        omega = np.asarray(omega, dtype=float).reshape(-1)
        if not self.order:
            return self.freqresp(omega)
        T, B, C = self._schur
        solved = np.zeros((len(omega), *B.shape), dtype=complex)
        shifts = 1j * omega[:, None]
        for i in range(self.order - 1, -1, -1):
            known = T[i, i + 1 :] @ solved[:, i + 1 :, :]  # (jw - T_ii) x_i = b_i + sum T_ij x_j
            solved[:, i, :] = (B[i] + known) / (shifts - T[i, i])
        return C @ solved + self.D

    @cached_property
    def _balanced(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(S^-1 A S, S^-1 B, C S)`` with xGEBAL's diagonal scaling ``S`` (no permutation)."""
        _, (scaling, _) = linalg.matrix_balance(self.A, permute=False, separate=True)
        A = self.A * scaling[None, :] / scaling[:, None]
        return A, self.B / scaling[:, None], self.C * scaling[None, :]

    @cached_property
    def _schur(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(T, Z^H B, C Z)`` with the balanced ``A = Z T Z^H``, ``T`` upper triangular."""
        A, B, C = self._balanced
        T, Z = linalg.schur(A, output="complex")
        return T, Z.conj().T @ B, C @ Z

    def select(self, outputs: list[str] | None = None, inputs: list[str] | None = None) -> Lti:
        """Return the subsystem from the named inputs to the named outputs."""
        rows = [self.outputs.index(n) for n in outputs] if outputs else range(len(self.outputs))
        cols = [self.inputs.index(n) for n in inputs] if inputs else range(len(self.inputs))
        rows, cols = list(rows), list(cols)
        return Lti(
            self.A,
            self.B[:, cols],
            self.C[rows],
            self.D[np.ix_(rows, cols)],
            tuple(self.inputs[i] for i in cols),
            tuple(self.outputs[i] for i in rows),
            self.states,
        )

    def similar(self, T: np.ndarray) -> Lti:
        """Return the system in coordinates ``x = T xt``."""
        Ti = np.linalg.inv(T)
        return Lti(
            Ti @ self.A @ T, Ti @ self.B, self.C @ T, self.D, self.inputs, self.outputs, self.states
        )

    def rescaled(self, scales: np.ndarray) -> Lti:
        """Return the system in coordinates ``x = diag(scales) xt`` (state scaling).

        ``similar(np.diag(scales))`` without its inverse and products: for powers of two
        (:func:`sea_hinf.synthesis.balance_states`) both are exact, hence equal (up to the
        sign of zeros), and this runs on every candidate loop of a synthesis.
        """
        s = np.asarray(scales, dtype=float)
        return Lti(self.A / s[:, None] * s[None, :], self.B / s[:, None], self.C * s[None, :],
                   self.D, self.inputs, self.outputs, self.states)  # fmt: skip

    def to_control(self):  # -> control.StateSpace, imported lazily (slow import)
        """Return a ``control.StateSpace`` with the same matrices and signal names."""
        import control

        return control.ss(
            self.A,
            self.B,
            self.C,
            self.D,
            inputs=list(self.inputs),
            outputs=list(self.outputs),
            states=list(self.states),
        )


AXIS_RESOLUTION = 1e3
"""The eigenvalue condition number up to which a pole on the imaginary axis is within the
resolution (and then in doubt when its first-order bound reaches the axis).

A pole of condition ``kappa`` is computed within ``kappa n eps ||A_bal||_1`` of its value
(first order; LAPACK's backward error on the balanced matrix). So a resolution of
``AXIS_RESOLUTION n eps ||A_bal||_1`` catches, in doubt, every pole on the axis of condition
up to 1e3 and every cluster on it (a Jordan block: a free mass's double pole at 0) whose
spectral projector's norm is up to 1e3: the computed real parts of a cluster sum to the
exact sum plus ``trace(P E)``, so they cannot all lie below ``-resolution``. A worse
conditioned pole is left to the exact test. Raising the resolution toward the nearest
designs (568 resolutions or farther from the axis) would put sound designs in doubt: a pole
within it stays in doubt whatever the exact test says, the loop's construction having
rounded too.
"""


def bound_growth_rates(matrices: np.ndarray) -> np.ndarray:
    """Return each matrix's largest eigenvalue real part, or, where rounding could put it on
    or beyond the imaginary axis, that real part plus its resolution (at least 0: in doubt,
    unstable).

    A conservative loop (no damping) has its poles on the axis; computed, their real parts
    fall 1e-13 on either side of 0, and a verdict "stable" would rest on rounding alone
    (11 of 40 undamped SEAs closed by a motor-position spring were). Every loop's stability
    verdict (:meth:`Lti.is_stable`) therefore reads this value, never the computed one; the
    coupled class test, whose verdict needs its lines, sweep and grid to agree, reads the
    computed rates (this rule had put its slow coupled modes against soft walls in doubt).
    The discrete counterpart is :func:`sea_hinf.sampled_plant.bound_spectral_radii`; its
    per-eigenvalue first-order bound alone does not carry over: a 56-state passive design's nearly
    cancelling pole pairs have condition numbers whose bound exceeds their distance from the
    axis. Here a largest real part is in doubt when it is within the resolution
    :data:`AXIS_RESOLUTION` ``n eps ||A_bal||_1`` (``A_bal`` balanced as the eigenvalue
    routine balances it) and an eigenvalue that close has a first-order bound reaching the
    axis. Farther out, where a bound still reaches it (an axis pole of condition over 1e3),
    the exact Hurwitz test (:mod:`sea_hinf.hurwitz`) decides. Every loop computed stable is
    bounded, however far from the axis: an eigenvalue on the axis of condition 1e7 or more
    can be computed more than 1e-5 of the spectral radius off it (a gate there had let 28
    of 200 such matrices, coupled by 2^14, through). The bounds cost two to three plain
    eigenvalue solves (0.2 ms at 14 states, 5 ms at 84).

    Parameters
    ----------
    matrices
        One square matrix ``(n, n)`` or a stack ``(..., n, n)``; ``n = 0`` gives ``-inf``.

    Returns
    -------
    numpy.ndarray
        The growth rates, 1/s, shape ``matrices.shape[:-2]`` (a 0-d array for one matrix).
    """
    stack = np.asarray(matrices, dtype=float)
    n = stack.shape[-1]
    if n == 0:
        return np.full(stack.shape[:-2], -math.inf)
    values = np.linalg.eigvals(stack)
    rates = np.max(values.real, axis=-1)
    return _bound_rates(stack.reshape(-1, n, n), rates.reshape(-1)).reshape(rates.shape)


def _bound_rates(flat: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """``rates`` (of the matrices ``flat``) with those in doubt bounded: within the
    resolution of 0, and an eigenvalue that close whose first-order error bound
    (``n eps ||A_bal||_1 / rcond``) reaches the axis; or beyond it, a bound reaching the axis
    and the exact test failing (0). A slow but well-conditioned mode of a stiff loop (a
    coupled pole at -3e-6 1/s of an 84-state passive design against a soft wall, resolution
    1e-4) is computed far more accurately than the resolution: certain."""
    bounded = rates.copy()
    n = flat.shape[-1]
    for i in np.flatnonzero(rates < 0.0):
        balanced = linalg.matrix_balance(flat[i], permute=True, separate=False)[0]
        norm = np.linalg.norm(balanced, 1)
        resolution = AXIS_RESOLUTION * n * np.finfo(float).eps * norm
        values, bound = bound_eigenvalues(balanced, norm)
        reaches = values.real + bound >= 0.0
        if np.any(reaches & (values.real > -resolution)):
            bounded[i] = rates[i] + resolution
        elif np.any(reaches) and not is_exactly_hurwitz(flat[i]):
            bounded[i] = 0.0
    return bounded


def bound_eigenvalues(balanced: np.ndarray, norm: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the eigenvalues of a balanced matrix and LAPACK's first-order bound on each
    one's error, ``n eps ||A_bal||_1 / rcond`` with ``rcond = |y^H x|`` of the unit left and
    right eigenvectors (LAPACK Users' Guide, "Error Bounds for the Nonsymmetric
    Eigenproblem"); ``norm`` is ``||A_bal||_1``, which the callers have already computed.
    A defective eigenvalue (a Jordan block) has ``rcond`` near 0: an unbounded error."""
    values, left, right = linalg.eig(balanced, left=True, right=True)
    rcond = np.abs(np.sum(left.conj() * right, axis=0))
    n = balanced.shape[-1]
    return values, n * np.finfo(float).eps * norm / np.maximum(rcond, 1e-300)


def tf_to_lti(num: np.ndarray, den: np.ndarray, name: str = "") -> Lti:
    """Realize a proper SISO transfer function (controllable canonical form).

    The same realization as ``scipy.signal.tf2ss``: with the denominator made monic,
    ``A`` has ``-den[1:]`` as first row and ones below the diagonal, ``B = e_1``,
    ``D = num[0]`` and ``C = num[1:] - D den[1:]`` (the numerator padded to ``den``'s length).

    Raises
    ------
    ValueError
        The numerator is longer than the denominator (improper).
    """
    num = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
    if len(num) > len(den):
        raise ValueError("improper transfer function: the numerator is longer than the denominator")
    num = np.concatenate([np.zeros(len(den) - len(num)), num]) / den[0]
    den = den / den[0]
    n = len(den) - 1
    D = np.array([[num[0]]])
    if n == 0:  # a static gain: no states
        return Lti(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), D)
    A = np.eye(n, k=-1)
    A[0] = -den[1:]
    B = np.eye(n, 1)
    C = (num[1:] - num[0] * den[1:]).reshape(1, n)
    states = tuple(f"{name}_x{i}" for i in range(n)) if name else ()
    return Lti(A, B, C, D, states=states)


def lower_lft(plant: Lti, controller: Lti) -> Lti:
    """Close ``u = K y`` around ``plant``: the lower linear fractional transformation (Fig. 3).

    The loop is closed by signal names: the controller's outputs drive the plant's inputs of
    the same names and its inputs read the plant's outputs of the same names; the closed loop
    keeps every other plant input and output, in their order. The plant's feedthrough from u
    to y must be zero (true of every plant built here: sensors read states, not forces), so
    the loop is always well posed.

    Raises
    ------
    ValueError
        A controller signal has no plant signal of the same name, or u feeds y directly.
    """
    missing = [n for n in (*controller.outputs, *controller.inputs)
               if n not in plant.inputs + plant.outputs]  # fmt: skip
    if missing:
        raise ValueError(f"the plant has no signal named {', '.join(missing)}")
    outputs = [n for n in plant.outputs if n not in controller.inputs] + list(controller.inputs)
    inputs = [n for n in plant.inputs if n not in controller.outputs] + list(controller.outputs)
    if (tuple(outputs), tuple(inputs)) != (plant.outputs, plant.inputs):
        plant = plant.select(outputs=outputs, inputs=inputs)
    n_u, n_y = len(controller.outputs), len(controller.inputs)
    A, B, C, D = plant.A, plant.B, plant.C, plant.D
    n, n_w, n_z = A.shape[0], B.shape[1] - n_u, C.shape[0] - n_y
    B1, B2 = B[:, :n_w], B[:, n_w:]
    C1, C2 = C[:n_z], C[n_z:]
    D11, D12, D21, D22 = D[:n_z, :n_w], D[:n_z, n_w:], D[n_z:, :n_w], D[n_z:, n_w:]
    if np.any(D22):
        raise ValueError("lower_lft needs a plant without feedthrough from u to y")
    Ak, Bk, Ck, Dk = controller.A, controller.B, controller.C, controller.D
    B2Dk, D12Dk = B2 @ Dk, D12 @ Dk
    Acl = np.empty((n + Ak.shape[0],) * 2)
    Acl[:n, :n], Acl[:n, n:] = A + B2Dk @ C2, B2 @ Ck
    Acl[n:, :n], Acl[n:, n:] = Bk @ C2, Ak
    Bcl = np.concatenate([B1 + B2Dk @ D21, Bk @ D21])
    Ccl = np.concatenate([C1 + D12Dk @ C2, D12 @ Ck], axis=1)
    Dcl = D11 + D12Dk @ D21
    return Lti(
        Acl,
        Bcl,
        Ccl,
        Dcl,
        plant.inputs[:n_w],
        plant.outputs[:n_z],
        plant.states + controller.states,
    )


def static_gain(D: np.ndarray, inputs: tuple[str, ...], outputs: tuple[str, ...]) -> Lti:
    """Return the memoryless block ``outputs = D inputs`` (no states)."""
    D = np.atleast_2d(np.asarray(D, dtype=float))
    return Lti(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D,
               inputs, outputs)  # fmt: skip


def connect(blocks: list[Lti], inputs: tuple[str, ...], outputs: tuple[str, ...]) -> Lti:
    """Interconnect named blocks into one system, every signal wired by its name.

    Each block input reads the external input of the same name or the one block output of
    that name (several blocks may read one signal). The result's states are the blocks'
    states in block order; its outputs, named in ``outputs``, are block outputs or external
    inputs passed through. This is how the generalized plant of Fig. 4 is assembled, so that
    adding a weighted channel is a new block and its name, not new offsets (in the manner
    of python-control's ``interconnect`` and RobustAndOptimalControl.jl's named systems).

    Raises
    ------
    ValueError
        A signal has no source or two, or the blocks form an algebraic loop.
    """
    names = [n for b in blocks for n in b.outputs]
    duplicated = sorted({n for n in names if names.count(n) > 1} | (set(names) & set(inputs)))
    if duplicated:
        raise ValueError(f"signals with more than one source: {', '.join(duplicated)}")
    sources = {name: i for i, name in enumerate(names)}
    internal = [n for b in blocks for n in b.inputs]
    unknown = sorted({n for n in (*internal, *outputs) if n not in sources and n not in inputs})
    if unknown:
        raise ValueError(f"signals without a source: {', '.join(unknown)}")
    A, B, C, D = (_block_diagonal([getattr(b, m) for b in blocks]) for m in "ABCD")
    # internal inputs v = M o + N w, block outputs o = C x + D v
    M = np.zeros((len(internal), len(names)))
    N = np.zeros((len(internal), len(inputs)))
    for row, name in enumerate(internal):
        if name in sources:
            M[row, sources[name]] = 1.0
        else:
            N[row, inputs.index(name)] = 1.0
    loop = np.eye(len(internal)) - M @ D
    if np.linalg.matrix_rank(loop) < len(internal):
        raise ValueError("the blocks form an algebraic loop")
    Vx, Vw = np.linalg.solve(loop, M @ C), np.linalg.solve(loop, N)  # v = Vx x + Vw w
    Ox, Ow = C + D @ Vx, D @ Vw  # o = Ox x + Ow w
    rows_x = np.zeros((len(outputs), A.shape[0]))
    rows_w = np.zeros((len(outputs), len(inputs)))
    for row, name in enumerate(outputs):
        if name in sources:
            rows_x[row], rows_w[row] = Ox[sources[name]], Ow[sources[name]]
        else:
            rows_w[row, inputs.index(name)] = 1.0
    states = tuple(s for b in blocks for s in b.states)
    return Lti(A + B @ Vx, B @ Vw, rows_x, rows_w, tuple(inputs), tuple(outputs), states)


def _block_diagonal(blocks: list[np.ndarray]) -> np.ndarray:
    """``scipy.linalg.block_diag`` of 2-D float blocks, without its per-call overhead (0.14 ms
    a call, four calls per :func:`connect`, and analyses connect a few hundred times)."""
    rows, cols = (np.cumsum([0, *(b.shape[k] for b in blocks)]) for k in (0, 1))
    out = np.zeros((rows[-1], cols[-1]))
    for block, r, c in zip(blocks, rows, cols, strict=False):
        out[r : r + block.shape[0], c : c + block.shape[1]] = block
    return out


@cache
def _default_names(kind: str, size: int) -> tuple[str, ...]:
    """``u0, u1, ...`` (inputs), ``y...`` (outputs) or ``x...`` (states): built once per size,
    since analyses build thousands of small unnamed systems."""
    prefix = {"inputs": "u", "outputs": "y", "states": "x"}[kind]
    return tuple(f"{prefix}{i}" for i in range(size))


def diverging_quietly(loop: Lti) -> contextlib.AbstractContextManager:
    """A context in which stepping ``loop`` overflows silently when it is unstable (the
    caller refuses it; numpy's warnings only reached the terminal), and warns when not."""
    if loop.is_stable():
        return contextlib.nullcontext()
    return np.errstate(over="ignore", invalid="ignore")
