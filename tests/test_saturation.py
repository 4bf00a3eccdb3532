"""The force step with the motor force clipped at max_force."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from sea_hinf.analysis.saturation import SUBSTEPS, assess_saturation
from sea_hinf.loading import spec_from_data
from sea_hinf.outputs.analysis_report import saturation_document, saturation_lines
from sea_hinf.pipeline import design
from tests.conftest import paper_design, spec_with


def test_unsaturated_step_equals_the_linear_simulation():
    design = paper_design(4500)
    result = assess_saturation(design.spec, design.controller)
    assert not result.saturated and result.saturated_time == 0.0
    assert result.first_saturation is None
    q = result.response.signal("link_position")
    q_linear = design.evaluation.response.signal("link_position")
    assert np.allclose(q, q_linear, rtol=0, atol=1e-9 * np.max(np.abs(q_linear)))
    assert result.linear == design.evaluation.metrics
    # Issue 32: never clipped, the clipped loop is the linear one and its table says so (the
    # figures read from the sub-step grid differed: 7.315 N against the exact 7.319 N peak)
    assert result.clipped == result.linear
    assert result.degradation == 0.0


def test_large_step_saturates_and_degrades_tracking():
    design = paper_design(4500)
    spec = spec_with(4500, simulation={"step": 5.0})
    result = assess_saturation(spec, design.controller)
    limit = spec.actuator.max_force
    assert result.linear.peak_force > limit  # the linear loop asks for more than the motor has
    assert result.saturated and result.saturated_time > 0
    assert 0 <= result.first_saturation < result.last_saturation <= spec.simulation.duration
    assert result.saturated_time <= result.last_saturation - result.first_saturation + 1e-12
    assert np.max(np.abs(result.response.signal("u"))) <= limit
    assert result.clipped.peak_force == pytest.approx(limit)
    assert result.peak_command > limit
    assert result.clipped.max_tracking_error > result.linear.max_tracking_error
    # After the saturation ends the loop is linear again and reaches the same final value.
    q = result.response.signal("link_position")
    assert q[-1] == pytest.approx(result.linear_response.signal("link_position")[-1], rel=1e-3)


def clipped_one_substep_at_a_time(spec, controller):
    """The clipped loop by its definition: one exact ZOH sub-step at a time (the oracle)."""
    from sea_hinf.analysis.discretization import zoh_matrices
    from sea_hinf.lti import lower_lft
    from sea_hinf.plant import build_physical_loop_plant

    plant = build_physical_loop_plant(spec)
    p, settings, limit = controller.B.shape[1], spec.simulation, spec.sea.max_force
    loop = lower_lft(plant, controller)
    h = settings.duration / (settings.samples - 1) / SUBSTEPS
    A_open = np.block(
        [
            [plant.A, np.zeros((plant.order, controller.order))],
            [controller.B @ plant.C[-p:], controller.A],
        ]
    )
    B_open = np.vstack([plant.B, np.zeros((controller.order, 2))])
    phi_lin, gam_lin = zoh_matrices(loop.A, loop.B[:, :1] * settings.step, h)
    phi_sat, gam_sat = zoh_matrices(A_open, B_open * [settings.step, limit], h)
    command = loop.C[loop.outputs.index("u")]
    z, states, commands = np.zeros(loop.order), [], []
    for i in range((settings.samples - 1) * SUBSTEPS + 1):
        u = float(command @ z)
        commands.append(u)
        if i % SUBSTEPS == 0:
            states.append(z)
        if abs(u) <= limit:
            z = phi_lin @ z + gam_lin[:, 0]
        else:
            z = phi_sat @ z + gam_sat[:, 0] + np.sign(u) * gam_sat[:, 1]
    return np.array(states) @ loop.C.T, np.array(commands)


@pytest.mark.parametrize("step", [1.0, 5.0, 20.0])
def test_clipped_step_is_the_one_substep_at_a_time_simulation(step):
    design = paper_design(3000)
    spec = spec_with(3000, simulation={"step": step, "samples": 301})
    result = assess_saturation(spec, design.controller)
    outputs, commands = clipped_one_substep_at_a_time(spec, design.controller)
    limit = spec.sea.max_force
    q = result.response.signal("link_position")
    q_oracle = outputs[:, result.response.names.index("link_position")]
    np.testing.assert_allclose(q, q_oracle, rtol=0, atol=1e-10 * np.max(np.abs(q_oracle)))
    assert result.peak_command == pytest.approx(np.max(np.abs(commands[:-1])), rel=1e-10)
    assert result.saturated == bool(np.any(np.abs(commands[:-1]) > limit))
    clipped = np.clip(commands[::SUBSTEPS], -limit, limit)
    np.testing.assert_allclose(result.response.signal("u"), clipped, rtol=0, atol=1e-10 * limit)


WINDUP = {
    "name": "windup",
    "actuator": {"spring_stiffness": 1693.13, "link_damping": 0.0, "motor_damping": 2.59684,
                 "link_mass": 0.0914085, "motor_mass": 0.16499, "max_force": 24.7523},
    "target": {"mass": 0.13124, "damping": 43.7147, "stiffness": 0.0},
    "weights": {"sense": ["motor_position", "motor_velocity"]},
    "implementation": {"control_rate_hz": 10000.0, "computation_delay": 1, "design": "sampled"},
}  # fmt: skip
"""Found by random specs: a sampled design whose controller has poles far outside the unit
circle; clipped, it runs open loop and its step overflows. report.json held NaN (not JSON),
report.md "nan %" and a settling time of 0 ms, and numpy's warnings reached the terminal."""


def test_a_clipped_loop_that_diverges_says_so_and_writes_no_nan():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow warning would raise here
        d = design(spec_from_data(WINDUP))
    result, units = d.rate_saturation, d.spec.units
    assert result.saturated and result.diverged and d.rate_saturation.linear_response is not None
    assert np.all(np.isfinite(result.linear_response.outputs))  # the linear loop is stable
    doc = saturation_document(result, units)
    json.dumps(doc, allow_nan=False)  # raises on NaN or infinity
    assert doc["diverged"] and doc["clipped"] is None and doc["peak_command"] is None
    text = "\n".join(saturation_lines(doc, units))
    assert "the clipped loop diverges" in text and "| diverges |" in text and "nan" not in text


def test_a_bounded_clipped_step_is_not_called_diverged():
    spec = spec_with(3000, simulation={"step": 10.0})
    result = assess_saturation(spec, paper_design(3000).controller)
    assert result.saturated and not result.diverged
