"""The passivity-based baseline ([17]): its gains, the impedance it renders, its limits."""

from __future__ import annotations

import numpy as np
import pytest

from sea_hinf.analysis.passivity import assess_passivity
from sea_hinf.baseline import compute_gains
from sea_hinf.errors import BaselineUnavailableError, SpecError
from sea_hinf.loading import spec_from_data
from sea_hinf.pipeline import design_baseline
from tests.conftest import paper_spec, spec_with

SIMPLE_SEA = {"spring_stiffness": 1000.0, "motor_mass": 0.5, "motor_damping": 10.0}

# (actuator overrides, target, baseline settings, B_theta, K_theta, D_theta), worked by hand:
# K_theta = k_des k/(k - k_des); D_theta = (b_des - b_L) ((k + K_theta)/k)^2 - B_theta/m_m b_m.
GAINS = [
    # k = 1000, k_des = 500: K_theta = 1000, ((k + K)/k)^2 = 4; 10 * 4 - 0.5 * 10 = 35
    (SIMPLE_SEA, {"stiffness": 500, "damping": 10}, {"inertia_ratio": 0.5}, 0.25, 1000, 35),
    # same with b_L = 2: (10 - 2) * 4 - 5 = 27
    ({**SIMPLE_SEA, "link_damping": 2.0}, {"stiffness": 500, "damping": 10},
     {"inertia_ratio": 0.5}, 0.25, 1000, 27),
    # k_des = 750: K_theta = 3000, ((4000)/1000)^2 = 16; 20 * 16 - 0.1 * 10 = 319
    (SIMPLE_SEA, {"stiffness": 750, "damping": 20}, {"inertia_ratio": 0.1}, 0.05, 3000, 319),
    # a given D_theta is used as is
    (SIMPLE_SEA, {"stiffness": 750, "damping": 20}, {"damping_gain": 12.5}, 0.05, 3000, 12.5),
    # the paper's k_des 3000 on Table I, default ratio 0.1: K_theta = 3000 * 5500/2500 = 6600,
    # D_theta = 49 * (12100/5500)^2 - 0.1 * 10 = 49 * 4.84 - 1 = 236.16
    ({}, {"stiffness": 3000, "damping": 49}, {}, 0.045, 6600, 236.16),
]  # fmt: skip


@pytest.mark.parametrize(("actuator", "target", "settings", "inertia", "k_theta", "d_theta"), GAINS)
def test_gains_match_hand_computation(actuator, target, settings, inertia, k_theta, d_theta):
    spec = spec_with(3000, actuator=actuator, target=target, baseline=settings)
    gains = compute_gains(spec)
    assert gains.inertia == pytest.approx(inertia)
    assert gains.torque_gain == pytest.approx(spec.actuator.motor_mass / inertia)
    assert gains.stiffness == pytest.approx(k_theta)
    assert gains.damping == pytest.approx(d_theta)
    assert gains.damping_rule == ("given" if "damping_gain" in settings else "match_low_frequency")


RENDERABLE = [300, 3000, 4500, 5400]  # up to just below the spring's 5500 N/m


@pytest.mark.parametrize("k_des", RENDERABLE)
@pytest.mark.parametrize("ratio", [1.0, 0.1, 0.02])
def test_rendered_impedance_is_stable_with_target_stiffness_and_damping(k_des, ratio):
    """Series-stiffness identity and the damping rule, read off the closed loop itself."""
    spec = spec_with(3000, target={"stiffness": k_des}, baseline={"inertia_ratio": ratio})
    loop = design_baseline(spec).evaluation.loop
    assert loop.is_stable()
    compliance = loop.select(outputs=["link_position"], inputs=["F_ext"])
    assert 1.0 / compliance.dc_gain()[0, 0] == pytest.approx(k_des, rel=1e-9)
    # Z(jw) = F_ext/q = k_des + j w b_des + O(w^2): the low-frequency damping is b_des.
    w = 1e-3
    impedance = 1.0 / compliance.freqresp(np.array([w]))[0, 0, 0]
    assert impedance.imag / w == pytest.approx(spec.target.damping, rel=1e-5)


@pytest.mark.parametrize("k_des", RENDERABLE)
@pytest.mark.parametrize("ratio", [1.0, 0.1, 0.02])
def test_rendered_impedance_is_passive(k_des, ratio):
    """The baseline's guarantee: F_ext -> link velocity is positive real for k_des < k."""
    spec = spec_with(3000, target={"stiffness": k_des}, baseline={"inertia_ratio": ratio})
    result = assess_passivity(design_baseline(spec).evaluation.loop)
    assert result.stable and result.passive, result.negative_bands


def test_default_ratio_gives_the_closest_soft_rendering():
    """The documented default (0.1) beats no torque feedback and a tiny ratio at k_des 300."""
    error = {
        ratio: design_baseline(
            spec_with(300, baseline={"inertia_ratio": ratio})
        ).evaluation.metrics.max_tracking_error
        for ratio in (1.0, 0.1, 0.01)
    }
    assert paper_spec(300).baseline.inertia_ratio == 0.1
    assert error[0.1] < error[1.0] / 10 and error[0.1] < error[0.01] / 3


UNAVAILABLE = [
    # (target or actuator overrides, message fragment)
    ({"target": {"stiffness": 5500}}, "cannot render k_des = 5500 N/m"),
    ({"target": {"stiffness": 8000, "damping": 80}}, "only reaches stiffnesses below"),
    ({"target": {"mass": None, "damping": None, "stiffness": None, "numerator": [1.0],
                 "denominator": [0.001, 0.3, 60, 3000]}},
     "renders only mass-spring-damper targets"),
    ({"target": {"damping": 1.0}, "actuator": {"link_damping": 5.0}},
     "below what the actuator's passive damping"),
]  # fmt: skip


@pytest.mark.parametrize(("overrides", "message"), UNAVAILABLE)
def test_unrenderable_targets_raise_typed_error(overrides, message):
    spec = spec_with(3000, **overrides)
    with pytest.raises(BaselineUnavailableError, match=message):
        design_baseline(spec)


BAD_SETTINGS = [
    ({"inertia_ratio": 0}, "baseline.inertia_ratio", "must be > 0"),
    ({"inertia_ratio": 1.5}, "baseline.inertia_ratio", "must be <= 1"),
    ({"damping_gain": -1}, "baseline.damping_gain", "must be >= 0"),
    ({"inertia": 0.1}, "baseline.inertia", "unknown key"),
]


@pytest.mark.parametrize(("settings", "path", "message"), BAD_SETTINGS)
def test_bad_baseline_settings_are_spec_errors(settings, path, message):
    data = paper_spec(3000).model_dump()
    data["baseline"] = settings
    with pytest.raises(SpecError) as info:
        spec_from_data(data)
    assert any(i.path == path and message in i.message for i in info.value.issues), str(info.value)
