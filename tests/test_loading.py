"""Spec loading: valid specs resolve their defaults; bad input gives located messages."""

from __future__ import annotations

import re

import numpy as np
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


SAFE_SAMPLED = ("actuator: {spring_stiffness: 5500, link_damping: 0, motor_damping: 10,"
                " link_mass: 0.2, motor_mass: 0.45, max_force: 22}\n"
                "target: {mass: 0.2, damping: 49, stiffness: 3000}\n"
                "synthesis: {passive: environment}\n"
                "implementation: {control_rate_hz: 2000, design: sampled}\n")  # fmt: skip


@pytest.mark.parametrize(
    ("requirements", "expected"),
    [
        ("", (6.0, 45.0, 5e-4)),  # a safe design's floors, the delay margin one sample
        ("requirements: {min_gain_margin: 3}\n", (3.0, 45.0, 5e-4)),
        ("requirements: {min_gain_margin: 0, min_phase_margin: 0}\n", (0.0, 0.0, 5e-4)),
        ("requirements: {min_delay_margin: 1.0e-6}\n", (6.0, 45.0, 1e-6)),
    ],
)
def test_a_safe_sampled_spec_holds_default_margins(requirements, expected):
    """Issue 29: design: sampled with passive: environment holds 6 dB, 45 deg and one sample
    unless the spec sets them; they are defaults (not in the spec's set fields), so a check
    can say so. A spec that is not both keeps no margin requirement."""
    spec = parse_spec(SAFE_SAMPLED + requirements, default_name="safe")
    req = spec.requirements
    assert (req.min_gain_margin, req.min_phase_margin, req.min_delay_margin) == expected
    assert "min_phase_margin" not in req.model_fields_set or "min_phase_margin" in requirements
    plain = parse_spec(SAFE_SAMPLED.replace("synthesis: {passive: environment}\n", ""),
                       default_name="plain")  # fmt: skip
    assert plain.requirements.min_gain_margin is None


# Bad specs are a catalogue of files, tested end to end through the CLI (exit code,
# file:line: field: message): tests/bad_specs/ and tests/test_bad_specs.py.


def test_plain_data_without_lines():
    with pytest.raises(SpecError, match="actuator: required field is missing"):
        spec_from_data({"name": "x", "target": {"mass": 1, "damping": 1, "stiffness": 1}})


# YAML 1.1 (PyYAML) reads exponent floats without a dot or an exponent sign as strings,
# which pydantic converted in scalar fields and the sense rows refused: the loader reads
# them as YAML 1.2 does, the same everywhere.
EXPONENT_FLOATS = [
    ("1e0", 1.0), ("1E0", 1.0), ("1.0e0", 1.0), ("1.e0", 1.0), ("+1e0", 1.0),
    ("10e-1", 1.0), ("0.1e+1", 1.0), (".1e1", 1.0), ("1.0e+0", 1.0),
]  # fmt: skip


@pytest.mark.parametrize(("written", "value"), EXPONENT_FLOATS)
def test_exponent_floats_are_numbers_everywhere(written, value):
    spec = parse_spec(
        "actuator: {spring_stiffness: 5500, link_damping: 0, motor_damping: 10,"
        f" link_mass: 0.2, motor_mass: 0.45, max_force: 22}}\n"
        f"target: {{numerator: [{written}], denominator: [0.2, 49, 3000]}}\n"
        f"simulation: {{step: {written}}}\n"
        f"weights: {{sense: [[{written}, 0, 0, 0], [0, 0, {written}, 0]]}}\n",
        default_name="floats",
    )
    assert spec.simulation.step == value and spec.target.numerator == [value]
    assert spec.weights.sense_matrix().tolist() == [[value, 0, 0, 0], [0, 0, value, 0]]


def test_errors_come_in_line_order():
    with pytest.raises(SpecError) as caught:
        parse_spec(
            "target: {mass: 0.2, damping: 49, stiffness: -3000}\n"
            "actuator: {spring_stiffness: 5500, link_damping: 0, motor_damping: 10,\n"
            "  link_mass: -0.2, motor_mass: 0.45, max_force: 22}\n"
            "name: 'bad name'\n"
        )
    assert [(issue.path, issue.line) for issue in caught.value.issues] == [
        ("target.stiffness", 1),
        ("actuator.link_mass", 3),
        ("name", 4),
    ]


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (10**5000, "target.stiffness: expected a number, got an integer of about 5000 digits"),
        (10**400, "target.stiffness: expected a number, got an integer of about 400 digits"),
        (1e-300, "target.stiffness: must be >= 1e-12, got 1e-300 (SI units: a value this"),
        ([1.0], "target.stiffness: expected a number, got [1.0]"),
    ],
    ids=["5000-digits", "400-digits", "tiny", "list"],
)
def test_plain_data_numbers_out_of_range(value, message):
    data = {"name": "x", "actuator": load_spec(SPECS / "paper-k300.yaml").echo()["actuator"]}
    data["target"] = {"mass": 1, "damping": 1, "stiffness": value}
    with pytest.raises(SpecError, match=re.escape(message)):
        spec_from_data(data)


def test_a_transfer_function_with_poles_on_the_axis_is_never_valid():
    """The loader's stability check of a transfer function is the loops' verdict
    (:func:`sea_hinf.lti.bound_growth_rates`). Oracle: denominators built from exact factors,
    ``s^2 + w^2`` (integer ``w``, repeated at times) and ``s + a``; on 400 seeded ones with a
    pair on the axis none is valid (a largest computed real part below 0 had let 62 through),
    and the same with every pair damped, ``s^2 + s + w^2``, all are."""
    from pydantic import ValidationError

    from sea_hinf.spec_fields import TransferFunction

    fooled = 0
    for seed in range(400):
        rng = np.random.default_rng(seed)
        pairs = rng.integers(1, 16, int(rng.integers(1, 4)))  # coefficients below 1e9
        real = [[1.0, float(a)] for a in rng.integers(1, 5, int(rng.integers(0, 2)))]
        scale = float(rng.choice([0.25, 0.5, 1.0, 2.0]))
        for damping in (0.0, 1.0):
            den = scale * np.array([1.0])
            for factor in [[1.0, damping, float(w * w)] for w in pairs] + real:
                den = np.polymul(den, factor)
            data = {"numerator": [1.0], "denominator": den.tolist()}
            if damping:
                TransferFunction.model_validate(data)
                continue
            fooled += int(np.max(np.roots(den).real) < 0)
            with pytest.raises(ValidationError, match="on the imaginary axis at"):
                TransferFunction.model_validate(data)
    assert fooled > 20


@pytest.mark.parametrize(
    ("denominator", "named"),
    [
        ([1.0, -2.0, 4.0], "pole at 1+1.73205j"),  # the upper one of a pair
        ([1.0, -10.0, 1.0, -10.0], "pole at 10"),  # clearly right of the axis beats on it
        ([1.0, 2.0, 0.0], "pole on the imaginary axis at 0"),
        ([1.0, 0.0, 2.0, 0.0, 1.0], "poles on the imaginary axis at +-1j"),  # a double pair
        ([1.0, 0.0, 26.0, 0.0, 25.0], "poles on the imaginary axis at +-1j, +-5j"),
    ],
)
def test_an_unstable_transfer_function_names_its_poles(denominator, named):
    from pydantic import ValidationError

    from sea_hinf.spec_fields import TransferFunction

    with pytest.raises(ValidationError, match=re.escape(f"not stable ({named});")):
        TransferFunction.model_validate({"numerator": [1.0], "denominator": denominator})
