"""The best-matching controller that is safe to touch: passive, or coupled-stable for a class.

Every stabilizing controller is the observer controller of :mod:`sea_hinf.youla` closed by a
stable Youla parameter ``Q = sum_i q_i Q_i`` on a fixed basis, and every closed-loop map is
affine in ``q`` (Boyd and Barratt, *Linear Controller Design: Limits of Performance*, 1991).
On a frequency grid ``w_k`` and a time grid ``t_k`` this makes the design a second-order
cone program:

- objective ``"weighted"``: minimize ``t`` with ``||T_zw(j w_k)||_F <= t``, the generalized
  plant's weighted channels (Fig. 4, noise inputs included; the Frobenius norm bounds the
  largest singular value from above, and the noise columns are tiny, so ``t`` is close to
  the H-infinity norm verified afterwards with SLICOT AB13DD);
- objective ``"step"``: minimize the step's ``max_k |q(t_k) - q_des(t_k)|`` relative to the
  desired deflection (a linear program in ``q``);
  with ``|u(t_k)| <= max_force`` on the step;
- mode ``"passive"``: ``Re Y(j w_k) >= delta(w_k)`` at every grid frequency, ``Y`` the
  admittance F_ext -> link velocity, with ``delta`` a small share of the dissipation of two
  passive references (the target's own admittance and the uncontrolled SEA's), which keeps
  the constraint meaningful from DC, where ``Re Y = 0``, to high frequency, where it decays;
- mode ``"coupled"``: the same constraint only at frequencies where an environment of the
  spec's class can resonate with the link (up to ``sqrt(k_max / m_L)`` times a factor), for
  tracking close to the unconstrained design.

A grid can miss a dip between its points, so the grid answer is then decided exactly:
the exact positive-real test (:func:`sea_hinf.analysis.passivity.assess_passivity`) or the
exact stiffness boundary of the class (:func:`sea_hinf.analysis.coupled.assess_coupled_stability`)
returns the frequencies where the constraint fails, they are added to the grid (cutting
planes: J. E. Kelley, "The cutting-plane method for solving convex programs", Journal of
the SIAM 8(4), 703-712, 1960), and the problem is solved again, until the exact test passes.
The cone programs are solved by Clarabel (P. J. Goulart and Y. Chen, "Clarabel: an
interior-point solver for conic programs with quadratic objectives", arXiv:2405.12762, 2024)
through its own sparse interface, imported only here and only when a design is solved.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from sea_hinf.analysis.coupled import CoupledStability, assess_coupled_stability
from sea_hinf.analysis.passivity import PassivityResult, assess_passivity
from sea_hinf.analysis.safety import environment_class
from sea_hinf.errors import InfeasibleError
from sea_hinf.loop import Evaluation, evaluate_controller
from sea_hinf.lti import Lti
from sea_hinf.plant import (
    build_desired,
    build_generalized_plant,
    build_physical_loop_plant,
    build_sea,
)
from sea_hinf.settings import Simulation
from sea_hinf.simulate import simulate_step
from sea_hinf.spec import Spec
from sea_hinf.synthesis import hinf_norm
from sea_hinf.youla import (
    AffineMaps,
    Observer,
    build_affine_maps,
    build_basis,
    build_observer,
    realize_controller,
    youla_parameter,
)

MODES = ("passive", "coupled")
OBJECTIVES = ("weighted", "step")
DEFAULT_POLES = tuple(np.geomspace(1.0, 2e4, 24))
"""Basis poles, rad/s: 24 first-order terms per innovation from 1 rad/s to past the fastest
loop dynamics (the paper's designs reach 1e4 rad/s)."""
DEFAULT_GRID = (1e-1, 1e6, 400)
"""Frequency grid: lowest and highest rad/s and the number of log-spaced points."""
DEFAULT_MARGIN = 0.0
"""``delta`` as a share of the reference dissipation. 0 by default: with 1e-3 or 1e-2 the
cutting planes did not converge at k_des 300 N/m (not understood yet); the exact test, not
the margin, is what certifies the result."""
TIME_SAMPLES = 1201
"""Points of the step's time grid (over ``simulation.duration``)."""
RESONANCE_FACTOR = 3.0
"""Coupled mode: passivity is asked up to this factor times ``sqrt(k_max / m_L)``."""
MAX_ROUNDS = 10
PASSIVITY_TOLERANCE = 1e-10
"""Rounding allowance of the grid rows, relative to |Y| (a tenth of the exact test's)."""
WHITENING_CUTOFF = 1e-12
"""Directions of the coefficients whose constraint rows are this much smaller than the
largest (relative singular value) are dropped: they change no constraint."""


@dataclass(frozen=True)
class PassiveDesign:
    """A controller designed for contact, with its verdicts and the cost of getting it.

    Attributes
    ----------
    controller
        ``u = K y``, inputs ``y_<sensor>``, output ``u`` (the H-infinity controller's form).
    sensors
        The measured signals.
    mode, objective
        What was asked (see the module docstring).
    passivity
        The exact positive-real test of the loop's admittance.
    coupled
        Stability against the spec's environment class.
    weighted_norm
        H-infinity norm of the generalized closed loop (Fig. 4, noise inputs included) with
        this controller and these sensors, verified with SLICOT AB13DD.
    evaluation
        The step, as for every other controller (:func:`sea_hinf.loop.evaluate_controller`).
    rounds
        Convex problems solved (1 + cutting-plane rounds).
    solver_time, total_time
        Seconds in the cone solver (all rounds) and in the whole design.
    grid_points
        Frequencies constrained in the last round.
    """

    controller: Lti
    sensors: tuple[str, ...]
    mode: str
    objective: str
    passivity: PassivityResult
    coupled: CoupledStability
    weighted_norm: float
    evaluation: Evaluation
    rounds: int
    solver_time: float
    total_time: float
    grid_points: int

    @property
    def verified(self) -> bool:
        """True when the exact test of the mode passed."""
        return self.passivity.passive if self.mode == "passive" else self.coupled.stable


def design_passive(
    spec: Spec,
    mode: str = "passive",
    objective: str = "weighted",
    poles: Sequence[float] = DEFAULT_POLES,
    grid: tuple[float, float, int] = DEFAULT_GRID,
    sensors: Sequence[str] | None = None,
    seeds: Sequence[Lti] = (),
    margin: float = DEFAULT_MARGIN,
    max_rounds: int = MAX_ROUNDS,
    disturbance: float | None = None,
) -> PassiveDesign:
    """Design the best-matching passive (or class-coupled-stable) controller of a spec.

    Parameters
    ----------
    mode
        ``"passive"``: positive-real admittance, stable against every passive environment;
        ``"coupled"``: stable against the spec's ``environment`` class only (cheaper).
    objective
        ``"weighted"``: the weighted H-infinity matching norm of Fig. 4; ``"step"``: the
        step's max tracking error (the paper's Figs. 5 to 8), when the weighted norm alone
        does not track well enough near the spring's stiffness.
    poles
        The basis' first-order poles, rad/s (see :func:`sea_hinf.youla.build_basis`).
    grid
        Initial frequency grid ``(low, high, points)``, rad/s; the cutting planes add to it.
    sensors
        Measured signals; default the spec's ``weights.sense``.
    seeds
        Controllers (same sensors) added to the search as basis elements, e.g. the
        passivity-based baseline, so that the result is never worse than them on the grid.
    margin
        ``delta``: share of the reference dissipation ``Re Y`` must keep (see above).
    disturbance
        The observer's force disturbance, N (:func:`sea_hinf.youla.build_observer`); near
        the spring's stiffness a small one (0.11 N at k_des 3000) reaches far better designs.

    Raises
    ------
    InfeasibleError
        The cone program has no solution, or the exact test still fails after
        ``max_rounds`` problems.
    """
    if mode not in MODES or objective not in OBJECTIVES:
        raise ValueError(f"mode must be one of {MODES} and objective one of {OBJECTIVES}")
    start = time.perf_counter()
    sensed = spec if sensors is None else _with_sensors(spec, sensors)
    sensors = tuple(sensed.weights.sense_names())
    observer = build_observer(sensed, disturbance=disturbance)
    basis = build_basis(observer, poles) + tuple(youla_parameter(observer, k) for k in seeds)
    problem = _Problem.build(sensed, observer, basis, objective, margin)
    environment = environment_class(spec.environment)
    omega = np.geomspace(*grid[:2], int(grid[2]))
    if mode == "coupled":
        stiffest = environment.stiffness[1] / spec.sea.link_mass
        omega = omega[omega <= RESONANCE_FACTOR * np.sqrt(max(stiffest, 1.0))]
    solver_time = 0.0
    rounds = 0
    while rounds < max_rounds:
        rounds += 1
        coefficients, seconds = problem.solve(omega)
        solver_time += seconds
        controller = realize_controller(observer, basis, coefficients)
        evaluation = evaluate_controller(sensed, controller, sensors)
        passivity = assess_passivity(evaluation.loop)
        coupled = (
            None if mode == "passive" else assess_coupled_stability(evaluation.loop, environment)
        )
        cuts = _cuts(passivity, coupled, mode)
        if cuts.size == 0:
            break
        omega = np.union1d(omega, cuts)
    if cuts.size:
        raise InfeasibleError(
            f"the {mode} design still fails the exact test after {max_rounds} rounds",
            "raise synthesis margin or the number of rounds",
        )
    coupled = coupled or assess_coupled_stability(evaluation.loop, environment)
    weighted = hinf_norm(build_generalized_plant(sensed).close(controller))
    return PassiveDesign(
        controller=controller,
        sensors=sensors,
        mode=mode,
        objective=objective,
        passivity=passivity,
        coupled=coupled,
        weighted_norm=weighted,
        evaluation=evaluation,
        rounds=rounds,
        solver_time=solver_time,
        total_time=time.perf_counter() - start,
        grid_points=len(omega),
    )


def _with_sensors(spec: Spec, sensors: Sequence[str]) -> Spec:
    """The same spec measuring other signals (e.g. the baseline's, for a fair comparison)."""
    data = spec.model_dump()
    data["weights"]["sense"] = list(sensors)
    noise = data["synthesis"]["sensor_noise"]
    if isinstance(noise, list):  # one value per sensor no longer fits: keep the smallest
        data["synthesis"]["sensor_noise"] = min(noise)
    return Spec.model_validate(data)


def _cuts(passivity: PassivityResult, coupled: CoupledStability | None, mode: str) -> np.ndarray:
    """Frequencies to add to the grid: where the exact test found the constraint broken."""
    if mode == "passive":
        if passivity.passive:
            return np.array([])
        points = [passivity.at_frequency]
        for low, high in passivity.negative_bands:
            high = min(high, 1e3 * max(low, 1e-3))
            points.extend(np.geomspace(max(low, 1e-3), high, 7)[1:-1])
        points = np.array(points)
        return points[points > 0]  # at w = 0, Re Y = 0 for every finite stiffness
    if coupled.stable:
        return np.array([])
    limit = coupled.environment.stiffness[1]
    frequencies = [ln.frequency for ln in coupled.lines if ln.limit <= limit and ln.frequency > 0]
    return np.concatenate([np.array(frequencies) * f for f in (0.97, 1.0, 1.03)])


@dataclass
class _Problem:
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

    @classmethod
    def build(
        cls, spec: Spec, observer: Observer, basis: Sequence[Lti], objective: str, margin: float
    ) -> _Problem:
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
            rows = np.concatenate([offset[:, 0] - q_des, offset[:, 1]])
            terms_t = np.concatenate([responses[:, :, 0], responses[:, :, 1]], axis=1)
            step = (rows, terms_t.T * scale, deflection)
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
        )

    def solve(self, omega: np.ndarray) -> tuple[np.ndarray, float]:
        """Return the coefficients solving the program on ``omega``, and the solver's seconds.

        Variables ``x = [q / scale, t]``; Clarabel's form ``A x + s = b``, ``s`` in a product
        of cones (non-negative orthant for the linear rows, one second-order cone per
        frequency for the weighted objective), minimizing ``t``.
        """
        n = len(self.scale)
        blocks: list[tuple[np.ndarray, np.ndarray]] = []  # (A rows, b), non-negative cone
        offset, terms = self.physical.freqresp(omega, ["link_velocity"], ["F_ext"])
        floor = self.margin * _reference_dissipation(self.spec, omega)
        size = np.abs(offset[:, 0, 0])
        real = (terms[:, :, 0, 0].real * self.scale[:, None]).T  # (w, n)
        bound = offset[:, 0, 0].real - floor + PASSIVITY_TOLERANCE * size
        blocks.append((-_column(real, 0.0) / size[:, None], bound / size))
        cones = []
        if self.objective == "weighted":
            z0, zt = self.weighted.freqresp(omega, self.performance, self.exogenous)
            flat0 = z0.reshape(len(omega), -1)
            flat = zt.reshape(n, len(omega), -1) * self.scale[:, None, None]
            G = np.concatenate([flat.real, flat.imag], axis=2).transpose(1, 2, 0)  # (w, r, n)
            h = np.concatenate([flat0.real, flat0.imag], axis=1)  # (w, r)
            top = np.zeros((len(omega), 1, n + 1))
            top[:, 0, n] = -1.0
            soc = np.concatenate([top, -np.concatenate([G, np.zeros((*G.shape[:2], 1))], 2)], 1)
            soc_b = np.concatenate([np.zeros((len(omega), 1)), h], axis=1)
            cones = [(soc.reshape(-1, n + 1), soc_b.ravel(), len(omega), h.shape[1] + 1)]
        else:
            rows, terms_t, deflection = self.step
            half = len(rows) // 2
            error = terms_t[:half] / deflection
            blocks += [
                (_column(error, -1.0), -rows[:half] / deflection),  # error <= goal
                (_column(-error, -1.0), rows[:half] / deflection),  # -error <= goal
            ]
            force = _column(terms_t[half:] / self.spec.sea.max_force, 0.0)
            limit = rows[half:] / self.spec.sea.max_force
            blocks += [(force, 1.0 - limit), (-force, 1.0 + limit)]
        coefficients, seconds = solve_cones(blocks, cones)
        return coefficients * self.scale, seconds


def _column(rows: np.ndarray, value: float) -> np.ndarray:
    """``rows`` with one more column (the coefficient of ``t``) equal to ``value``."""
    return np.hstack([rows, np.full((rows.shape[0], 1), value)])


def solve_cones(blocks, cones) -> tuple[np.ndarray, float]:
    """Minimize the last variable subject to the linear rows and second-order cones."""
    import clarabel  # the optional dependency: loaded only when a design is solved
    from scipy import sparse

    A = np.vstack([a for a, _ in blocks] + [a for a, _, _, _ in cones])
    b = np.concatenate([v for _, v in blocks] + [v for _, v, _, _ in cones])
    # Whiten the coefficients (q = T p with A_q T orthonormal): the basis' responses are
    # nearly collinear, and without this Clarabel stalled on the noise-free problem.
    _, sigma, vt = linalg.svd(A[:, :-1], full_matrices=False, lapack_driver="gesvd")
    keep = sigma > WHITENING_CUTOFF * sigma[0]
    T = vt[keep].T / sigma[keep]
    A = np.hstack([A[:, :-1] @ T, A[:, -1:]])
    size = T.shape[1] + 1
    kinds = [clarabel.NonnegativeConeT(sum(len(v) for _, v in blocks))]
    for _, _, count, dimension in cones:
        kinds += [clarabel.SecondOrderConeT(dimension)] * count
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    objective = np.zeros(size)
    objective[-1] = 1.0
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix((size, size)), objective, sparse.csc_matrix(A), b, kinds, settings
    )
    solution = solver.solve()
    if solution.status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
        raise InfeasibleError(
            f"the convex design problem was not solved ({solution.status})",
            "loosen the force limit, widen the basis or lower the passivity margin",
        )
    return T @ np.asarray(solution.x[:-1]), float(solution.solve_time)


def _reference_dissipation(spec: Spec, omega: np.ndarray) -> np.ndarray:
    """``min(Re Y_des, Re Y_open)``: the target's and the uncontrolled SEA's ``Re Y(jw)``."""
    desired = build_desired(spec).freqresp(omega)[:, 0, 0] * 1j * omega
    sea = build_sea(spec.sea).select(outputs=["link_velocity"], inputs=["F_ext"])
    return np.minimum(desired.real, sea.freqresp(omega)[:, 0, 0].real)


def _desired_step(desired: Lti, time_grid: np.ndarray) -> np.ndarray:
    settings = Simulation(duration=float(time_grid[-1]), samples=len(time_grid))
    return simulate_step(desired, settings).outputs[:, 0]
