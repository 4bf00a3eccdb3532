"""Spec loading: valid specs resolve their defaults; bad input gives located messages."""

from __future__ import annotations

import pytest

from sea_hinf.errors import SpecError
from sea_hinf.loading import load_spec, parse_spec, spec_from_data
from tests.conftest import SPECS


def test_paper_spec_resolves_defaults():
    spec = load_spec(SPECS / "paper-k300.yaml")
    assert spec.weights.control == pytest.approx(1 / 22)
    assert spec.weights.sense_names() == ["motor_position", "link_position"]
    assert spec.weights.output_row().tolist() == [[0, 0, 1, 0]]
    assert spec.echo()["weights"]["control"] == pytest.approx(1 / 22)


def test_minimal_spec_uses_paper_defaults():
    spec = parse_spec(
        "actuator: {spring_stiffness: 5500, link_damping: 0, motor_damping: 10,"
        " link_mass: 0.2, motor_mass: 0.45, max_force: 22}\n"
        "target: {mass: 0.2, damping: 49, stiffness: 3000}\n",
        default_name="mini",
    )
    assert spec.name == "mini"
    assert spec.synthesis.sensor_noise == 1e-6
    assert spec.weights.error.transfer_function(3000).coefficients()[0].tolist() == [3e5]


# Bad specs are a catalogue of files, tested end to end through the CLI (exit code,
# file:line: field: message): tests/bad_specs/ and tests/test_bad_specs.py.


def test_plain_data_without_lines():
    with pytest.raises(SpecError, match="actuator: required field is missing"):
        spec_from_data({"name": "x", "target": {"mass": 1, "damping": 1, "stiffness": 1}})
