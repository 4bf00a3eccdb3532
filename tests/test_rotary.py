"""A rotary SEA: the same controller as its linear equivalent, and rotary units everywhere."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from sea_hinf.cli import app
from sea_hinf.loading import load_spec
from sea_hinf.pipeline import design
from sea_hinf.spec import Spec
from tests.conftest import SPECS

ROTARY = SPECS / "rotary-harmonic-drive.yaml"
LINEAR_UNITS = re.compile(r"\bN/m\b|\bmm\b|\(m/s\)|\bkg\b(?! m\^2)|\d N\b(?! m)")
"""Linear units in a rotary output (N/m, mm, (m/s), kg without m^2, a force in N)."""
runner = CliRunner()


def linear_equivalent(spec: Spec) -> Spec:
    """The linear SEA with the rotary one's parameters referred to the output (by hand)."""
    a = spec.actuator
    actuator = {
        "spring_stiffness": a.spring_stiffness,
        "motor_mass": a.motor_inertia * a.gear_ratio**2,
        "link_mass": a.link_inertia,
        "motor_damping": a.motor_damping * a.gear_ratio**2,
        "link_damping": a.link_damping,
        "spring_damping": a.spring_damping,
        "max_force": a.max_torque,
    }
    data = spec.model_dump(exclude={"actuator"})
    return Spec.model_validate({**data, "actuator": actuator})


@pytest.fixture(scope="module")
def pair():
    spec = load_spec(ROTARY)
    return design(spec, analyze=False), design(linear_equivalent(spec), analyze=False)


def test_rotary_designs_the_controller_of_its_linear_equivalent(pair):
    rotary, linear = pair
    assert rotary.synthesis.norm == pytest.approx(linear.synthesis.norm, rel=1e-9)
    assert rotary.gamma_bracket == pytest.approx(linear.gamma_bracket, rel=1e-9)
    omega = np.logspace(0, 5, 50)
    np.testing.assert_allclose(
        rotary.controller.freqresp(omega), linear.controller.freqresp(omega), rtol=1e-7
    )
    a, b = rotary.evaluation, linear.evaluation
    np.testing.assert_allclose(a.response.outputs, b.response.outputs, rtol=1e-7, atol=1e-12)
    assert a.loop.is_stable()


def test_rotary_synth_speaks_rotary_units(tmp_path):
    result = runner.invoke(app, ["synth", str(ROTARY), "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "N m" in result.output and not LINEAR_UNITS.search(result.output)
    folder = tmp_path / "rotary-harmonic-drive"
    report = json.loads((folder / "report.json").read_text())
    assert report["actuator_kind"] == "rotary"
    assert report["step"]["units"] == {
        "desired_deflection": "rad", "settling_time": "s", "peak_force": "N m",
        "slowest_time_constant": "s",
    }  # fmt: skip
    markdown = (folder / "report.md").read_text().split("## Spec (resolved")[0]
    assert "N m" in markdown and "mrad" in markdown
    assert not LINEAR_UNITS.search(markdown), LINEAR_UNITS.search(markdown)
    # issue 32: a rotary report's words are torque and inertia, not force and mass
    for word in ("motor force", "Motor force", "max_force", "environment mass", "peak force"):
        assert word not in markdown, word
    assert "Motor torque during the step" in markdown and "environment inertia" in markdown
    controller = json.loads((folder / "controller.json").read_text())
    assert controller["units"] == {"inputs": ["rad", "rad"], "outputs": ["N m"], "time": "s"}
    assert controller["shaft_conversion"]["gear_ratio"] == 100


def test_rotary_compares_and_batches(tmp_path):
    result = runner.invoke(app, ["compare", str(ROTARY), "--out", str(tmp_path / "c")])
    assert result.exit_code == 0, result.output
    table = (tmp_path / "c" / "comparison.md").read_text()
    assert "N m (" in table and "N m/rad" in table and not LINEAR_UNITS.search(table)
    result = runner.invoke(
        app, ["batch", str(ROTARY), "--out", str(tmp_path / "b"), "--no-plots", "--jobs", "1"]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert [s["status"] for s in summary["specs"]] == ["passed"]


def test_rotary_sweeps_in_rotary_units(tmp_path):
    result = runner.invoke(
        app, ["sweep", str(ROTARY), "--stiffness", "100:150:2", "--out", str(tmp_path / "s")]
    )
    assert result.exit_code == 0, result.output
    document = json.loads((tmp_path / "s" / "sweep.json").read_text())
    assert document["units"]["stiffness"] == "N m/rad"
    assert "N m/rad" in result.output and not LINEAR_UNITS.search(result.output)


@pytest.fixture(scope="module")
def sampled_rotary(tmp_path_factory) -> Path:
    """The rotary spec at 2 kHz, one sample late, asked to be passive (it is not: exit 1)."""
    spec = yaml.safe_load(ROTARY.read_text())
    spec["implementation"] = {"control_rate_hz": 2000, "design": "sampled",
                              "computation_delay": 1}  # fmt: skip
    spec["requirements"] = {"passive": True}
    path = tmp_path_factory.mktemp("rotary") / "rotary-sampled.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def test_rotary_at_the_rate_speaks_rotary_units(sampled_rotary, tmp_path):
    # the analyses of the loop as it runs (passivity lifted, coupled walls) said (m/s)/N
    result = runner.invoke(app, ["synth", str(sampled_rotary), "--out", str(tmp_path)])
    assert result.exit_code == 1, result.output  # not passive at the rate
    assert "(rad/s)/(N m)" in result.output and not LINEAR_UNITS.search(result.output)
    folder = tmp_path / "rotary-harmonic-drive"
    report = json.loads((folder / "report.json").read_text())
    assert report["passivity_at_rate"]["hinf"]["units"]["min_real"] == "(rad/s)/(N m)"
    markdown = (folder / "report.md").read_text().split("## Spec (resolved")[0]
    assert "Passivity at the loop rate" in markdown and "(rad/s)/(N m)" in markdown
    assert not LINEAR_UNITS.search(markdown), LINEAR_UNITS.search(markdown)
    assert "worst force" not in markdown and "force history" not in markdown


def test_rotary_compares_at_the_rate_in_rotary_units(tmp_path):
    result = runner.invoke(
        app, ["compare", str(ROTARY), "--rate", "2000", "--out", str(tmp_path / "c")]
    )
    assert result.exit_code == 0, result.output
    table = (tmp_path / "c" / "comparison.md").read_text()
    assert "At 2 kHz" in table and "(rad/s)/(N m)" in table
    assert not LINEAR_UNITS.search(table), LINEAR_UNITS.search(table)


def test_rotary_schedule_speaks_rotary_units(tmp_path):
    result = runner.invoke(
        app, ["schedule", str(ROTARY), "--stiffness", "100:300:2", "--out", str(tmp_path)]
    )
    assert result.exit_code == 1, result.output  # its members' peak torque misses max_torque
    assert "at stiffness 300 N m/rad (member)" in result.output, result.output
    assert not LINEAR_UNITS.search(result.output), LINEAR_UNITS.search(result.output)
    table = (tmp_path / "schedule.md").read_text()
    assert not LINEAR_UNITS.search(table), LINEAR_UNITS.search(table)


def test_rotary_rate_sweep_speaks_rotary_units(tmp_path):
    result = runner.invoke(
        app, ["sweep", str(ROTARY), "--rate", "1000:4000:2", "--out", str(tmp_path)]
    )
    assert result.exit_code == 0, result.output
    table = (tmp_path / "rate_sweep.md").read_text()
    assert "max_torque 40 N m" in table and "peak torque" in table
    for word in ("max_force", "peak force"):
        assert word not in table, word
    assert not LINEAR_UNITS.search(table), LINEAR_UNITS.search(table)


def test_rotary_tune_speaks_rotary_units(tmp_path):
    result = runner.invoke(app, ["tune", str(ROTARY), "--trials", "3", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    table = (tmp_path / "tune.md").read_text()
    assert "| peak torque |" in table and "torque noise" in table and "N m" in table
    for word in ("peak force", "force noise"):
        assert word not in table, word
    assert not LINEAR_UNITS.search(table), LINEAR_UNITS.search(table)
