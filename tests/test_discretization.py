"""The sampled controller: exact Tustin/ZOH matrices, sampled-loop verdicts, the rate warning."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from sea_hinf.analysis.discretization import (
    assess_sampling,
    discretize_controller,
    run_controller,
)
from sea_hinf.analysis.timing import required_loop_rate
from tests.conftest import paper_design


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
