"""The cone program of the passive design: affine maps sampled on grids, solved by Clarabel.

:mod:`sea_hinf.passive_design` runs the cutting planes; this module builds, per grid, the
second-order cone program in the Youla coefficients (the weighted matching norm as one cone
per frequency, ``Re Y(j w_k) >= delta(w_k)`` and the step's error and force limit as linear
rows) and solves it with Clarabel (P. J. Goulart and Y. Chen, "Clarabel: an interior-point
solver for conic programs with quadratic objectives", arXiv:2405.12762, 2024) through its
own sparse interface, imported only when a design is solved; and the baseline's seed for
the basis (:func:`baseline_seed`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg

from sea_hinf.baseline import build_baseline, compute_gains
from sea_hinf.box_stability import BoxRows
from sea_hinf.errors import BaselineUnavailableError, InfeasibleError
from sea_hinf.loop import close_physical_loop
from sea_hinf.lti import Lti
from sea_hinf.margin_cones import MarginCones
from sea_hinf.plant import (
    build_desired,
    build_generalized_plant,
    build_physical_loop_plant,
    build_sea,
)
from sea_hinf.settings import Simulation
from sea_hinf.simulate import simulate_step
from sea_hinf.spec import Spec
from sea_hinf.spec_fields import SIGNAL_ROWS
from sea_hinf.youla import AffineMaps, Observer, build_affine_maps

TIME_SAMPLES = 1201
"""Points of the step's simulated time grid (over ``simulation.duration``)."""
STEP_ROWS = 200
"""Of those, the times the step's error and force rows are written at: geometrically spaced
(dense in the first milliseconds, where the transient and the force peak are, sparse in
the tail). The rows are most of the program: all 1201 took 2.5 s a solve at k_des 3000 N/m,
these (134 distinct) 0.4 s for the same optimum to 4 digits; the exact evaluation of the
realized loop on the spec's own grid decides the figure that is reported."""
PASSIVITY_TOLERANCE = 1e-10
"""Rounding allowance of the grid rows, relative to |Y| (a tenth of the exact test's)."""
WHITENING_CUTOFF = 1e-12
"""Directions of the coefficients whose constraint rows are this much smaller than the
largest (relative singular value) are dropped: they change no constraint."""
STEP_REGULARIZATION = 1e-4
"""Step objective: weight of the weighted norm added to the step error (see ``solve``)."""
DERIVATIVE_POLE = 2e4
"""rad/s: the filter of the baseline seed's velocity from sensed positions (the basis' top)."""
STATIC_TOLERANCE = 1e-3
"""Share by which the design's static compliance F_ext -> q may differ from the target's:
the static stiffness is a constraint (an environment design without it rendered 1912 N/m
for a 3000 N/m target, reached after 30 s, beyond the step's window)."""
STEP_REGULARIZATION_STRIDE = 4
"""Step objective: the weighted norm is bounded on every this-many-th grid frequency."""


@dataclass
class Problem:
    """The affine maps sampled once, and the cone program built from them per grid."""

    spec: Spec
    weighted: AffineMaps
    physical: AffineMaps
    objective: str
    margin: float
    scale: np.ndarray
    step: tuple[np.ndarray, np.ndarray, float] | None
    performance: tuple[str, ...]
    exogenous: tuple[str, ...]
    times: np.ndarray | None = None
    force_limit: float = 0.0
    cones: dict = field(default_factory=dict)
    static: tuple[float, np.ndarray, float] | None = None
    box: BoxRows | None = None
    margins: MarginCones | None = None

    @classmethod
    def build(
        cls,
        spec: Spec,
        observer: Observer,
        basis: Sequence[Lti],
        objective: str,
        margin: float,
        static: bool = False,
        box: dict[str, float] | None = None,
    ) -> Problem:
        """The maps sampled for ``spec``; ``static``: hold the static compliance to the
        target's (:data:`STATIC_TOLERANCE`), as the environment-class design does (a fully
        passive one near the spring found no design with it at k_des 4500 N/m); ``box``:
        the tolerances of the actuator box the design keeps stable on
        (:mod:`sea_hinf.box_stability`). The spec's margin requirements become cones
        (:mod:`sea_hinf.margin_cones`)."""
        plant = build_generalized_plant(spec)
        weighted = build_affine_maps(plant.system, observer, basis)
        sensors = spec.weights.sense_names()
        physical = build_affine_maps(build_physical_loop_plant(spec, sensors), observer, basis)
        probe = np.geomspace(1e-1, 1e5, 60)
        _, terms = weighted.freqresp(probe, plant.performance, plant.exogenous)
        scale = 1.0 / np.maximum(np.max(np.abs(terms), axis=(1, 2, 3)), 1e-300)
        step = None
        if objective == "step":
            settings = spec.simulation.model_copy(update={"samples": TIME_SAMPLES})
            offset, responses = physical.step(settings, ("link_position", "u"), "F_ext")
            desired = build_desired(spec)
            time_grid = np.linspace(0.0, settings.duration, TIME_SAMPLES)
            q_des = _desired_step(desired, time_grid) * settings.step
            deflection = abs(float(desired.dc_gain()[0, 0]) * settings.step)
            rows = np.stack([offset[:, 0] - q_des, offset[:, 1]])  # (2, n_t): error, force
            step = (rows, responses.transpose(2, 1, 0) * scale, deflection)  # (2, n_t, n_q)
        held = None
        if static and spec.target.matched_signal == "link_position":  # a stiffness at DC
            offset0, terms0 = physical.freqresp(np.zeros(1), ["link_position"], ["F_ext"])
            target = float(build_desired(spec).dc_gain()[0, 0])
            held = (offset0[0, 0, 0].real, terms0[:, 0, 0, 0].real * scale, target)
        return cls(
            spec,
            weighted,
            physical,
            objective,
            margin,
            scale,
            step,
            plant.performance,
            plant.exogenous,
            step_rows(TIME_SAMPLES, STEP_ROWS),
            spec.sea.max_force,
            static=held,
            box=BoxRows.build(spec, observer, tuple(basis), box) if box else None,
            margins=MarginCones.build(spec, observer, tuple(basis)),
        )

    def cut_force(self, coefficients: np.ndarray, peak: float) -> None:
        """Tighten the step's force rows after the realized loop's exact peak ``peak`` > limit.

        The sampled times where ``|u|`` exceeds the limit join the rows, and the rows' limit
        shrinks by ``max_force / peak``, for a peak between the simulated samples (seen at
        k_des 3000 N/m in coupled mode: 22.96 N against 22 N with all 1201 samples as rows).
        """
        rows, terms, _ = self.step
        force = rows[1] + terms[1] @ (coefficients / self.scale)
        self.times = np.union1d(self.times, np.flatnonzero(np.abs(force) > self.force_limit))
        self.force_limit *= self.spec.sea.max_force / peak

    def solve(self, omega: np.ndarray, passive: np.ndarray) -> tuple[np.ndarray, float]:
        """Return the coefficients solving the program, and the solver's seconds.

        ``omega``: the objective's frequencies; ``passive``: where ``Re Y >= delta`` is asked.
        Variables ``x = [q / scale, t_w]`` (weighted) or ``[q / scale, t_w, t_s]`` (step,
        minimizing ``t_s + STEP_REGULARIZATION t_w``: without the weighted term the step's
        linear program leaves the response after the step window free, and its vertex
        solutions reached weighted norms of 1e5 and loops unstable to rounding). Clarabel's
        form ``A x + s = b``, ``s`` in a product of cones (non-negative orthant for the linear
        rows, one second-order cone per frequency for the weighted norm).
        """
        extra = 1 if self.objective == "weighted" else 2
        offset, terms = self.physical.freqresp(passive, ["link_velocity"], ["F_ext"])
        floor = self.margin * _reference_dissipation(self.spec, passive)
        size = np.abs(offset[:, 0, 0])
        real = (terms[:, :, 0, 0].real * self.scale[:, None]).T  # (w, n)
        bound = offset[:, 0, 0].real - floor + PASSIVITY_TOLERANCE * size
        blocks = [(_pad(-real / size[:, None], extra), bound / size)]  # non-negative cone
        grid = omega if self.objective == "weighted" else omega[::STEP_REGULARIZATION_STRIDE]
        if grid.tobytes() not in self.cones:  # the objective's grid is the same every round
            self.cones = {grid.tobytes(): self._cones(grid, extra)}
        cones, factor = self.cones[grid.tobytes()]
        cost = (1.0,)
        if self.objective == "step":
            rows, terms, deflection = self.step
            rows, terms = rows[:, self.times], terms[:, self.times]
            error = _pad(terms[0] / deflection, extra)
            error[:, -1] = -1.0
            flipped = _pad(-terms[0] / deflection, extra)
            flipped[:, -1] = -1.0
            force = _pad(terms[1] / self.force_limit, extra)
            limit = rows[1] / self.force_limit
            blocks += [
                (error, -rows[0] / deflection),  # error <= t_s
                (flipped, rows[0] / deflection),  # -error <= t_s
                (force, 1.0 - limit),  # |u| <= max_force
                (-force, 1.0 + limit),
            ]
            cost = (STEP_REGULARIZATION, 1.0)
        if self.static is not None:  # the static compliance 1/k_des, within STATIC_TOLERANCE
            value, gains, target = self.static
            row = _pad(gains[None] / abs(target), extra)
            gap = (target - value) / abs(target)
            blocks += [(row, np.array([gap + STATIC_TOLERANCE])),
                       (-row, np.array([STATIC_TOLERANCE - gap]))]  # fmt: skip
        if self.box is not None:  # stable over the box of actuators (sea_hinf.box_stability)
            rows, bounds = self.box.rows(self.scale)
            blocks.append((_pad(rows, extra), bounds))
        if self.margins is not None:  # margins by construction (sea_hinf.margin_cones)
            shaped = self.margins.cones(self.scale, extra)
            n = len(self.scale)
            factor = np.linalg.qr(np.vstack([factor, *(a[:, :n] for a, _, _, _ in shaped)]),
                                  mode="r")  # fmt: skip
            cones = [*cones, *shaped]
        # a stalled iterate is kept: the exact tests, not the solver, decide (near the spring
        # Clarabel stalled on the step's linear rows at k_des 4500 N/m; on the rotary joint's
        # weighted design it stopped on numerical errors, its objective within 1e-4 of the
        # rounds around it, and on some OpenBLAS kernels every candidate failed so)
        coefficients, seconds = solve_cones(blocks, cones, cost, stalled=True, factor=factor)
        return coefficients * self.scale, seconds

    def _cones(self, grid: np.ndarray, extra: int) -> tuple[list, np.ndarray]:
        """The matching cones ``||h + G p|| <= t_w`` on ``grid``, and their triangular factor."""
        n = len(self.scale)
        z0, zt = self.weighted.freqresp(grid, self.performance, self.exogenous)
        flat0 = z0.reshape(len(grid), -1)
        flat = zt.reshape(n, len(grid), -1) * self.scale[:, None, None]
        G = np.concatenate([flat.real, flat.imag], axis=2).transpose(1, 2, 0)  # (w, r, n)
        h = np.concatenate([flat0.real, flat0.imag], axis=1)  # (w, r)
        top = np.zeros((len(grid), 1, n + extra))
        top[:, 0, n] = -1.0
        soc = np.concatenate([top, -np.concatenate([G, np.zeros((*G.shape[:2], extra))], 2)], 1)
        soc_b = np.concatenate([np.zeros((len(grid), 1)), h], axis=1)
        rows = soc.reshape(-1, n + extra)
        factor = np.linalg.qr(rows[:, :n], mode="r")
        return [(rows, soc_b.ravel(), len(grid), h.shape[1] + 1)], factor


def _pad(rows: np.ndarray, extra: int) -> np.ndarray:
    """``rows`` with ``extra`` zero columns (the epigraph variables)."""
    return np.hstack([rows, np.zeros((rows.shape[0], extra))])


def solve_cones(
    blocks: Sequence[tuple[np.ndarray, np.ndarray]],
    cones: Sequence[tuple[np.ndarray, np.ndarray, int, int]],
    cost: Sequence[float] = (1.0,),
    stalled: bool = False,
    factor: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """Minimize ``cost`` over the last variables subject to linear rows and second-order cones.

    ``blocks``: ``(A, b)`` with ``A x <= b``; ``cones``: ``(A, b, count, dimension)``, ``count``
    cones of ``dimension`` rows each with ``b - A x`` in the cone. The first variables are
    the coefficients, the last ``len(cost)`` the epigraph variables. Returns the coefficients
    and the solver's seconds. ``stalled``: also accept the finite iterate Clarabel stopped at
    for lack of progress or on a numerical failure (not proven optimal), for callers that
    verify the result exactly anyway.
    ``factor``: the triangular QR factor of the cones' coefficient columns, from a caller that
    solves the same cones again with other linear rows (it saves the QR of the tall part).
    """
    import clarabel  # the optional dependency: loaded only when a design is solved
    from scipy import sparse

    extra = len(cost)
    A = np.vstack([a for a, _ in blocks] + [a for a, _, _, _ in cones])
    b = np.concatenate([v for _, v in blocks] + [v for _, v, _, _ in cones])
    # Whiten the coefficients (q = T p with A_q T orthonormal): the basis' responses are
    # nearly collinear, and without this Clarabel stalled on the noise-free problem. The SVD
    # of the small triangular factor has the same singular values and vectors as that of
    # the tall matrix, at a fraction of the cost (0.7 s of each round before).
    rows = len(b) - sum(len(v) for _, v, _, _ in cones) if factor is not None else len(b)
    stacked = A[:rows, :-extra] if factor is None else np.vstack([factor, A[:rows, :-extra]])
    triangular = np.linalg.qr(stacked, mode="r")
    _, sigma, vt = linalg.svd(triangular, lapack_driver="gesvd")
    keep = sigma > WHITENING_CUTOFF * sigma[0]
    T = vt[keep].T / sigma[keep]
    A = np.hstack([A[:, :-extra] @ T, A[:, -extra:]])
    size = T.shape[1] + extra
    kinds = [clarabel.NonnegativeConeT(sum(len(v) for _, v in blocks))]
    for _, _, count, dimension in cones:
        kinds += [clarabel.SecondOrderConeT(dimension)] * count
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    objective = np.zeros(size)
    objective[-extra:] = cost
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix((size, size)), objective, sparse.csc_matrix(A), b, kinds, settings
    )
    solution = solver.solve()
    accepted = [clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved]
    if stalled and np.all(np.isfinite(solution.x)):
        accepted += [clarabel.SolverStatus.InsufficientProgress,
                     clarabel.SolverStatus.NumericalError]  # fmt: skip
    if solution.status not in accepted:
        raise InfeasibleError(
            f"the convex design problem was not solved ({solution.status})",
            "loosen the force limit, widen the basis or lower the passivity margin",
        )
    return T @ np.asarray(solution.x[:-extra]), float(solution.solve_time)


def _reference_dissipation(spec: Spec, omega: np.ndarray) -> np.ndarray:
    """``min(Re Y_des, Re Y_open)``: the target's and the uncontrolled SEA's ``Re Y(jw)``.

    Where the target itself is not passive (``Re Y_des < 0``: a third-order ``P_des`` of
    relative degree 3 above 253 rad/s in ``specs/k3000-third-order.yaml``) the SEA's alone:
    a negative floor let the grid rows ask for ``Re Y < 0``, and the cuts never settled.
    """
    desired = (build_desired(spec).freqresp(omega)[:, 0, 0] * 1j * omega).real
    sea = build_sea(spec.sea).select(outputs=["link_velocity"], inputs=["F_ext"])
    open_loop = sea.freqresp(omega)[:, 0, 0].real
    return np.maximum(np.where(desired > 0.0, np.minimum(desired, open_loop), open_loop), 0.0)


def baseline_seed(spec: Spec) -> tuple[tuple[Lti, ...], bool]:
    """The passivity-based baseline on the spec's sensors, when they can realize it.

    The baseline is a state feedback ``u = k_p x + k_v x'`` (positions and velocities). Its
    position part is taken from the sensors exactly, its velocity part as the derivative of
    the sensed positions filtered at :data:`DERIVATIVE_POLE` (``a s / (s + a)``), unless a
    velocity is measured. The seed is left out when the sensors span neither, or when the
    filtered controller does not stabilize the SEA (its Youla parameter would be unstable).
    Returns the seed (or none) and whether it is the baseline exactly.
    """
    try:
        baseline = build_baseline(compute_gains(spec), spec.sea.spring_stiffness)
    except BaselineUnavailableError:
        return (), False
    names = tuple(f"y_{n}" for n in spec.weights.sense_names())
    C2 = spec.weights.sense_matrix()
    state = baseline.D @ np.array([SIGNAL_ROWS[n[2:]] for n in baseline.inputs])  # (1, 4)
    static = _span(C2, state)
    if static is not None:
        return (Lti(np.zeros((0, 0)), np.zeros((0, len(names))), np.zeros((1, 0)), static,
                    names, ("u",)),), True  # fmt: skip
    positions = state * np.array([1.0, 0.0, 1.0, 0.0])
    rates = _span(C2, (state * np.array([0.0, 1.0, 0.0, 1.0]))[:, [1, 0, 3, 2]])
    fixed = _span(C2, positions)
    if rates is None or fixed is None:
        return (), False
    a = DERIVATIVE_POLE
    seed = Lti(-a * np.eye(1), a * rates, -a * np.eye(1), fixed + a * rates, names, ("u",))
    if not close_physical_loop(spec, seed).is_stable():
        return (), False
    return (seed,), False


def _span(rows: np.ndarray, target: np.ndarray) -> np.ndarray | None:
    """``c`` with ``c rows = target`` (1 x n_y), or None when ``target`` is not in their span."""
    c = np.linalg.lstsq(rows.T, target.ravel(), rcond=None)[0][None]
    return c if np.allclose(c @ rows, target, atol=1e-9 * np.abs(target).max()) else None


def step_rows(samples: int, count: int) -> np.ndarray:
    """Indices of ``count`` (about) geometrically spaced times of a ``samples``-point grid."""
    return np.unique(np.concatenate([[0], np.geomspace(1, samples - 1, count).round()])).astype(int)


def _desired_step(desired: Lti, time_grid: np.ndarray) -> np.ndarray:
    settings = Simulation(duration=float(time_grid[-1]), samples=len(time_grid))
    return simulate_step(desired, settings).outputs[:, 0]
