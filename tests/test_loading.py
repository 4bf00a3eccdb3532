"""Spec loading: valid specs resolve their defaults; bad input gives located messages."""

from __future__ import annotations

import pytest

from sea_hinf.errors import SpecError
from sea_hinf.loading import load_spec, parse_spec, spec_from_data
from tests.conftest import SPECS

PAPER = (SPECS / "paper-k300.yaml").read_text()


def mutate(old: str, new: str) -> str:
    assert old in PAPER, old
    return PAPER.replace(old, new, 1)


def line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if needle in line)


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


BAD = [
    # (yaml text, field path, message fragment, line needle or None)
    (mutate("link_mass: 0.2", "link_mas: 0.2"), "actuator.link_mas",
     "unknown key; did you mean 'link_mass'?", "link_mas:"),
    (mutate("motor_mass: 0.45", "motor_mass: -1"), "actuator.motor_mass",
     "must be > 0, got -1", "motor_mass:"),
    (mutate("motor_mass: 0.45", "motor_mass: 0"), "actuator.motor_mass", "must be > 0", None),
    (mutate("spring_stiffness: 5500", "spring_stiffness: 0"), "actuator.spring_stiffness",
     "must be > 0", "spring_stiffness"),
    (mutate("damping: 15", "damping: fast"), "target.damping",
     "expected a number, got 'fast'", "damping: fast"),
    (mutate("damping: 15", "damping: .nan"), "target.damping", "must be a finite number", None),
    (mutate("damping: 15", "damping: .inf"), "target.damping", "must be a finite number", None),
    (mutate("stiffness: 300", "stiffness: 1.0e300"), "target.stiffness", "must be <= 1e+09",
     None),
    (mutate("stiffness: 300", "stiffness: -300"), "target.stiffness", "must be > 0", None),
    (mutate("sense: [1, 0, 1, 0]", "sense: [0, 0, 0, 0]"), "weights.sense",
     "selects no sensor", "sense:"),
    (mutate("sense: [1, 0, 1, 0]", "sense: []"), "weights.sense", "selects no sensor", None),
    (mutate("sense: [1, 0, 1, 0]", "sense: [motor_position, lnk_position]"), "weights.sense",
     "unknown signal 'lnk_position'; did you mean 'link_position'?", None),
    (mutate("output: link_position", "output: [0, 0, 1]"), "weights.output",
     "must be 4 numbers", "output:"),
    (mutate("  mass: 0.2 ", "  numerator: [1, 0, 0, 0]\n  denominator: [1, 2, 3]\n  #"),
     "target", "give either mass/damping/stiffness or numerator/denominator", None),
    (mutate("cutoff: 10", "cutoff: 10\n    numerator: [1, 2]\n    denominator: [1]"),
     "weights.error", "give either dc_gain_factor/cutoff or numerator/denominator", None),
    (mutate("sensor_noise: 1.0e-6", "sensor_noise: [1.0e-6, 1.0e-6, 1.0e-6]"), "",
     "synthesis.sensor_noise has 3 values for 2 sensors", None),
    (mutate("name: paper-k300", "name: ../escape"), "name", "names the output folder", None),
    (mutate("simulation:", "simulaton:"), "simulaton", "did you mean 'simulation'?", None),
    ("", "", "the spec is empty", None),
    ("- a\n- b\n", "", "must be a mapping of sections, not a list", None),
    ("name: x\nactuator: [1\n", "", "YAML syntax error", None),
    ("name: x\nname: y\n", "name", "duplicate key", "name: y"),
    ("name: x\ntarget: {mass: 1, damping: 1, stiffness: 1}\n", "actuator",
     "required field is missing", None),
]  # fmt: skip


@pytest.mark.parametrize(("text", "path", "message", "line_needle"), BAD)
def test_bad_specs_name_field_and_line(text, path, message, line_needle):
    with pytest.raises(SpecError) as info:
        parse_spec(text, source="bad.yaml")
    issue = next((i for i in info.value.issues if i.path == path), None)
    assert issue is not None, [i.render("bad.yaml") for i in info.value.issues]
    assert message in issue.message
    if line_needle:
        assert issue.line == line_of(text, line_needle)
    assert str(info.value).startswith("bad.yaml")


def test_general_target_must_be_proper_and_stable():
    for den, message in (([1, 2], "improper"), ([1, -1, 5], "not stable")):
        text = mutate("  mass: 0.2 ", f"  numerator: [1, 0, 0]\n  denominator: {den}\n  #")
        text = text.replace("  damping: 15", "  #").replace("  stiffness: 300", "  #")
        with pytest.raises(SpecError, match=message):
            parse_spec(text)


@pytest.mark.parametrize(
    ("setup", "message"),
    [
        (lambda p: p, "no such file"),
        (lambda p: p.mkdir() or p, "is a directory"),
        (lambda p: (p.write_bytes(b"name: \xff\xfe\n"), p)[1], "is not UTF-8 text"),
    ],
)
def test_unreadable_files(tmp_path, setup, message):
    path = setup(tmp_path / "spec.yaml")
    with pytest.raises(SpecError, match=message) as info:
        load_spec(path)
    assert str(path) in str(info.value)


def test_plain_data_without_lines():
    with pytest.raises(SpecError, match="actuator: required field is missing"):
        spec_from_data({"name": "x", "target": {"mass": 1, "damping": 1, "stiffness": 1}})
