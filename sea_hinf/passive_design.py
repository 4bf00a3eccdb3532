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

from sea_hinf.analysis.coupled import CoupledStability, assess_coupled_stability
from sea_hinf.analysis.passivity import (
    SIGN_TOLERANCE,
    PassivityResult,
    assess_passivity,
    driving_point_admittance,
)
from sea_hinf.analysis.safety import environment_class
from sea_hinf.analysis.uncertainty import BoxSafety, assess_box_safety, box_tolerances
from sea_hinf.box_stability import BoxRows
from sea_hinf.errors import InfeasibleError
from sea_hinf.loop import Evaluation, evaluate_controller
from sea_hinf.lti import Lti
from sea_hinf.passive_problem import Problem, baseline_seed, solve_cones
from sea_hinf.plant import build_generalized_plant
from sea_hinf.spec import Spec
from sea_hinf.synthesis import hinf_norm
from sea_hinf.youla import (
    build_basis,
    build_observer,
    realize_controller,
    youla_parameter,
)

__all__ = ["PassiveDesign", "design_passive", "solve_cones"]  # solve_cones: sea_hinf.schedule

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
RESONANCE_FACTOR = 3.0
"""Coupled mode: passivity is asked up to this factor times ``sqrt(k_max / m_L)``."""
MAX_ROUNDS = 15
"""Rounds of the exact tests' cutting planes (the box's and the margins' rounds are counted
apart, with the same cap): the environment designs of the paper's cases took 12 to 19 rounds
in all with the box rows, and failed at 10."""
DISTURBANCES = (1e-3, 1e-2)
"""Observer disturbances tried in turn, as shares of ``max_force``: a slow observer (small
share) gives innovations of the size of the signals, hence moderate coefficients (2e13 with
share 1 at k_des 3000 N/m, 3e10 with 1e-3), and the best designs: weighted norm 8.6, 10.1
and 13.0 and step error 54 %, 58 % and 62 % with shares 1e-3, 1e-2 and 1 at k_des 3000."""
MARGIN_GROWTH = 10.0
"""When the exact test fails only at frequencies already on the grid (the grid rows' rounding
allowance let a dip through), the margin grows by this factor for the next round; and when
every observer fails at the asked margin, they are tried again at this factor times it
(paper k_des 4500, weighted objective: at 1e-3 a dip at 203 rad/s, -1.6e-3 |Y|, came back
for 10 rounds; at 1e-2 the design passed in 4 rounds, gamma 16.40)."""
FORCE_TOLERANCE = 1e-3
"""Step objective: share by which the exact peak force may exceed ``max_force`` (the rows
bound it on samples only; a larger peak tightens them, see ``Problem.cut_force``)."""
CUT_FLOOR, CUT_CEILING = 1e-4, 1e8
"""Range, rad/s, in which a negative band is scanned for cutting planes."""
CUT_POINTS_PER_DECADE = 60
"""Density of the scan of each negative band for its dips."""
CUT_NEIGHBOURS = (0.99, 1.0, 1.01)
"""Each dip found is added with these multiples of its frequency."""
DIP_SCAN = (1e-2, 1e7, 4001)
"""The dense sample of ``Re Y`` each round: lowest, highest rad/s and points (444 a decade)."""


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
    box
        Stability and passivity of the same controller over a box of actuators (the spec's
        ``uncertainty``, else +-10 % on the masses and the spring): what the nominal
        verdicts do not promise (:func:`sea_hinf.analysis.uncertainty.assess_box_safety`).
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
    box: BoxSafety | None = None

    @property
    def verdicts(self) -> tuple[PassivityResult, CoupledStability]:
        """The exact tests of :attr:`evaluation`'s loop, for analyses that would run them
        again (:func:`sea_hinf.analysis.safety.assess_safety`)."""
        return self.passivity, self.coupled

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
        it if the cutting planes keep finding dips between grid points (when every observer
        fails at it, they are tried again at ``MARGIN_GROWTH`` times it).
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
    sensed = spec if sensors is None else spec.with_sensors(sensors)
    baseline, exact = baseline_seed(sensed)
    seeds = (*seeds, *baseline) if exact else tuple(seeds)
    sizes = (disturbance,) if disturbance else [d * spec.sea.max_force for d in DISTURBANCES]
    reasons = []
    tries = [
        (attempt, share, size)
        for attempt in ((mode, "passive") if mode == "coupled" else (mode,))
        for share in (margin, MARGIN_GROWTH * max(margin, DEFAULT_MARGIN))
        for size in sizes
    ]
    for attempt, share, size in tries:
        arguments = (sensed, attempt, objective, poles, grid, seeds, share, max_rounds, size)
        try:
            design = _design_with(*arguments)
        except InfeasibleError as error:
            reasons.append(
                f"{attempt}, margin {share:.3g}, observer disturbance {size:.3g}: {error.args[0]}"
            )
            continue
        if baseline and not exact and objective == "step":
            design = _reseeded(design, arguments, baseline)
        box = assess_box_safety(spec, design.controller)
        return replace(design, mode=mode, box=box, total_time=time.perf_counter() - start)
    raise InfeasibleError(
        f"no {mode} design passed the exact tests ({'; '.join(reasons)})",
        "try objective 'weighted' (the step's force limit may be out of reach)"
        if objective == "step"
        else "use mode 'coupled' (stable against the spec's environment class only)",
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
    problem = Problem.build(sensed, observer, basis, objective, margin, mode == "coupled",
                            box_tolerances(sensed))  # fmt: skip
    environment = environment_class(sensed.environment)
    omega = np.geomspace(*grid[:2], int(grid[2]))
    limit = np.inf
    if mode == "coupled":  # Re Y >= delta only where the class can resonate with the link
        stiffest = environment.stiffness[1] / sensed.sea.link_mass
        limit = RESONANCE_FACTOR * np.sqrt(max(stiffest, 1.0))
    passive = omega[omega <= limit]
    solver_time = 0.0
    rounds = row_rounds = 0  # row_rounds: those that only added box or margin rows
    while rounds - row_rounds < max_rounds:
        rounds += 1
        coefficients, seconds = problem.solve(omega, passive)
        solver_time += seconds
        controller = realize_controller(observer, basis, coefficients)
        evaluation = evaluate_controller(sensed, controller, sensors)
        if not evaluation.loop.is_stable():  # rounding: the parametrization is stable
            raise InfeasibleError("the realized loop is unstable (rounding)", "")
        peak = evaluation.metrics.peak_force
        if objective == "step" and peak > (1.0 + FORCE_TOLERANCE) * sensed.sea.max_force:
            problem.cut_force(coefficients, peak)
            continue
        unstable = problem.box.unstable(controller) if problem.box else []
        if unstable:  # unstable on an actuator of the box: the rows' broken frequencies join
            row_rounds += 1
            if row_rounds > max_rounds or not problem.box.cut(controller, unstable):
                raise InfeasibleError(_box_failure(problem.box, unstable), "")
            continue
        if problem.margins is not None and problem.margins.cut(controller):
            row_rounds += 1  # a margin broken between the cones' frequencies: they join
            if row_rounds > max_rounds:
                raise InfeasibleError("the margin requirements are still broken", "")
            continue
        dips = _sampled_dips(evaluation.loop) if mode == "passive" else np.zeros(0)
        if dips.size:  # a dense sample first: cheaper, and it catches what the exact test missed
            passive = np.union1d(passive, np.concatenate([dips * f for f in CUT_NEIGHBOURS]))
            continue
        passivity = assess_passivity(evaluation.loop)
        coupled = None  # the class test costs 5 to 10 passivity tests: only when it decides
        if passivity.passive or mode == "coupled":
            coupled = assess_coupled_stability(evaluation.loop, environment)
            if coupled.stable:
                break
        cuts = _cuts(evaluation.loop, passivity, coupled, limit)
        # the dips sit on the grid, or the port is positive real but lossless where a wall of
        # the class resonates with it (an undamped coupled pole): ask for more margin
        if np.all(np.isin(cuts, passive)) or passivity.passive:
            problem.margin = MARGIN_GROWTH * max(problem.margin, DEFAULT_MARGIN)
        passive = np.union1d(passive, cuts)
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


def _box_failure(box: BoxRows, unstable: list[int]) -> str:
    """Why the design is not stable over the box: the first actuator it fails on."""
    factors = ", ".join(f"{n} x{f:.3g}" for n, f in box.factors[unstable[0]].items())
    return f"unstable on {len(unstable)} actuators of the box ({factors}, ...)"


def _reseeded(design: PassiveDesign, arguments: tuple, baseline: tuple[Lti, ...]) -> PassiveDesign:
    """The step design again with the filtered baseline seed, when the baseline tracks better.

    Not in the first search: at k_des 300 N/m the seed's fast filter kept the cutting planes
    from settling (10 rounds), while without it the design beats the baseline anyway; at
    4500 the seed takes the step error from 95.1 % to 88.6 % (the baseline's: 89.3 %).
    """
    sensed, mode, objective, poles, grid, seeds, margin, max_rounds, size = arguments
    error = design.evaluation.metrics.max_tracking_error
    if error <= evaluate_controller(sensed, baseline[0]).metrics.max_tracking_error:
        return design
    try:
        again = _design_with(sensed, mode, objective, poles, grid, (*seeds, *baseline), margin,
                             max_rounds, size)  # fmt: skip
    except InfeasibleError:
        return design
    return again if again.evaluation.metrics.max_tracking_error < error else design


def _sampled_dips(loop: Lti) -> np.ndarray:
    """Local minima of ``Re Y / |Y|`` below the exact test's tolerance on a dense log grid.

    A guard beside the exact positive-real test, which passed main's k_des 300 N/m step
    design with ``Re Y = -0.062 |Y|`` at 204 rad/s (a dip 5 % wide: found by this grid,
    and by an independent modal-form evaluation in the tests).
    """
    scan = np.geomspace(*DIP_SCAN)
    response = driving_point_admittance(loop).scan_response(scan)[:, 0, 0]
    ratio = response.real / np.maximum(np.abs(response), np.finfo(float).tiny)
    dip = (ratio < -SIGN_TOLERANCE) & (ratio <= np.roll(ratio, 1)) & (ratio <= np.roll(ratio, -1))
    return scan[dip]


def _cuts(
    loop: Lti, passivity: PassivityResult, coupled: CoupledStability | None, top: float
) -> np.ndarray:
    """Frequencies to add to the passivity grid: where an exact test found it broken.

    The frequencies at which a wall of the class destabilizes the loop (in passive mode
    these are rounded zeros of ``Re Y``, a lossless port), with neighbours; and, when the
    test is failed otherwise, the dips of ``Re Y`` up to ``top`` rad/s: each negative band
    is scanned densely (:data:`CUT_POINTS_PER_DECADE`) and its local minima of
    ``Re Y / |Y|`` below the exact test's tolerance are added with their neighbours (the
    test's own points only mark where to look).
    """
    lines = []
    if coupled is not None:  # not run while the positive-real test fails
        stiffest = coupled.environment.stiffness[1]
        lines = [ln.frequency for ln in coupled.lines if ln.limit <= stiffest and ln.frequency > 0]
        if coupled.crossing is not None:  # the box sweep's pole on the axis
            lines.append(coupled.crossing_frequency)
    points = [np.array(lines) * f for f in (0.97, 1.0, 1.03)]
    if not passivity.passive and (not lines or np.isinf(top)):
        admittance = driving_point_admittance(loop)
        points.append(np.array([passivity.at_frequency]))
        for low, high in passivity.negative_bands:  # a band narrower than the neighbours' 1 %
            if 0 < low < high <= top:
                points.append(np.geomspace(low, high, 5))
        for low, high in passivity.negative_bands:
            low, high = max(low, CUT_FLOOR), min(10.0 * high, CUT_CEILING, top)
            if low >= high:
                continue
            count = max(16, int(CUT_POINTS_PER_DECADE * np.log10(high / low)))
            scan = np.geomspace(low, high, count)
            response = admittance.scan_response(scan)[:, 0, 0]
            ratio = response.real / np.maximum(np.abs(response), np.finfo(float).tiny)
            dip = (ratio < -SIGN_TOLERANCE) & (ratio <= np.roll(ratio, 1))
            dip &= ratio <= np.roll(ratio, -1)
            found = scan[dip]
            points.append(np.concatenate([found * f for f in CUT_NEIGHBOURS]) if found.size
                          else np.geomspace(low, high, 7)[1:-1])  # fmt: skip
    points = np.concatenate(points)
    return points[(points > 0) & (points <= top)]  # at w = 0, Re Y = 0 for every stiffness
