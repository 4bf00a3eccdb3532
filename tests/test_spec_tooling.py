"""Spec tooling: ``init``, ``validate``, ``schema``, ``--help`` and ``--version``."""

from __future__ import annotations

import json

import jsonschema
import pytest
import yaml
from typer.testing import CliRunner

from sea_hinf.cli import app
from sea_hinf.loading import find_spec_files, spec_json_schema
from sea_hinf.outputs.spec_template import spec_template
from tests.conftest import SPECS

runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


def test_init_output_passes_validate_and_synth(tmp_path):
    path = tmp_path / "my-sea.yaml"
    result = invoke("init", str(path))
    assert result.exit_code == 0, result.output
    assert path.read_text() == spec_template()
    result = invoke("validate", str(path))
    assert result.exit_code == 0 and "my-sea: ok" in result.output
    result = invoke("synth", str(path), "--out", str(tmp_path / "out"))
    assert result.exit_code == 0, result.output
    report = json.loads((tmp_path / "out" / "my-sea" / "report.json").read_text())
    assert report["verification"]["norm_within_gamma"]


def test_init_refuses_to_overwrite_without_force(tmp_path):
    path = tmp_path / "spec.yaml"
    path.write_text("mine")
    result = invoke("init", str(path))
    assert result.exit_code == 2
    assert "exists; use --force" in result.output
    assert path.read_text() == "mine"
    assert invoke("init", str(path), "--force").exit_code == 0
    assert path.read_text() == spec_template()
    assert [p.name for p in tmp_path.iterdir()] == ["spec.yaml"]  # no temporary left


def test_init_into_a_folder_is_refused(tmp_path):
    result = invoke("init", str(tmp_path))
    assert result.exit_code == 2 and "is a folder" in result.output


def test_validate_packaged_specs_by_default():
    result = invoke("validate")
    assert result.exit_code == 0, result.output
    assert result.output.count(": ok") == 3


def test_validate_gives_synths_message_and_exit_code(tmp_path):
    spec = tmp_path / "blind.yaml"
    spec.write_text(
        (SPECS / "paper-k300.yaml").read_text().replace("[1, 0, 1, 0]", "[link_velocity]")
    )
    checked = invoke("validate", str(spec))
    synthesized = invoke("synth", str(spec), "--out", str(tmp_path / "out"))
    assert checked.exit_code == synthesized.exit_code == 1
    assert "sensors cannot see the mode" in checked.output
    assert checked.output.strip() == synthesized.output.strip()


def test_schema_command_prints_the_schema():
    result = invoke("schema")
    assert result.exit_code == 0
    assert json.loads(result.output) == spec_json_schema()


@pytest.mark.parametrize(
    "path", [*find_spec_files([SPECS]), "template"], ids=lambda p: getattr(p, "name", p)
)
def test_schema_accepts_every_valid_spec(path):
    text = spec_template() if path == "template" else path.read_text()
    jsonschema.Draft202012Validator.check_schema(spec_json_schema())
    jsonschema.validate(yaml.safe_load(text), spec_json_schema())


def test_every_command_has_help_with_an_example():
    for command in app.registered_commands:
        name = command.name or command.callback.__name__
        result = invoke(name, "--help")
        assert result.exit_code == 0, name
        assert "Example: seahinf " + name in " ".join(result.output.split()), name
