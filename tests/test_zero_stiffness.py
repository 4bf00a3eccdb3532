"""Zero-stiffness targets (a damper with mass): matched as the admittance F_ext -> q'."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sea_hinf.errors import SpecError
from sea_hinf.loading import load_spec, spec_from_data
from sea_hinf.pipeline import design, design_baseline, write_design
from tests.conftest import SPECS, paper_spec

DAMPER = SPECS / "transparent-damper.yaml"


@pytest.fixture(scope="module")
def damper():
    return design(load_spec(DAMPER))


def admittance(loop, omega: float) -> complex:
    v = loop.select(outputs=["link_velocity"], inputs=["F_ext"])
    s = 1j * omega
    return complex((v.C @ np.linalg.solve(s * np.eye(v.order) - v.A, v.B) + v.D)[0, 0])


def test_the_design_is_verified_and_matches_the_velocity(damper):
    syn, metrics = damper.synthesis, damper.evaluation.metrics
    assert syn.norm <= syn.gamma_design and syn.gamma_upper < 0.2
    assert damper.evaluation.loop.is_stable()
    assert metrics.matched == "link_velocity"
    assert metrics.desired_deflection == pytest.approx(1.0 / 15.0)  # F/b_des, m/s
    assert metrics.max_tracking_error < 0.03 and abs(metrics.steady_state_error) < 0.01
    assert metrics.peak_force < 22
    velocity = damper.evaluation.response.signal("link_velocity")
    assert velocity[-1] == pytest.approx(1.0 / 15.0, rel=0.01)  # a ramp in position


@pytest.mark.parametrize("omega", [0.3, 1.0, 10.0, 30.0])
def test_rendered_admittance_is_the_target_at_low_frequency(damper, omega):
    y_des = 1.0 / (0.2j * omega + 15.0)
    assert admittance(damper.evaluation.loop, omega) == pytest.approx(y_des, rel=0.01)


def test_residual_stiffness_is_damping_times_drift_rate(damper):
    position = damper.evaluation.loop.select(outputs=["link_position"], inputs=["F_ext"])
    assert 1.0 / position.dc_gain()[0, 0] == pytest.approx(15.0 * 1e-3, rel=0.01)


def test_coupled_stability_is_reported(damper):
    coupled = damper.analysis.safety.coupled
    assert coupled.stable is False  # stiff light walls, as for the paper's designs
    assert coupled.worst.stiffness > 1e5 and coupled.growth_rate > 0
    assert damper.analysis.baseline_safety.coupled.stable


def test_baseline_renders_the_damper_at_the_same_residual_stiffness():
    base = design_baseline(load_spec(DAMPER))
    k = 5500.0
    assert k * base.gains.stiffness / (k + base.gains.stiffness) == pytest.approx(0.015)
    assert base.evaluation.loop.is_stable()
    assert base.evaluation.metrics.max_tracking_error < 0.05
    assert admittance(base.evaluation.loop, 1.0) == pytest.approx(1 / (0.2j + 15), rel=0.01)


def test_report_names_the_admittance(damper, tmp_path):
    write_design(damper, tmp_path, plots=False)
    report = json.loads((tmp_path / "transparent-damper" / "report.json").read_text())
    assert report["step"]["matched"] == "link_velocity"
    assert report["step"]["units"]["desired_deflection"] == "m/s"
    assert report["coupled_stability"]["stable"] is False
    text = (tmp_path / "transparent-damper" / "report.md").read_text()
    assert "matched as the admittance Y_des(s) = 1/(0.2 s + 15)" in text
    assert "| desired final velocity | 0.06667 m/s |" in text
    # issue 32: the residual stiffness is stated, and no second, contradicting quantity
    assert "a residual stiffness b r = 0.015 N/m." in text
    assert "(F_ext to link position" not in text


def test_impedance_plot_compares_the_same_quantity(damper):
    """Issue 32: impedance.png drew the desired F_ext -> velocity against the rendered
    F_ext -> position, both as N/m. Both are the matched signal's now: they agree where the
    design tracks (1.69 % step error), and differ from the rendered compliance."""
    fr = damper.responses
    low = fr.omega < 50.0
    assert np.allclose(np.abs(fr.rendered[low]), np.abs(fr.desired[low]), rtol=0.05)
    position = damper.evaluation.loop.select(["link_position"], ["F_ext"]).freqresp(fr.omega)
    assert not np.allclose(np.abs(position[low, 0, 0]), np.abs(fr.desired[low]), rtol=0.5)


def target(**fields) -> dict:
    data = paper_spec(3000).model_dump(exclude_unset=True)
    data["target"] = {"mass": 0.2, "damping": 15.0, "stiffness": 0.0, **fields}
    data["weights"].pop("output")  # the paper's link_position
    return data


BAD_TARGETS = [
    ({"damping": 0.0}, "target.damping: must be > 0: with stiffness 0 this is a free mass"),
    ({"damping": 0.0, "stiffness": 3000.0}, "target.damping: must be > 0: an undamped target"),
    ({"stiffness": 3000.0, "drift_rate": 1e-3}, "target.drift_rate: applies to a zero-stiff"),
    ({"drift_rate": 1e-6}, "target.drift_rate: must be >= 0.0001"),
    ({"stiffness": 1e-300}, "target.stiffness: must be >= 1e-12, got 1e-300"),
]


@pytest.mark.parametrize(("fields", "message"), BAD_TARGETS)
def test_bad_zero_stiffness_targets(fields, message):
    with pytest.raises(SpecError) as raised:
        spec_from_data(target(**fields))
    assert message in str(raised.value)


def test_a_position_output_is_refused_for_a_zero_stiffness_target():
    data = target()
    data["weights"] = {"output": "link_position"}
    with pytest.raises(SpecError, match="output must be link_velocity"):
        spec_from_data(data)


def test_velocity_output_is_the_default_and_stays_unset():
    spec = spec_from_data(target())
    assert spec.weights.output == "link_velocity"
    assert "output" not in spec.weights.model_fields_set  # a stiffness sweep does not keep it
    assert spec.target.static_stiffness() == 0.0 and spec.target.error_scale() == 15.0
