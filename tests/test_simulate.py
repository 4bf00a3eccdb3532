"""Step simulation and metrics against closed-form responses."""

from __future__ import annotations

import numpy as np
import pytest

from sea_hinf.lti import Lti
from sea_hinf.simulate import measure_step, simulate_step
from sea_hinf.spec import Simulation


def first_order(tau: float, gain: float, names=("link_position",)) -> Lti:
    return Lti(np.array([[-1 / tau]]), np.array([[gain / tau]]), np.array([[1.0]]),
               np.zeros((1, 1)), ("F_ext",), names)  # fmt: skip


def test_step_is_exact_for_first_order():
    settings = Simulation(step=2.0, duration=0.05, samples=101)
    response = simulate_step(first_order(0.01, 3.0), settings)
    expected = 2.0 * 3.0 * (1 - np.exp(-response.time / 0.01))
    np.testing.assert_allclose(response.outputs[:, 0], expected, rtol=1e-12, atol=1e-15)


def test_second_order_overshoot_and_settling_match_formulas():
    wn, zeta = 100.0, 0.3
    A = np.array([[0, 1], [-(wn**2), -2 * zeta * wn]])
    loop = Lti(A, np.array([[0], [wn**2]]), np.array([[1.0, 0], [0, 0]]), np.zeros((2, 1)),
               ("F_ext",), ("link_position", "u"))  # fmt: skip
    settings = Simulation(duration=0.5, samples=50001)
    response = simulate_step(loop, settings)
    metrics = measure_step(
        loop,
        loop.select(["link_position"]),
        response,
        simulate_step(loop.select(["link_position"]), settings),
        10.0,
        0.02,
    )
    assert metrics.overshoot == pytest.approx(np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)),
                                              rel=1e-4)  # fmt: skip
    assert metrics.max_tracking_error == 0.0
    assert metrics.steady_state_error == pytest.approx(0.0, abs=1e-12)
    # 2 % settling of an underdamped second order: about 4 / (zeta wn), within a period.
    assert abs(metrics.settling_time - 4 / (zeta * wn)) < 2 * np.pi / wn


def test_metrics_of_a_slow_response_against_a_fast_model():
    settings = Simulation(duration=0.1, samples=10001)
    slow, fast = first_order(0.02, 1.0), first_order(0.001, 1.0, ("q_des",))
    loop = Lti(slow.A, slow.B, np.vstack([slow.C, [[0.0]]]), np.zeros((2, 1)),
               ("F_ext",), ("link_position", "u"))  # fmt: skip
    metrics = measure_step(loop, fast, simulate_step(loop, settings),
                           simulate_step(fast, settings), 1.0, 0.02)  # fmt: skip
    assert metrics.overshoot == 0.0
    assert metrics.settling_time == pytest.approx(0.02 * np.log(50), abs=2e-5)  # tau ln(1/2 %)
    assert 0.5 < metrics.max_tracking_error < 1.0
    short = Simulation(duration=0.05, samples=5001)
    unsettled = measure_step(loop, fast, simulate_step(loop, short),
                             simulate_step(fast, short), 1.0, 0.02)  # fmt: skip
    assert unsettled.settling_time is None
