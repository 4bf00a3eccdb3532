"""End to end through the CLI: a user's files in an output folder are never lost or leaked.

The designs come from the session cache and the plots are stubbed out: neither matters to
which files a command removes, overwrites or embeds, and both are slow.
"""

from __future__ import annotations

import base64
import dataclasses
import json
from functools import cache
from pathlib import Path

import pytest
from typer.testing import CliRunner

import sea_hinf.batch as batch_module
from sea_hinf import pipeline
from sea_hinf.cli import app
from sea_hinf.outputs import comparison as comparison_files
from sea_hinf.outputs import design_files
from sea_hinf.pipeline import Comparison, design_baseline
from tests.conftest import SPECS, paper_design, paper_spec

SPEC = str(SPECS / "paper-k300.yaml")
PRIVATE_PNG = b"\x89PNG\r\n\x1a\nsomeone's private chart"


@cache
def cached_comparison() -> Comparison:
    spec = paper_spec(300)
    return Comparison(spec, paper_design(300), None, design_baseline(spec), None)


@pytest.fixture
def computed(monkeypatch) -> list[str]:
    """Stub the slow parts; return the list of what was computed (to check nothing was)."""
    calls: list[str] = []
    write = design_files.write_design_files

    def compare(spec, *args, **kwargs):
        calls.append("compare")
        return cached_comparison()

    def design(spec, *args, **kwargs):
        calls.append("design")
        return dataclasses.replace(paper_design(300), spec=spec)  # the spec's description

    def sweep(*args, **kwargs):
        calls.append("sweep")
        raise AssertionError("the output folder is checked before sweeping")

    def stub_plots(*args):
        (args[-1] / "compare_step.png").write_bytes(b"png")

    monkeypatch.setattr(pipeline, "compare", compare)
    monkeypatch.setattr(pipeline, "design", design)
    monkeypatch.setattr(pipeline, "sweep", sweep)
    monkeypatch.setattr(batch_module, "design", design)
    monkeypatch.setattr(pipeline, "write_design_files", lambda d, f, *a: write(d, f, False))
    monkeypatch.setattr(comparison_files, "write_design_files", lambda d, f, *a: write(d, f, False))
    monkeypatch.setattr(comparison_files, "write_case_plots", stub_plots)
    monkeypatch.setattr(comparison_files, "write_summary_plots", stub_plots)
    return calls


def run(*args: str):
    return CliRunner().invoke(app, list(args))


def tree(folder: Path) -> dict[str, bytes | None]:
    """Every path below ``folder`` with its bytes (None for folders)."""
    return {
        str(p.relative_to(folder)): None if p.is_dir() else p.read_bytes()
        for p in sorted(folder.rglob("*"))
    }


@pytest.fixture
def project(tmp_path) -> Path:
    """The issue's reproduction: a user's folder with a summary.json of another tool."""
    proj = tmp_path / "proj"
    (proj / "data").mkdir(parents=True)
    (proj / "summary.json").write_text('{"tool":"other"}')
    (proj / "paper.tex").write_text("\\documentclass{article}")
    return proj


def assert_kept(before: dict, folder: Path) -> None:
    after = tree(folder)
    assert {k: after.get(k, "gone") for k in before} == before


def test_compare_refuses_a_users_folder_before_designing(project, computed):
    before = tree(project)
    result = run("compare", SPEC, "--out", str(project))
    assert result.exit_code == 2, result.output
    assert "was not written by seahinf; use --force" in result.output
    assert computed == [] and tree(project) == before


@pytest.mark.parametrize("reruns", [("--force",), ()], ids=["again-force", "again-plain"])
def test_compare_with_force_writes_beside_the_users_files_and_never_removes_them(
    project, computed, reruns
):
    before = tree(project)
    result = run("compare", SPEC, "--out", str(project), "--force")
    assert result.exit_code == 0, result.output
    assert (project / "comparison.md").is_file() and (
        project / "paper-k300" / "report.json"
    ).is_file()
    assert_kept(before, project)
    result = run("compare", SPEC, "--out", str(project), *reruns)  # now seahinf's folder
    assert result.exit_code == 0, result.output
    assert_kept(before, project)


def test_sweep_refuses_a_users_folder_before_designing(project, computed):
    before = tree(project)
    result = run("sweep", SPEC, "--stiffness", "300:600:2", "--out", str(project))
    assert result.exit_code == 2 and "was not written by seahinf" in result.output
    assert computed == [] and tree(project) == before


@pytest.mark.parametrize(
    ("force", "message"),
    [((), "out: exists and was not written by seahinf; use --force"),
     (("--force",), "summary.md: exists and was not written by seahinf; move it away")],
    ids=["plain", "force"],
)  # fmt: skip
def test_batch_never_overwrites_a_users_summary_file(tmp_path, computed, force, message):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.md").write_text("my notes")
    result = run("batch", SPEC, "--out", str(out), "--no-plots", *force)
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert computed == [] and tree(out) == {"summary.md": b"my notes"}


def test_batch_summary_does_not_make_the_users_files_deletable(tmp_path, computed):
    out = tmp_path / "out"
    out.mkdir()
    (out / "paper.tex").write_text("mine")
    assert run("batch", SPEC, "--out", str(out), "--no-plots").exit_code == 2  # not seahinf's
    result = run("batch", SPEC, "--out", str(out), "--no-plots", "--force")
    assert result.exit_code == 0, result.output
    assert (out / "summary.json").is_file() and (out / "paper-k300" / "report.json").is_file()
    result = run("compare", SPEC, "--out", str(out))  # seahinf's now: no --force needed
    assert result.exit_code == 0, result.output
    assert (out / "paper.tex").read_text() == "mine"
    assert not (out / "summary.json").exists()  # seahinf's own summary is replaced


def test_synth_force_keeps_a_users_file_in_the_design_folder(tmp_path, computed):
    folder = tmp_path / "out" / "paper-k300"
    folder.mkdir(parents=True)
    (folder / "notes.txt").write_text("mine")
    assert run("synth", SPEC, "--out", str(tmp_path / "out")).exit_code == 2
    assert run("synth", SPEC, "--out", str(tmp_path / "out"), "--force").exit_code == 0
    assert (folder / "notes.txt").read_text() == "mine" and (folder / "report.json").is_file()


@pytest.mark.parametrize("command", ["compare", "sweep"])
def test_out_dot_is_refused_up_front_when_the_folder_is_the_users(
    tmp_path, monkeypatch, computed, command
):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "thesis.tex").write_text("mine")
    sweep_args = ["--stiffness", "300:600:2"] if command == "sweep" else []
    result = run(command, SPEC, *sweep_args, "--out", ".")
    assert result.exit_code == 2 and "was not written by seahinf" in result.output
    assert computed == [] and tree(tmp_path) == {"thesis.tex": b"mine"}


def test_compare_out_dot_works(tmp_path, monkeypatch, computed):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    for _ in range(2):  # the second run replaces the first
        result = run("compare", SPEC, "--out", ".")
        assert result.exit_code == 0, result.output
    assert (work / "comparison.md").is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["work"]  # nothing beside it
    assert not list(work.rglob(".*.tmp")) and not list(work.rglob(".*.old"))


def test_report_html_embeds_no_file_named_in_the_description(tmp_path, computed):
    private = tmp_path / "private.png"
    private.write_bytes(PRIVATE_PNG)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "private.png").write_bytes(PRIVATE_PNG)
    description = f"![chart]({private})\n\n![up](../private.png)\n\n![near](./private.png)"
    spec = tmp_path / "spec.yaml"
    text = Path(SPEC).read_text()
    original = next(line for line in text.splitlines() if line.startswith("description:"))
    spec.write_text(text.replace(original, f"description: {json.dumps(description)}"))
    result = run("synth", str(spec), "--out", str(tmp_path / "out"))
    assert result.exit_code == 0, result.output
    page = (tmp_path / "out" / "paper-k300" / "report.html").read_text()
    assert "\\!\\[chart\\]" in (tmp_path / "out" / "paper-k300" / "report.md").read_text()
    assert base64.b64encode(PRIVATE_PNG).decode() not in page and "data:image" not in page
    for image in ("![chart](", "![up](../private.png)", "![near](./private.png)"):
        assert image in page  # user text, shown as written
