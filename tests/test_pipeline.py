"""The paper's findings on the H-infinity side: close tracking across all three targets."""

from __future__ import annotations

import pytest

from tests.conftest import paper_design

# Issue 2: within 1 % at k_des 300 and within 15 % at k_des 4500 of the desired deflection.
TRACKING_BOUND = {300: 0.01, 3000: 0.10, 4500: 0.15}


@pytest.mark.parametrize("k_des", sorted(TRACKING_BOUND))
def test_step_tracks_desired_model(k_des):
    m = paper_design(k_des).evaluation.metrics
    assert m.max_tracking_error < TRACKING_BOUND[k_des]
    assert abs(m.steady_state_error) < 0.01
    assert m.overshoot < 0.02
    assert m.settling_time is not None and m.settling_time < 0.2


@pytest.mark.parametrize("k_des", [300, 3000, 4500])
def test_final_value_is_the_desired_deflection(k_des):
    ev = paper_design(k_des).evaluation
    q_end = ev.response.signal("link_position")[-1]
    assert q_end * k_des == pytest.approx(1.0, abs=0.01)  # 1 N / k_des


def test_peak_force_within_actuator_limit():
    forces = [paper_design(k).evaluation.metrics.peak_force for k in (300, 3000, 4500)]
    assert forces == sorted(forces)  # stiffer targets need more force
    assert max(forces) < 22.0
