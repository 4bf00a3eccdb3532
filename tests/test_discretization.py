"""The sampled controller: exact Tustin/ZOH matrices, sampled-loop verdicts (also where the
loop cannot be sampled at all), the rate warning."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import linalg, signal

from sea_hinf.analysis.discretization import (
    assess_sampling,
    deployment_failure,
    discretize_controller,
    run_controller,
)
from sea_hinf.analysis.timing import required_loop_rate
from sea_hinf.lti import Lti
from tests.conftest import paper_design


def with_antistable_pole(pole: float) -> Lti:
    """The k3000 controller plus a term 50/(s - pole) from the first measurement."""
    k = paper_design(3000).controller
    A = linalg.block_diag(k.A, [[pole]])
    return Lti(A, np.vstack([k.B, [[1.0, 0.0]]]), np.hstack([k.C, [[50.0]]]), k.D, k.inputs)


UNSAMPLEABLE = [
    (1.23e7, 1000.0, "zoh", "a controller pole at +1.23e+07 rad/s grows by e^1.23e+04 over"),
    (None, 1.0e-300, "tustin", "the sampled matrices overflow double precision"),
    (None, 1.0e-300, "zoh", "the sampled matrices overflow double precision"),
    (None, 0.0, "tustin", "the control rate must be a positive finite number of Hz, got 0.0"),
    (None, float("inf"), "zoh", "must be a positive finite number of Hz, got inf"),
    (None, float("nan"), "tustin", "must be a positive finite number of Hz, got nan"),
]


@pytest.mark.parametrize(("method", "scipy_method"), [("tustin", "bilinear"), ("zoh", "zoh")])
def test_matrices_match_scipy(method, scipy_method):
    controller = paper_design(3000).controller
    ours = discretize_controller(controller, 20_000.0, method)
    ref = signal.cont2discrete(
        (controller.A, controller.B, controller.C, controller.D), 1 / 20_000.0, scipy_method
    )
    for mine, theirs in zip((ours.A, ours.B, ours.C, ours.D), ref[:4], strict=False):
        assert np.allclose(mine, theirs, rtol=1e-10, atol=1e-12 * np.max(np.abs(theirs)))


def test_tustin_keeps_the_dc_gain():
    controller = paper_design(300).controller
    d = discretize_controller(controller, 5_000.0)
    dc = d.D + d.C @ np.linalg.solve(np.eye(d.order) - d.A, d.B)
    assert np.allclose(dc, controller.dc_gain(), rtol=1e-9)


def test_fast_enough_rate_reproduces_the_continuous_step():
    design = paper_design(3000)
    rate = 2 * required_loop_rate(design.controller.poles())
    result = assess_sampling(design.spec, design.controller, rate)
    assert result.stable and not result.too_slow and result.warning is None
    continuous = design.evaluation.metrics
    assert result.metrics.max_tracking_error == pytest.approx(
        continuous.max_tracking_error, abs=0.005
    )
    assert result.metrics.peak_force == pytest.approx(continuous.peak_force, rel=0.02)
    assert result.response.signal("link_position")[-1] == pytest.approx(
        design.evaluation.response.signal("link_position")[-1], rel=1e-3
    )


def test_too_slow_rate_is_flagged():
    design = paper_design(3000)
    required = required_loop_rate(design.controller.poles())
    tustin = assess_sampling(design.spec, design.controller, 1_000.0, "tustin")
    assert tustin.too_slow and tustin.required_rate_hz == required
    assert "below" in tustin.warning and f"{required:.6g} Hz" in tustin.warning
    zoh = assess_sampling(design.spec, design.controller, 1_000.0, "zoh")
    assert not zoh.stable and zoh.spectral_radius > 1
    assert zoh.metrics is None and "UNSTABLE" in zoh.warning


def test_run_controller_is_the_state_recursion():
    d = discretize_controller(paper_design(300).controller, 10_000.0)
    ys = np.random.default_rng(1).normal(size=(5, 2)) * 1e-3
    x, expected = np.zeros(d.order), []
    for y in ys:
        expected.append((d.C @ x + d.D @ y)[0])
        x = d.A @ x + d.B @ y
    assert np.allclose(run_controller(d, ys), expected, rtol=1e-14)


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize(("pole", "rate", "method", "message"), UNSAMPLEABLE)
def test_a_loop_that_cannot_be_sampled_is_a_verdict(pole, rate, method, message):
    design = paper_design(3000)
    controller = design.controller if pole is None else with_antistable_pole(pole)
    result = assess_sampling(design.spec, controller, rate, method)
    assert not result.stable and result.spectral_radius == np.inf
    assert result.metrics is None and result.response is None and result.simulated_duration == 0
    assert message in result.reason and message in result.warning
    assert np.all(np.isnan(result.controller.A)) and result.controller.order == controller.order
    failure = deployment_failure(result)
    assert failure.startswith("the controller cannot be run at ") and message in failure


def test_deployment_failure_is_the_sampled_loop_verdict():
    design = paper_design(3000)
    unstable = assess_sampling(design.spec, design.controller, 1_000.0, "zoh")
    assert deployment_failure(unstable) == (
        "the sampled closed loop at 1000 Hz (zoh, 0 samples of delay) is unstable: spectral radius "
        f"{unstable.spectral_radius:.6g} (stable below 1)"
    )
    assert unstable.spectral_radius == pytest.approx(1.4508, abs=1e-4)  # the 1.45
    fast = 2 * required_loop_rate(design.controller.poles())
    assert deployment_failure(assess_sampling(design.spec, design.controller, fast)) is None
    # An unstable controller pole that Tustin can hold: a verdict from the spectral radius.
    tustin = assess_sampling(design.spec, with_antistable_pole(1.23e7), 1_000.0, "tustin")
    assert tustin.reason is None and not tustin.stable and "unstable" in deployment_failure(tustin)


def test_one_sample_delay_closes_the_loop_derived_by_hand():
    """A static gain u[k] = K y[k] applied one sample late: the loop is
    ``[x; u_prev][k+1] = [[Phi, Gamma_u], [K C_y, 0]] [x; u_prev][k]``."""
    from sea_hinf.analysis.discretization import delay_plant
    from sea_hinf.lti import lower_lft
    from sea_hinf.plant import build_physical_loop_plant
    from sea_hinf.sampled_plant import zoh_matrices
    from tests.conftest import paper_spec

    spec, T = paper_spec(3000), 1e-3
    plant = build_physical_loop_plant(spec)
    K = np.array([[-2000.0, 1500.0]])  # on motor and link position
    controller = Lti(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), K,
                     ("y_motor_position", "y_link_position"), ("u",))  # fmt: skip
    Phi, Gamma = zoh_matrices(plant.A, plant.B, T)
    rows = [plant.outputs.index(n) for n in controller.inputs]
    u_col = plant.inputs.index("u")
    by_hand = np.block([[Phi, Gamma[:, [u_col]]], [K @ plant.C[rows], np.zeros((1, 1))]])
    loop = lower_lft(delay_plant(plant, T, 1), controller)
    assert np.sort_complex(np.linalg.eigvals(loop.A)) == pytest.approx(
        np.sort_complex(np.linalg.eigvals(by_hand)), abs=1e-12
    )
    no_delay = lower_lft(delay_plant(plant, T, 0), controller)
    assert no_delay.order == plant.order and loop.order == plant.order + 1


def test_implementable_rate_is_the_boundary_between_working_and_failing_rates():
    """k_des 4500 with one sample of delay: unstable at 1 kHz (numerics.md section 9),
    so the slowest working rate lies above it; it works there and fails just below."""
    from sea_hinf.analysis.discretization import find_implementable_rate
    from tests.conftest import paper_spec

    spec, controller = paper_spec(4500), paper_design(4500).controller
    found = find_implementable_rate(spec, controller, 1, 0.15)
    assert 1000.0 < found.rate_hz < 2000.0
    assert found.rate_hz / found.failing_hz <= 1.02
    ok = assess_sampling(spec, controller, found.rate_hz, "tustin", 1)
    bad = assess_sampling(spec, controller, found.failing_hz, "tustin", 1)
    assert ok.stable and ok.metrics.max_tracking_error <= 0.15
    assert not (bad.stable and bad.metrics.max_tracking_error <= 0.15)
    assert not assess_sampling(spec, controller, 1000.0, "tustin", 1).stable
