"""The passive design: exactly positive real, stable, never worse than the baseline."""

from __future__ import annotations

from functools import cache

import pytest

from sea_hinf.baseline import BASELINE_SENSORS, build_baseline, compute_gains
from sea_hinf.loading import load_spec
from sea_hinf.loop import evaluate_controller
from sea_hinf.passive_design import DISTURBANCES, PassiveDesign, design_passive
from sea_hinf.plant import build_generalized_plant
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


def test_passive_design_passes_the_exact_positive_real_test():
    assert_verified(passive_design(300))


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
    """design_passive(spec, mode, objective) with nothing else: verified on every example."""
    assert_verified(design_passive(load_spec(SPECS / f"{name}.yaml"), mode, objective))


@pytest.mark.oracle
@pytest.mark.parametrize("k_des", [300, 3000])
def test_weighted_objective_is_never_worse_than_the_baseline(k_des):
    design = design_passive(paper_spec(k_des))
    assert_verified(design)
    assert design.weighted_norm <= baseline_figures(k_des)[0]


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
