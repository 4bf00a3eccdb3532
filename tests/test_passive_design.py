"""The passive design: exactly positive real, stable, never worse than the baseline."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from scipy import linalg, signal

from sea_hinf.baseline import BASELINE_SENSORS, build_baseline, compute_gains
from sea_hinf.errors import InfeasibleError
from sea_hinf.loading import load_spec
from sea_hinf.loop import evaluate_controller
from sea_hinf.passive_design import (
    DISTURBANCES,
    FORCE_TOLERANCE,
    PassiveDesign,
    design_passive,
)
from sea_hinf.passive_problem import _reference_dissipation, baseline_seed
from sea_hinf.plant import build_generalized_plant, build_sea
from sea_hinf.reproducible import single_threaded_blas
from sea_hinf.spec import Spec
from sea_hinf.spec_fields import SIGNAL_ROWS
from sea_hinf.synthesis import hinf_norm
from tests.conftest import SPECS, paper_spec, spec_with

SPEC_FILES = (
    "paper-k300",
    "paper-k3000",
    "paper-k4500",
    "k3000-link-position",
    "k3000-deflection-and-motor",
    "rotary-harmonic-drive",
    "k3000-third-order",
)


@cache
def passive_design(k_des: int, objective: str = "step", mode: str = "passive") -> PassiveDesign:
    """One design per case, objective and mode, computed once per test session.

    The first observer of the default list only (the one the defaults keep on these cases),
    and the step objective (3 cutting-plane rounds at k_des 300 against 7 for the weighted
    one), to keep ``make test`` short; the oracle tests run the full defaults.
    """
    spec = paper_spec(k_des)
    disturbance = DISTURBANCES[0] * spec.sea.max_force
    return design_passive(spec, mode=mode, objective=objective, disturbance=disturbance)


@cache
def baseline_figures(k_des: int) -> tuple[float, float]:
    """The baseline's weighted norm (on the plant with its own sensors) and step error."""
    spec = paper_spec(k_des)
    controller = build_baseline(compute_gains(spec), spec.sea.spring_stiffness)
    plant = build_generalized_plant(spec_with(k_des, weights={"sense": list(BASELINE_SENSORS)}))
    step = evaluate_controller(spec, controller, BASELINE_SENSORS).metrics.max_tracking_error
    return hinf_norm(plant.close(controller)), step


def assert_verified(design: PassiveDesign) -> None:
    """The exact tests of the mode pass, and the loop is stable."""
    assert design.verified and design.evaluation.loop.is_stable()
    assert design.coupled.stable
    if design.mode == "passive":
        assert design.passivity.passive and design.passivity.stable


def closed_by_hand(spec: Spec, design: PassiveDesign) -> dict[str, float]:
    """An oracle independent of the design's own evaluation: the loop closed by hand.

    The SEA's matrices closed by ``u = K y`` from the controller's matrices, the step
    simulated by scipy's ``lsim`` on a 10 us grid against ``P_des`` from its polynomials, and
    on from the run's end on a 1 ms grid for ten of the slowest pole's time constants (the
    error counts over all time, as the design's metric does), the admittance's
    ``Re Y / |Y|`` on 20001 frequencies from the modal form.
    """
    K, sea = design.controller, build_sea(spec.sea)
    A, Bu, Bf = sea.A, sea.B[:, :1], sea.B[:, 1:]
    C2 = np.array([SIGNAL_ROWS[name[2:]] for name in K.inputs])
    Acl = np.block([[A + Bu @ K.D @ C2, Bu @ K.C], [K.B @ C2, K.A]])
    Bcl = np.vstack([Bf, np.zeros((K.order, 1))])
    rows = np.zeros((3, len(Acl)))
    rows[0, 2], rows[2, 3] = 1.0, 1.0  # q, q'
    rows[1] = np.hstack([K.D @ C2, K.C])  # u
    t = np.linspace(0.0, spec.simulation.duration, int(spec.simulation.duration / 1e-5) + 1)
    force = spec.simulation.step * np.ones_like(t)
    loop = (Acl, Bcl, rows, np.zeros((3, 1)))
    _, y, x = signal.lsim(loop, force, t)
    num, den = spec.target.transfer_function().coefficients()
    _, q_des, x_des = signal.lsim((num, den), force, t)
    poles, modes = linalg.eig(Acl)
    late = np.arange(0.0, min(10.0 / -poles.real.max(), 200.0), 1e-3)
    held = spec.simulation.step * np.ones_like(late)
    _, y_late, _ = signal.lsim(loop, held, late, X0=x[-1])
    _, q_late, _ = signal.lsim((num, den), held, late, X0=np.atleast_1d(x_des[-1]))
    w = np.geomspace(1e-2, 1e7, 20001)
    left, right = rows[2] @ modes, linalg.solve(modes, Bcl)[:, 0]
    Y = (left * right / (1j * w[:, None] - poles)).sum(axis=1)
    return {
        "error": max(np.max(np.abs(y[:, 0] - q_des)), np.max(np.abs(y_late[:, 0] - q_late)))
        / abs(force[0] * num[-1] / den[-1]),
        "peak_force": np.max(np.abs(y[:, 1])),
        "growth": poles.real.max(),
        "dissipation": np.min(Y.real / np.abs(Y)),
    }


def assert_agrees_with_the_hand_closed_loop(spec: Spec, design: PassiveDesign) -> None:
    oracle = closed_by_hand(spec, design)
    assert oracle["growth"] < 0.0
    assert oracle["dissipation"] > -1e-9 or design.mode == "coupled"  # coupled: class only
    assert oracle["peak_force"] <= spec.sea.max_force * (1.0 + FORCE_TOLERANCE)
    metrics = design.evaluation.metrics
    # 2 %: the coupled k_des 3000 step design's fast transient reads 0.971 % on the spec's
    # 100 us step grid against 0.987 % here on 10 us (the passive designs agree to 0.2 %)
    assert oracle["error"] == pytest.approx(metrics.max_tracking_error, rel=2e-2)
    assert oracle["peak_force"] == pytest.approx(metrics.peak_force, rel=1e-3)


def test_passive_design_passes_the_exact_positive_real_test():
    assert_verified(passive_design(300))


def test_passive_design_agrees_with_the_loop_closed_by_hand():
    assert_agrees_with_the_hand_closed_loop(paper_spec(300), passive_design(300))


def test_passivity_floor_is_never_negative():
    """A target that is not passive itself (third order: Re Y_des < 0 above 253 rad/s) gave a
    negative floor, the grid rows asked for Re Y < 0 and the cuts never settled."""
    spec = load_spec(SPECS / "k3000-third-order.yaml")
    assert np.all(_reference_dissipation(spec, np.geomspace(1e-3, 1e6, 400)) >= 0.0)


@pytest.mark.parametrize("k_des", [300, 4500])
def test_baseline_is_seeded_on_the_papers_position_sensors(k_des):
    """The baseline measures the motor velocity; on positions its seed differentiates them."""
    spec = paper_spec(k_des)
    (seed,), exact = baseline_seed(spec)
    assert not exact
    error = evaluate_controller(spec, seed).metrics.max_tracking_error
    assert error == pytest.approx(baseline_figures(k_des)[1], rel=5e-2)  # the filter: 3 %


def test_step_objective_beats_the_baseline_step_error():
    """The step objective at k_des 300 (it ran out of cutting-plane rounds before)."""
    design = passive_design(300)
    assert design.evaluation.metrics.max_tracking_error <= baseline_figures(300)[1]


def test_controller_has_the_form_of_the_hinf_controller():
    controller = passive_design(300).controller
    assert controller.inputs == ("y_motor_position", "y_link_position")
    assert controller.outputs == ("u",)


def test_verified_norm_agrees_with_an_independent_recomputation():
    design = passive_design(300)
    again = hinf_norm(build_generalized_plant(paper_spec(300)).close(design.controller))
    assert again == pytest.approx(design.weighted_norm, rel=1e-9)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"mode": "wall"}, "mode must be one of"),
        ({"objective": "fast"}, "objective one of"),
    ],
)
def test_bad_arguments(arguments, message):
    with pytest.raises(ValueError, match=message):
        design_passive(paper_spec(300), **arguments)


@pytest.mark.oracle
@pytest.mark.parametrize("mode", ["passive", "coupled"])
@pytest.mark.parametrize("objective", ["weighted", "step"])
@pytest.mark.parametrize("name", SPEC_FILES)
def test_defaults_verify_every_example(name, objective, mode):
    """design_passive(spec, mode, objective) with nothing else, BLAS on one thread as synth
    runs it: verified on every example, but for the rotary harmonic-drive joint's step
    objective, which fails over the box with the actuator named (README, "Passive
    designs": one of its 27 actuators still unstable after the rounds)."""
    spec = load_spec(SPECS / f"{name}.yaml")
    design = single_threaded_blas(design_passive)
    if (name, objective) == ("rotary-harmonic-drive", "step"):
        with pytest.raises(InfeasibleError, match="actuators of the box"):
            design(spec, mode, objective)
        return
    assert_verified(design(spec, mode, objective))


@pytest.mark.oracle
@pytest.mark.parametrize("k_des", [300, 3000])
def test_weighted_objective_is_never_worse_than_the_baseline(k_des):
    design = design_passive(paper_spec(k_des))
    assert_verified(design)
    assert design.weighted_norm <= baseline_figures(k_des)[0]


# Not at 4500 N/m (README, "Passive designs"): 94.8 % against the baseline's 89.3 %. The
# baseline's seed is passive and stable on all 27 actuators of the box, but the box rows, a
# sufficient condition, exclude it (its Re(M dP) reaches 8 on 18 of the 26 perturbed ones).
@pytest.mark.oracle
@pytest.mark.parametrize("k_des", [300, 3000])
def test_step_objective_reaches_the_baseline_step_error(k_des):
    design = design_passive(paper_spec(k_des), objective="step")
    assert_verified(design)
    assert design.evaluation.metrics.max_tracking_error <= baseline_figures(k_des)[1]


@pytest.mark.oracle
@pytest.mark.parametrize("k_des", [300, 3000])
def test_with_the_baselines_sensors_the_weighted_norm_is_never_worse(k_des):
    """The baseline is in the searched set when its sensors are measured."""
    spec = spec_with(k_des, weights={"sense": list(BASELINE_SENSORS)})
    design = design_passive(spec)
    assert_verified(design)
    assert design.weighted_norm <= baseline_figures(k_des)[0] * (1 + 1e-6)


@pytest.mark.oracle
@pytest.mark.parametrize(
    ("k_des", "mode", "damping"),
    [(3000, "coupled", 0.0), (3000, "passive", 10.0), (3000, "passive", 40.0)],
)
def test_step_designs_agree_with_the_loop_closed_by_hand(k_des, mode, damping):
    """The coupled step design at k_des 3000 peaked at 22.96 N against max_force 22 N; with
    spring damping the step errors over the run (0.023 % and 0.0016 %) are real, not a metric
    artefact, and so are those after it (a pole at -1 1/s: 3.26 % and 0.16 % over all time)."""
    data = paper_spec(k_des).model_dump()
    data["actuator"]["spring_damping"] = damping
    spec = Spec.model_validate(data)
    design = design_passive(spec, mode=mode, objective="step")
    assert_verified(design)
    assert_agrees_with_the_hand_closed_loop(spec, design)


def test_the_environment_design_holds_the_static_stiffness():
    """Issue 26: the environment-class design rendered 1912 N/m for a 3000 N/m target (57 %
    after 30 s, unseen in the 0.3 s step). Its cone program now holds the static compliance:
    one solve, the realized loop's DC gain checked (the loop closed from the matrices)."""
    from sea_hinf.loop import close_physical_loop
    from sea_hinf.passive_design import DEFAULT_GRID, DEFAULT_MARGIN, DEFAULT_POLES
    from sea_hinf.passive_problem import STATIC_TOLERANCE, Problem
    from sea_hinf.youla import build_basis, build_observer, realize_controller

    spec = paper_spec(3000)
    observer = build_observer(spec, disturbance=1e-3 * spec.sea.max_force)
    basis = build_basis(observer, DEFAULT_POLES)
    problem = Problem.build(spec, observer, basis, "step", DEFAULT_MARGIN, static=True)
    omega = np.geomspace(*DEFAULT_GRID[:2], int(DEFAULT_GRID[2]))
    coefficients, _ = problem.solve(omega, omega[omega <= 3e3])
    value, gains, target = problem.static  # the program's own static compliance: held
    held = (value + gains / problem.scale @ coefficients) / target
    assert held == pytest.approx(1.0, abs=STATIC_TOLERANCE * (1 + 1e-6))
    loop = close_physical_loop(spec, realize_controller(observer, basis, coefficients))
    compliance = loop.select(["link_position"], ["F_ext"]).dc_gain()[0, 0]
    # The realized loop's DC gain, from its matrices, lies 0.76e-3 above to 1.6e-3 below the
    # program's on the OpenBLAS kernels measured (SkylakeX 1.0018, Sandybridge 0.9994: the
    # rounding of a stiff loop's static gain), far inside the 57 % it had missed by.
    assert compliance * 3000 == pytest.approx(1.0, abs=5 * STATIC_TOLERANCE)
