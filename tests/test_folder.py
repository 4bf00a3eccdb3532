"""Atomic output folders through ``synth``: failures and interrupts lose nothing."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

from sea_hinf import pipeline
from sea_hinf.cli import app
from sea_hinf.outputs import design_files
from tests.conftest import SPECS, paper_design

SPEC = str(SPECS / "paper-k300.yaml")


@pytest.fixture
def out(tmp_path, monkeypatch):
    """An output root holding a good previous result.

    Designs come from the session cache and plots are left out: both are slow and
    neither matters to how the folder is written.
    """
    monkeypatch.setattr(pipeline, "design", lambda spec, *args, **kwargs: paper_design(300))
    write = design_files.write_design_files
    monkeypatch.setattr(
        pipeline, "write_design_files", lambda d, folder, *a: write(d, folder, False)
    )
    root = tmp_path / "out"
    assert synth(root).exit_code == 0
    return root


def synth(root: Path, *extra: str):
    return CliRunner().invoke(app, ["synth", SPEC, "--out", str(root), *extra])


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def hidden(root: Path) -> list[Path]:
    return [p for p in root.iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize(
    ("failure", "exit_code", "message"),
    [
        (OSError(28, "No space left on device"), 2, "cannot write output: No space left"),
        (RuntimeError("a bug"), 3, "internal error: RuntimeError: a bug"),
        (KeyboardInterrupt(), 130, "interrupted"),
    ],
    ids=["disk-full", "bug", "ctrl-c"],
)
def test_failure_mid_write_keeps_previous_output(out, monkeypatch, failure, exit_code, message):
    before = snapshot(out / "paper-k300")

    def fail(*args, **kwargs):
        raise failure

    monkeypatch.setattr(design_files, "write_report", fail)  # after the controller files
    result = synth(out)
    assert result.exit_code == exit_code
    assert message in result.output and "Traceback" not in result.output
    assert snapshot(out / "paper-k300") == before
    assert hidden(out) == []


def test_interrupt_between_the_renames_restores_previous_output(out, monkeypatch):
    before = snapshot(out / "paper-k300")
    rename = Path.rename

    def interrupted(self, target):
        if self.name.endswith(".tmp"):  # the new folder moving into place
            raise KeyboardInterrupt
        return rename(self, target)

    monkeypatch.setattr(Path, "rename", interrupted)
    assert synth(out).exit_code == 130
    monkeypatch.setattr(Path, "rename", rename)
    assert snapshot(out / "paper-k300") == before
    assert hidden(out) == []


def test_foreign_folder_is_refused_without_force(out):
    foreign = out / "paper-k300"
    for path in foreign.iterdir():
        path.unlink()
    (foreign / "notes.txt").write_text("mine")
    result = synth(out)
    assert result.exit_code == 2
    assert "was not written by seahinf; use --force" in result.output
    assert snapshot(foreign) == {"notes.txt": b"mine"}
    assert synth(out, "--force").exit_code == 0
    assert (foreign / "report.json").is_file() and not (foreign / "notes.txt").exists()


def test_own_output_is_replaced_without_force(out):
    (out / "paper-k300" / "stale.txt").write_text("from an older run")
    assert synth(out).exit_code == 0
    assert not (out / "paper-k300" / "stale.txt").exists()


def test_output_folder_has_ordinary_permissions(out):
    mask = os.umask(0)
    os.umask(mask)
    assert (out / "paper-k300").stat().st_mode & 0o777 == 0o777 & ~mask
