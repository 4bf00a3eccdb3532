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
from dataclasses import dataclass, replace

import numpy as np
from scipy import linalg

from sea_hinf.analysis.coupled import CoupledStability, assess_coupled_stability
from sea_hinf.analysis.passivity import (
    SIGN_TOLERANCE,
    PassivityResult,
    assess_passivity,
    driving_point_admittance,
)
from sea_hinf.analysis.safety import environment_class
from sea_hinf.baseline import BASELINE_SENSORS, build_baseline, compute_gains
from sea_hinf.errors import BaselineUnavailableError, InfeasibleError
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
    respond,
    youla_parameter,
)

MODES = ("passive", "coupled")
OBJECTIVES = ("weighted", "step")
DEFAULT_POLES = tuple(np.geomspace(1.0, 2e4, 24))
"""Basis poles, rad/s: 24 first-order terms per innovation from 1 rad/s to past the fastest
loop dynamics (the paper's designs reach 1e4 rad/s)."""
DEFAULT_GRID = (1e-3, 1e6, 400)
"""Frequency grid: lowest and highest rad/s and the number of log-spaced points."""
DEFAULT_MARGIN = 1e-3
"""``delta`` as a share of the reference dissipation. With 0 the optimum makes the port
lossless (``Re Y`` = 0 to rounding) over bands, and the environment class then finds
undamped walls that grow at 4e-5 1/s (k_des 300 N/m); the exact tests, not the margin,
certify the result."""
TIME_SAMPLES = 1201
"""Points of the step's time grid (over ``simulation.duration``)."""
RESONANCE_FACTOR = 3.0
"""Coupled mode: passivity is asked up to this factor times ``sqrt(k_max / m_L)``."""
MAX_ROUNDS = 10
DISTURBANCES = (1e-3, 1e-2)
"""Observer disturbances tried in turn, as shares of ``max_force``: a slow observer (small
share) gives innovations of the size of the signals, hence moderate coefficients (2e13 with
share 1 at k_des 3000 N/m, 3e10 with 1e-3), and the best designs: weighted norm 8.6, 10.1
and 13.0 and step error 54 %, 58 % and 62 % with shares 1e-3, 1e-2 and 1 at k_des 3000."""
CUT_FLOOR, CUT_CEILING = 1e-4, 1e8
"""Range, rad/s, in which a negative band is scanned for cutting planes."""
CUT_POINTS_PER_DECADE = 60
CUT_NEIGHBOURS = (0.99, 1.0, 1.01)
STEP_REGULARIZATION = 1e-4
"""Step objective: weight of the weighted norm added to the step error (see ``solve``)."""
STEP_REGULARIZATION_STRIDE = 4
"""Step objective: the weighted norm is bounded on every this-many-th grid frequency."""
"""Each dip found is added with these multiples of its frequency."""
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
    disturbance
        The observer's force disturbance the kept design was found with, N.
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
    disturbance: float = 0.0

    @property
    def verified(self) -> bool:
        """True when the exact tests of the mode passed (passive: both)."""
        return self.coupled.stable and (self.passivity.passive or self.mode == "coupled")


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

    The defaults are meant for every spec: the observer is tried with each disturbance of
    :data:`DISTURBANCES` in turn (the pair only decides which controllers a finite basis
    reaches) and the first verified design is kept; the passivity-based baseline joins the
    basis when the sensors can realize it. Mode ``"coupled"`` falls back to the passive
    design (stable against every passive environment, so against the class too) when the
    relaxed problem's cutting planes do not settle.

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
        Controllers (same sensors) added to the search as basis elements, so that the
        result is never worse than them on the grid (the baseline is added by itself).
    margin
        ``delta``: share of the reference dissipation ``Re Y`` must keep (see above); raise
        it if the cutting planes keep finding dips between grid points.
    disturbance
        One observer force disturbance, N (:func:`sea_hinf.youla.build_observer`), in place
        of the list tried by default: to reproduce a design or to save time.

    Raises
    ------
    InfeasibleError
        No observer of the list gave a design that passes the exact test (the cone program
        had no solution, or the exact test still failed after ``max_rounds`` problems).
    """
    if mode not in MODES or objective not in OBJECTIVES:
        raise ValueError(f"mode must be one of {MODES} and objective one of {OBJECTIVES}")
    start = time.perf_counter()
    sensed = spec if sensors is None else _with_sensors(spec, sensors)
    seeds = (*seeds, *_baseline_seed(sensed))
    sizes = (disturbance,) if disturbance else [d * spec.sea.max_force for d in DISTURBANCES]
    reasons = []
    for attempt in (mode, "passive") if mode == "coupled" else (mode,):
        for size in sizes:
            try:
                design = _design_with(sensed, attempt, objective, poles, grid, seeds, margin,
                                      max_rounds, size)  # fmt: skip
            except InfeasibleError as error:
                reasons.append(f"{attempt}, observer disturbance {size:.3g}: {error.args[0]}")
                continue
            return replace(design, mode=mode, total_time=time.perf_counter() - start)
    raise InfeasibleError(
        f"no {mode} design passed the exact tests ({'; '.join(reasons)})",
        "try objective 'weighted' (the step's force limit may be out of reach), or raise "
        "synthesis margin",
    )


def _design_with(
    sensed: Spec,
    mode: str,
    objective: str,
    poles: Sequence[float],
    grid: tuple[float, float, int],
    seeds: Sequence[Lti],
    margin: float,
    max_rounds: int,
    disturbance: float,
) -> PassiveDesign:
    """One observer's design: cone programs and cutting planes until the exact test passes."""
    start = time.perf_counter()
    sensors = tuple(sensed.weights.sense_names())
    observer = build_observer(sensed, disturbance=disturbance)
    basis = build_basis(observer, poles) + tuple(youla_parameter(observer, k) for k in seeds)
    problem = _Problem.build(sensed, observer, basis, objective, margin)
    environment = environment_class(sensed.environment)
    omega = np.geomspace(*grid[:2], int(grid[2]))
    limit = np.inf
    if mode == "coupled":  # Re Y >= delta only where the class can resonate with the link
        stiffest = environment.stiffness[1] / sensed.sea.link_mass
        limit = RESONANCE_FACTOR * np.sqrt(max(stiffest, 1.0))
    passive = omega[omega <= limit]
    solver_time = 0.0
    rounds = 0
    while rounds < max_rounds:
        rounds += 1
        coefficients, seconds = problem.solve(omega, passive)
        solver_time += seconds
        controller = realize_controller(observer, basis, coefficients)
        evaluation = evaluate_controller(sensed, controller, sensors)
        if not evaluation.loop.is_stable():  # rounding: the parametrization is stable
            raise InfeasibleError("the realized loop is unstable (rounding)", "")
        passivity = assess_passivity(evaluation.loop)
        coupled = assess_coupled_stability(evaluation.loop, environment)
        if coupled.stable and (passivity.passive or mode == "coupled"):
            break
        cuts = _cuts(evaluation.loop, passivity, coupled, limit)
        if np.all(np.isin(cuts, passive)):
            raise InfeasibleError("the cutting planes found no new frequency", "")
        passive = np.union1d(passive, cuts)
        omega = np.union1d(omega, cuts) if mode == "passive" else omega
    else:
        raise InfeasibleError(f"the exact test still fails after {max_rounds} rounds", "")
    closed = build_generalized_plant(sensed).close(controller)
    if not closed.is_stable():
        raise InfeasibleError("the weighted loop is unstable (rounding)", "")
    return PassiveDesign(
        controller=controller,
        sensors=sensors,
        mode=mode,
        objective=objective,
        passivity=passivity,
        coupled=coupled,
        weighted_norm=hinf_norm(closed),
        evaluation=evaluation,
        rounds=rounds,
        solver_time=solver_time,
        total_time=time.perf_counter() - start,
        grid_points=len(passive),
        disturbance=disturbance,
    )


def _baseline_seed(spec: Spec) -> tuple[Lti, ...]:
    """The passivity-based baseline, padded to the spec's sensors, when they can realize it."""
    names = tuple(f"y_{n}" for n in spec.weights.sense_names())
    if not set(BASELINE_SENSORS) <= set(spec.weights.sense_names()):
        return ()
    try:
        baseline = build_baseline(compute_gains(spec), spec.sea.spring_stiffness)
    except BaselineUnavailableError:
        return ()
    D = np.array([[baseline.D[0, baseline.inputs.index(n)] if n in baseline.inputs else 0.0
                   for n in names]])  # fmt: skip
    return (Lti(np.zeros((0, 0)), np.zeros((0, len(names))), np.zeros((1, 0)), D, names, ("u",)),)


def _with_sensors(spec: Spec, sensors: Sequence[str]) -> Spec:
    """The same spec measuring other signals (e.g. the baseline's, for a fair comparison)."""
    data = spec.model_dump()
    data["weights"]["sense"] = list(sensors)
    noise = data["synthesis"]["sensor_noise"]
    if isinstance(noise, list):  # one value per sensor no longer fits: keep the smallest
        data["synthesis"]["sensor_noise"] = min(noise)
    return Spec.model_validate(data)


def _cuts(
    loop: Lti, passivity: PassivityResult, coupled: CoupledStability, top: float
) -> np.ndarray:
    """Frequencies to add to the passivity grid: where an exact test found it broken.

    The frequencies at which a wall of the class destabilizes the loop (in passive mode
    these are rounded zeros of ``Re Y``, a lossless port), with neighbours; and, when the
    test is failed otherwise, the dips of ``Re Y`` up to ``top`` rad/s: each negative band
    is scanned densely (:data:`CUT_POINTS_PER_DECADE`) and its local minima of
    ``Re Y / |Y|`` below the exact test's tolerance are added with their neighbours (the
    test's own points only mark where to look).
    """
    stiffest = coupled.environment.stiffness[1]
    lines = [ln.frequency for ln in coupled.lines if ln.limit <= stiffest and ln.frequency > 0]
    points = [np.array(lines) * f for f in (0.97, 1.0, 1.03)]
    if not passivity.passive and (not lines or np.isinf(top)):
        admittance = driving_point_admittance(loop)
        points.append(np.array([passivity.at_frequency]))
        for low, high in passivity.negative_bands:
            low, high = max(low, CUT_FLOOR), min(10.0 * high, CUT_CEILING, top)
            if low >= high:
                continue
            count = max(16, int(CUT_POINTS_PER_DECADE * np.log10(high / low)))
            scan = np.geomspace(low, high, count)
            response = respond(admittance, scan)[:, 0, 0]
            ratio = response.real / np.maximum(np.abs(response), np.finfo(float).tiny)
            dip = (ratio < -SIGN_TOLERANCE) & (ratio <= np.roll(ratio, 1))
            dip &= ratio <= np.roll(ratio, -1)
            found = scan[dip]
            points.append(np.concatenate([found * f for f in CUT_NEIGHBOURS]) if found.size
                          else np.geomspace(low, high, 7)[1:-1])  # fmt: skip
    points = np.concatenate(points)
    return points[(points > 0) & (points <= top)]  # at w = 0, Re Y = 0 for every stiffness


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
        n = len(self.scale)
        extra = 1 if self.objective == "weighted" else 2
        offset, terms = self.physical.freqresp(passive, ["link_velocity"], ["F_ext"])
        floor = self.margin * _reference_dissipation(self.spec, passive)
        size = np.abs(offset[:, 0, 0])
        real = (terms[:, :, 0, 0].real * self.scale[:, None]).T  # (w, n)
        bound = offset[:, 0, 0].real - floor + PASSIVITY_TOLERANCE * size
        blocks = [(_pad(-real / size[:, None], extra), bound / size)]  # non-negative cone
        grid = omega if self.objective == "weighted" else omega[::STEP_REGULARIZATION_STRIDE]
        z0, zt = self.weighted.freqresp(grid, self.performance, self.exogenous)
        flat0 = z0.reshape(len(grid), -1)
        flat = zt.reshape(n, len(grid), -1) * self.scale[:, None, None]
        G = np.concatenate([flat.real, flat.imag], axis=2).transpose(1, 2, 0)  # (w, r, n)
        h = np.concatenate([flat0.real, flat0.imag], axis=1)  # (w, r)
        top = np.zeros((len(grid), 1, n + extra))
        top[:, 0, n] = -1.0  # ||h + G p|| <= t_w
        soc = np.concatenate([top, -np.concatenate([G, np.zeros((*G.shape[:2], extra))], 2)], 1)
        soc_b = np.concatenate([np.zeros((len(grid), 1)), h], axis=1)
        cones = [(soc.reshape(-1, n + extra), soc_b.ravel(), len(grid), h.shape[1] + 1)]
        cost = (1.0,)
        if self.objective == "step":
            rows, terms_t, deflection = self.step
            half = len(rows) // 2
            error = _pad(terms_t[:half] / deflection, extra)
            error[:, -1] = -1.0
            flipped = _pad(-terms_t[:half] / deflection, extra)
            flipped[:, -1] = -1.0
            force = _pad(terms_t[half:] / self.spec.sea.max_force, extra)
            limit = rows[half:] / self.spec.sea.max_force
            blocks += [
                (error, -rows[:half] / deflection),  # error <= t_s
                (flipped, rows[:half] / deflection),  # -error <= t_s
                (force, 1.0 - limit),  # |u| <= max_force
                (-force, 1.0 + limit),
            ]
            cost = (STEP_REGULARIZATION, 1.0)
        coefficients, seconds = solve_cones(blocks, cones, cost)
        return coefficients * self.scale, seconds


def _pad(rows: np.ndarray, extra: int) -> np.ndarray:
    """``rows`` with ``extra`` zero columns (the epigraph variables)."""
    return np.hstack([rows, np.zeros((rows.shape[0], extra))])


def solve_cones(
    blocks: Sequence[tuple[np.ndarray, np.ndarray]],
    cones: Sequence[tuple[np.ndarray, np.ndarray, int, int]],
    cost: Sequence[float] = (1.0,),
) -> tuple[np.ndarray, float]:
    """Minimize ``cost`` over the last variables subject to linear rows and second-order cones.

    ``blocks``: ``(A, b)`` with ``A x <= b``; ``cones``: ``(A, b, count, dimension)``, ``count``
    cones of ``dimension`` rows each with ``b - A x`` in the cone. The first variables are
    the coefficients, the last ``len(cost)`` the epigraph variables. Returns the coefficients
    and the solver's seconds.
    """
    import clarabel  # the optional dependency: loaded only when a design is solved
    from scipy import sparse

    extra = len(cost)
    A = np.vstack([a for a, _ in blocks] + [a for a, _, _, _ in cones])
    b = np.concatenate([v for _, v in blocks] + [v for _, v, _, _ in cones])
    # Whiten the coefficients (q = T p with A_q T orthonormal): the basis' responses are
    # nearly collinear, and without this Clarabel stalled on the noise-free problem.
    _, sigma, vt = linalg.svd(A[:, :-extra], full_matrices=False, lapack_driver="gesvd")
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
    if solution.status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
        raise InfeasibleError(
            f"the convex design problem was not solved ({solution.status})",
            "loosen the force limit, widen the basis or lower the passivity margin",
        )
    return T @ np.asarray(solution.x[:-extra]), float(solution.solve_time)


def _reference_dissipation(spec: Spec, omega: np.ndarray) -> np.ndarray:
    """``min(Re Y_des, Re Y_open)``: the target's and the uncontrolled SEA's ``Re Y(jw)``."""
    desired = build_desired(spec).freqresp(omega)[:, 0, 0] * 1j * omega
    sea = build_sea(spec.sea).select(outputs=["link_velocity"], inputs=["F_ext"])
    return np.minimum(desired.real, sea.freqresp(omega)[:, 0, 0].real)


def _desired_step(desired: Lti, time_grid: np.ndarray) -> np.ndarray:
    settings = Simulation(duration=float(time_grid[-1]), samples=len(time_grid))
    return simulate_step(desired, settings).outputs[:, 0]
