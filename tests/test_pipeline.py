"""The paper's findings on the H-infinity side: close tracking across all three targets."""

from __future__ import annotations

import numpy as np
import pytest

from sea_hinf.pipeline import design
from tests.conftest import paper_design, spec_with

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


SAMPLED = {"control_rate_hz": 1000.0, "design": "sampled", "computation_delay": 1}


def test_sampled_design_writes_the_discrete_controller_it_verified(tmp_path):
    import json

    import numpy as np

    from sea_hinf.outputs.controller_files import read_controller
    from sea_hinf.pipeline import design, write_design
    from tests.conftest import spec_with

    result = design(spec_with(300, implementation={**SAMPLED, "encoder_resolution": 1e-6}))
    assert result.synthesis.time_domain == "discrete" and result.analysis is None
    assert result.evaluation.loop.is_stable()
    assert result.synthesis.norm <= result.synthesis.gamma_design
    folder = write_design(result, tmp_path, plots=False)
    document = json.loads((folder / "controller.json").read_text())
    assert document["time_domain"] == "discrete"
    assert document["sample_time"] == 1e-3 and document["computation_delay"] == 1
    report = json.loads((folder / "report.json").read_text())
    assert report["controller"]["time_domain"] == "discrete"
    assert report["verification"]["physical_loop_spectral_radius"] < 1
    assert 0 < report["controller"]["encoder_noise"]["rms_force"] < result.spec.sea.max_force
    assert "Encoder quantization: motor force noise" in (folder / "report.md").read_text()
    for name in ("controller.json", "controller.npz", "controller.mat"):
        back = read_controller(folder / name)
        assert back.sample_time == 1e-3
        assert np.array_equal(back.A, result.controller.A)


SAMPLED_REFUSALS = [
    ({"min_sample_rate": 1000}, "sampled cannot yet be combined with requirements.min_sample_rate"),
]


@pytest.mark.parametrize(("requirements", "message"), SAMPLED_REFUSALS)
def test_sampled_design_refuses_requirements_on_continuous_controllers(requirements, message):
    """Refused when the spec is read, so that validate says it too."""
    from sea_hinf.errors import SpecError
    from sea_hinf.loading import spec_from_data
    from tests.conftest import paper_spec

    data = paper_spec(300).model_dump(exclude_unset=True)
    data.update(implementation=SAMPLED, requirements=requirements)
    with pytest.raises(SpecError, match=message):
        spec_from_data(data)


def test_encoder_resolution_sets_the_noise_unless_sensor_noise_is_given():
    import numpy as np
    import yaml

    from sea_hinf.loading import spec_from_data
    from sea_hinf.pipeline import design
    from tests.conftest import SPECS

    data = yaml.safe_load((SPECS / "paper-k300.yaml").read_text())
    data.setdefault("implementation", {})["encoder_resolution"] = 1e-6
    given = spec_from_data(data)
    del data["synthesis"]["sensor_noise"]
    from_encoder = spec_from_data(data)
    assert np.allclose(design(from_encoder, analyze=False).plant.noise, 1e-6 / np.sqrt(12))
    assert np.array_equal(design(given, analyze=False).plant.noise, given.synthesis.noise_levels(2))


@pytest.mark.parametrize(
    ("target", "synthesis", "actuator", "refused"),
    [
        ({"stiffness": 8000.0}, {"passive": True}, {}, True),  # issue 32: was 201 % error
        ({"stiffness": 5500.0}, {"passive": True}, {}, False),  # at the spring: allowed
        ({"stiffness": 8000.0}, {"passive": "environment"}, {}, False),  # the class only
        ({"stiffness": 8000.0}, {"passive": True}, {"spring_damping": 10.0}, False),
        ({"stiffness": 8000.0}, {"passive": False}, {}, False),
    ],
)
def test_a_passive_target_stiffer_than_the_spring_is_refused(target, synthesis, actuator, refused):
    from sea_hinf.errors import InfeasibleError
    from sea_hinf.safe_route import check_passive_bound
    from tests.conftest import spec_with

    spec = spec_with(3000, target=target, synthesis=synthesis, actuator=actuator)
    if not refused:
        check_passive_bound(spec)
        return
    with pytest.raises(InfeasibleError, match="above the series spring's") as caught:
        check_passive_bound(spec)
    assert "8000 N/m > spring 5500 N/m" in caught.value.message
    assert "passive: environment" in caught.value.hint


def test_synth_says_a_stiff_passive_target_cannot_be_rendered(tmp_path):
    import yaml
    from typer.testing import CliRunner

    from sea_hinf.cli import app
    from tests.conftest import spec_with

    path = tmp_path / "stiff.yaml"
    data = spec_with(3000, target={"stiffness": 8000.0}, synthesis={"passive": True})
    path.write_text(yaml.safe_dump(data.model_dump(mode="json", exclude_unset=True)))
    result = CliRunner().invoke(app, ["synth", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 1
    assert "no passive controller renders a stiffness above the series spring's" in result.output
    assert not (tmp_path / "out").exists()


def test_a_discretized_design_is_clipped_in_the_loop_that_runs():
    """Issue 29: saturation at the rate for the continuous design discretized, not only for
    design: sampled. k_des 4500 N/m at 2 kHz, one sample late, under a 5 N step: clipped at
    22 N there too, and the clip costs tracking; the applied force never exceeds the limit."""
    from sea_hinf.outputs.report import build_report

    spec = spec_with(4500, implementation={"control_rate_hz": 2000, "computation_delay": 1},
                     simulation={"step": 5.0})  # fmt: skip
    d = design(spec)
    sat = d.rate_saturation
    assert sat.saturated and sat.peak_command > 22.0
    assert sat.clipped.max_tracking_error > sat.linear.max_tracking_error
    assert np.max(np.abs(sat.response.signal("u"))) <= 22.0 + 1e-9
    doc = build_report(d, plots=False)["saturation_at_rate"]
    assert (doc["rate_hz"], doc["delay"]) == (2000, 1) and doc["saturated"]
