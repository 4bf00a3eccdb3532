"""``seahinf batch`` end to end: verdicts, isolation, summaries, determinism, interruption."""

from __future__ import annotations

import faulthandler
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from typer.testing import CliRunner

import sea_hinf.batch as batch_module
from sea_hinf.batch import BatchOptions, prepare_jobs, run_batch
from sea_hinf.batch_outcomes import BatchResult, SpecOutcome
from sea_hinf.cli import app
from sea_hinf.cli.batch import LiveProgress
from sea_hinf.isolation import Computed, Status
from sea_hinf.outputs.summary import render_junit, render_progress
from tests.conftest import ROOT, SPECS, paper_design

runner = CliRunner()
PAPER = ("paper-k300", "paper-k3000", "paper-k4500")
DETERMINISTIC = ("controller.json", "report.json")
MIXED = pytest.mark.xdist_group("batch-mixed")
"""The tests that read :func:`mixed_batch`: on one xdist worker, so that it runs once."""


def write_spec(folder: Path, file: str, name: str, extra: str = "", source: str = "paper-k300"):
    """Write a paper spec under another name, with YAML appended."""
    text = (SPECS / f"{source}.yaml").read_text().replace(f"name: {source}", f"name: {name}")
    path = folder / file
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text + extra)
    return path


@pytest.fixture(scope="module")
def mixed_batch(tmp_path_factory):
    """Paper specs, a spec missing a requirement, a broken one and a duplicate name."""
    specs = tmp_path_factory.mktemp("specs")
    for name in PAPER:
        shutil.copy(SPECS / f"{name}.yaml", specs)
    write_spec(specs, "strict.yml", "strict", "requirements:\n  max_tracking_error: 0.001\n",
               source="paper-k3000")  # fmt: skip
    (specs / "broken.yaml").write_text("name: broken\nactuator: [1, 2\n")
    write_spec(specs, "more/again.yaml", "paper-k300")
    (specs / "notes.txt").write_text("not a spec")
    out = tmp_path_factory.mktemp("out")
    result = runner.invoke(
        app, ["batch", str(specs), "--out", str(out), "--jobs", "2", "--no-plots"]
    )
    return specs, out, result


@MIXED
def test_mixed_batch_exit_code_2_and_outputs_for_every_valid_spec(mixed_batch):
    _, out, result = mixed_batch
    assert result.exit_code == 2, result.output
    for folder in ("paper-k300~1", "paper-k300~2", "paper-k3000", "paper-k4500", "strict"):
        report = json.loads((out / folder / "report.json").read_text())
        assert report["verification"]["closed_loop_stable"]
        assert (out / folder / "controller.json").is_file()
    assert not (out / "broken").exists()
    assert not list(out.glob(".*.tmp"))


@MIXED
def test_junit_names_every_spec_and_why(mixed_batch):
    _, out, _ = mixed_batch
    suite = ET.parse(out / "junit.xml").getroot().find("testsuite")
    cases = {case.get("name"): case for case in suite.iter("testcase")}
    assert set(cases) == {"broken", "paper-k300~1", "paper-k300~2", "paper-k3000",
                          "paper-k4500", "strict"}  # fmt: skip
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("6", "1", "1")
    failure = cases["strict"].find("failure")
    assert failure.get("type") == "missed" and "max_tracking_error" in failure.get("message")
    error = cases["broken"].find("error")
    assert error.get("type") == "invalid" and "YAML syntax error" in error.get("message")
    for name in ("paper-k3000", "paper-k4500", "paper-k300~1"):
        assert len(cases[name]) == 0  # passed: no failure, error or skipped element


@MIXED
def test_summary_files_and_terminal_output(mixed_batch):
    specs, out, result = mixed_batch
    summary = json.loads((out / "summary.json").read_text())
    assert summary["exit_code"] == 2 and not summary["interrupted"]
    assert summary["counts"] == {"passed": 4, "failed": 0, "missed": 1, "invalid": 1,
                                 "crashed": 0, "timeout": 0, "not_run": 0}  # fmt: skip
    by_label = {s["label"]: s for s in summary["specs"]}
    assert by_label["strict"]["status"] == "missed"
    assert [c["name"] for c in by_label["strict"]["checks"] if not c["passed"]] == [
        "max_tracking_error"
    ]
    shared = by_label["paper-k300~1"]  # sorted by resolved path: more/ before paper-k300
    assert shared["source"] == str(specs / "more" / "again.yaml")
    assert "shared by" in shared["note"]
    markdown = (out / "summary.md").read_text()
    assert "[strict](strict/report.md) | missed" in markdown
    # not a terminal: one plain line per finished spec, then the table
    assert result.output.count("[") >= 6 and "] missed strict (" in result.output
    assert "6 specs: 4 passed, 1 missed, 1 invalid; exit code 2" in result.output


@MIXED
def test_same_spec_same_bytes_whatever_the_job_count(mixed_batch, tmp_path):
    specs, parallel, _ = mixed_batch
    options = BatchOptions(out=tmp_path, jobs=1, plots=False)
    result = run_batch([specs / "paper-k4500.yaml", specs / "paper-k3000.yaml"], options)
    assert result.exit_code() == 0
    for name in ("paper-k3000", "paper-k4500"):
        for file in DETERMINISTIC:
            assert (tmp_path / name / file).read_bytes() == (parallel / name / file).read_bytes()


def misbehave(monkeypatch):
    """Make the design of specs named hang/segfault/bug misbehave (in the forked workers).

    paper-k300 gets its cached design, computed here before the workers fork, so that it
    finishes well within a short timeout even on a loaded machine.
    """
    real = batch_module.design
    cached = paper_design(300)

    def design(spec):
        if spec == cached.spec:
            return cached
        if spec.name == "hang":
            time.sleep(60)
        if spec.name == "segfault":
            faulthandler.disable()  # pytest's traceback dump would only clutter the log
            os.kill(os.getpid(), signal.SIGSEGV)
        if spec.name == "bug":
            raise ZeroDivisionError("injected")
        return real(spec)

    monkeypatch.setattr(batch_module, "design", design)


def test_timeout_kills_the_stuck_worker_and_the_rest_runs(monkeypatch, tmp_path):
    misbehave(monkeypatch)
    specs = [write_spec(tmp_path, "hang.yaml", "hang"), SPECS / "paper-k300.yaml"]
    started = time.monotonic()
    result = run_batch(specs, BatchOptions(out=tmp_path / "out", jobs=2, timeout=1.0, plots=False))
    assert time.monotonic() - started < 30  # the sleeping worker did not run its 60 s
    assert [o.status for o in result.outcomes] == ["timeout", "passed"]
    assert "timeout of 1 s" in result.outcomes[0].message
    assert result.exit_code() == 1
    assert not (tmp_path / "out" / "hang").exists()


def test_crashes_are_isolated_and_reported(monkeypatch, tmp_path):
    misbehave(monkeypatch)
    specs = [write_spec(tmp_path, f"{n}.yaml", n) for n in ("segfault", "bug")]
    specs.append(SPECS / "paper-k300.yaml")
    out = tmp_path / "out"
    result = run_batch(specs, BatchOptions(out=out, jobs=2, plots=False))
    segfault, bug, fine = result.outcomes
    assert (segfault.status, bug.status, fine.status) == ("crashed", "crashed", "passed")
    assert "killed by SIGSEGV" in segfault.message
    assert "ZeroDivisionError: injected" in bug.message
    assert (out / "paper-k300" / "report.json").is_file()
    errors = ET.parse(out / "junit.xml").getroot().iter("error")
    assert sorted(e.get("type") for e in errors) == ["crashed", "crashed"]


def test_sigint_mid_batch_keeps_finished_outputs_and_lists_the_rest(tmp_path):
    specs = tmp_path / "specs"
    for i in range(5):
        write_spec(specs, f"s{i}.yaml", f"s{i}", source="paper-k3000")
    out, scratch = tmp_path / "out", tmp_path / "tmp"
    scratch.mkdir()
    command = [sys.executable, "-m", "sea_hinf.cli", "batch", str(specs), "--out", str(out),
               "--jobs", "1", "--no-plots"]  # fmt: skip
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, env={**os.environ, "TMPDIR": str(scratch)})  # fmt: skip
    first = process.stdout.readline()
    assert first.startswith("[1/5] passed"), first
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True
    statuses = {s["label"]: s["status"] for s in summary["specs"]}
    not_run = [label for label, status in statuses.items() if status == "not_run"]
    assert not_run and set(statuses.values()) <= {"passed", "not_run"}
    for label, status in statuses.items():
        folder = out / label
        if status == "passed":
            assert json.loads((folder / "report.json").read_text())["name"] == label
            assert json.loads((folder / "controller.json").read_text())["outputs"] == ["u"]
        else:
            assert not folder.exists()
    assert not list(out.rglob(".*.tmp")) and not list(out.rglob(".*.old"))  # nothing half-moved
    assert not list(scratch.iterdir())  # nor any worker's scratch files
    skipped = list(ET.parse(out / "junit.xml").getroot().iter("skipped"))
    assert len(skipped) == len(not_run)


@MIXED
def test_dask_cluster_gives_the_same_files(mixed_batch, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    specs, local, _ = mixed_batch
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        result = runner.invoke(
            app,
            ["batch", str(specs / "paper-k300.yaml"), str(specs / "paper-k4500.yaml"),
             str(specs / "strict.yml"), "--out", str(tmp_path), "--no-plots",
             "--scheduler", cluster.scheduler_address],
        )  # fmt: skip
    assert result.exit_code == 1, result.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [s["status"] for s in summary["specs"]] == ["passed", "passed", "missed"]
    for folder, local_folder in (("paper-k300", "paper-k300~1"), ("paper-k4500", "paper-k4500"),
                                 ("strict", "strict")):  # fmt: skip
        for file in DETERMINISTIC:
            ours, theirs = tmp_path / folder / file, local / local_folder / file
            assert ours.read_bytes() == theirs.read_bytes()


def test_scheduler_without_dask_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    spec = str(SPECS / "paper-k300.yaml")
    result = runner.invoke(
        app, ["batch", spec, "--out", str(tmp_path), "--scheduler", "tcp://nowhere:1"]
    )
    assert result.exit_code == 2
    assert "--scheduler needs Dask" in result.output and "Traceback" not in result.output


def test_foreign_output_folder_makes_that_spec_invalid(tmp_path):
    (tmp_path / "paper-k300").mkdir()
    (tmp_path / "paper-k300" / "thesis.tex").write_text("mine")
    jobs, ended = prepare_jobs([SPECS / "paper-k300.yaml"], BatchOptions(out=tmp_path))
    assert not jobs and ended[0].status == "invalid"
    assert "was not written by seahinf; use --force" in ended[0].message


def test_no_spec_files_is_bad_input(tmp_path):
    result = runner.invoke(app, ["batch", str(tmp_path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and "no *.yaml or *.yml spec files" in result.output


@pytest.mark.parametrize(
    ("missing", "lines"),
    [
        (["designs"], ["designs: no such file or folder"]),
        (["designs", "more.yaml"], ["designs: no such file or folder",
                                    "more.yaml: no such file or folder"]),
    ],
)  # fmt: skip
def test_a_missing_path_is_bad_input_before_anything_runs(tmp_path, missing, lines):
    """The README's `batch specs/ designs/` used to count the missing folder as a spec."""
    paths = [str(SPECS / "paper-k300.yaml"), *(str(tmp_path / m) for m in missing)]
    out = tmp_path / "out"
    result = runner.invoke(app, ["batch", *paths, "--out", str(out)])
    assert result.exit_code == 2
    assert result.output.splitlines() == [
        line.replace(m, str(tmp_path / m), 1) for line, m in zip(lines, missing, strict=True)
    ]
    assert not out.exists()  # nothing ran, no summary


def test_batch_reports_the_specs_running_now(monkeypatch, tmp_path):
    """The progress line showed only the last finished spec, never the ones running."""

    def compute_design(spec, plots):  # what runs is not what this test is about
        time.sleep(0.05)
        return Computed(Status.PASSED)

    monkeypatch.setattr(batch_module, "compute_design", compute_design)
    specs = [write_spec(tmp_path, f"s{i}.yaml", f"s{i}") for i in range(3)]
    heard: list[list[str]] = []
    run_batch(specs, BatchOptions(out=tmp_path / "out", jobs=2, plots=False), None, heard.append)
    assert heard[0] == ["s0", "s1"] and heard[-1] == []
    assert any(len(h) == 2 and "s2" in h for h in heard)  # starts as s0 or s1 ends


def test_live_progress_names_the_running_specs():
    line = LiveProgress(time.monotonic())
    line.set_running(["paper-k300", "paper-k3000"])
    assert line.render().endswith("running: paper-k300, paper-k3000")
    line.update(["passed"], 3, "paper-k4500")
    assert "running: paper-k300, paper-k3000  last: paper-k4500" in line.render()


@pytest.mark.parametrize(
    ("statuses", "interrupted", "code"),
    [
        (["passed", "passed"], False, 0),
        (["passed", "missed"], False, 1),
        (["failed", "passed"], False, 1),
        (["timeout", "crashed"], False, 1),
        (["missed", "invalid", "failed"], False, 2),
        (["passed", "not_run"], True, 130),
    ],
)
def test_exit_codes(statuses, interrupted, code):
    outcomes = [SpecOutcome(f"{i}.yaml", str(i), s) for i, s in enumerate(statuses)]
    assert BatchResult(outcomes, interrupted).exit_code() == code


def test_progress_line_counts_passed_failed_invalid():
    line = render_progress(["passed", "passed", "invalid", "timeout"], 8, width=8)
    assert line == "[####....] 4/8  passed 2  failed 0  invalid 1  timeout 1"


def test_reading_a_spec_is_covered_by_the_timeout_and_the_isolation(monkeypatch, tmp_path):
    """A FIFO among the specs used to hang the whole batch, whatever --timeout said."""
    real = batch_module.load_spec

    def load_spec(path):
        if path.name == "crash.yaml":
            faulthandler.disable()
            os.kill(os.getpid(), signal.SIGSEGV)
        return real(path)

    monkeypatch.setattr(batch_module, "load_spec", load_spec)
    misbehave(monkeypatch)
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    specs = [fifo, write_spec(tmp_path, "crash.yaml", "crash"), SPECS / "paper-k300.yaml"]
    started = time.monotonic()
    result = run_batch(specs, BatchOptions(out=tmp_path / "out", jobs=3, timeout=2.0, plots=False))
    assert time.monotonic() - started < 30
    fifo_outcome, crash, fine = result.outcomes
    assert fifo_outcome.status in ("timeout", "invalid")  # invalid once load_spec refuses FIFOs
    assert crash.status == "crashed" and "SIGSEGV" in crash.message
    assert (fine.status, fine.label) == ("passed", "paper-k300")


def test_a_worker_killed_while_writing_leaves_no_scratch_files(monkeypatch, tmp_path):
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    misbehave(monkeypatch)
    real = batch_module.write_design_files

    def write_design_files(design, folder, *args, **kwargs):
        (Path(folder) / "half-written.png").write_bytes(b"png")
        time.sleep(60)
        return real(design, folder, *args, **kwargs)

    monkeypatch.setattr(batch_module, "write_design_files", write_design_files)
    options = BatchOptions(out=tmp_path / "out", jobs=1, timeout=1.0, plots=False)
    result = run_batch([SPECS / "paper-k300.yaml"], options)
    assert [o.status for o in result.outcomes] == ["timeout"]
    assert list(scratch.iterdir()) == []


def test_a_worker_killed_by_the_group_sigterm_is_not_run_not_crashed(monkeypatch, tmp_path):
    """SIGTERM sent to the whole group kills a worker as the batch itself is being stopped."""
    misbehave(monkeypatch)
    real = batch_module.design

    def design(spec):
        if spec.name == "victim":  # the group signal: the batch's share, then the worker's
            os.kill(os.getppid(), signal.SIGTERM)
            os.kill(os.getpid(), signal.SIGTERM)
        return real(spec)

    monkeypatch.setattr(batch_module, "design", design)
    specs = [write_spec(tmp_path, "victim.yaml", "victim")]
    result = run_batch(specs, BatchOptions(out=tmp_path / "out", jobs=1, plots=False))
    assert result.interrupted and [o.status for o in result.outcomes] == ["not_run"]


def test_junit_time_is_the_batch_wall_time_and_each_case_its_own():
    specs = [{"label": f"s{i}", "source": f"s{i}.yaml", "status": "passed", "seconds": t,
              "message": "", "folder": f"s{i}"} for i, t in enumerate((1.25, 2.5))]  # fmt: skip
    root = ET.fromstring(render_junit({"specs": specs, "seconds": 2.75}).split("\n", 1)[1])
    assert root.get("time") == root.find("testsuite").get("time") == "2.750"
    assert [case.get("time") for case in root.iter("testcase")] == ["1.250", "2.500"]


def test_interrupted_dask_batch_stops_the_running_design(monkeypatch, tmp_path):
    """Ctrl-C used to leave the forked design running on the worker until its timeout."""
    distributed = pytest.importorskip("dask.distributed")
    started = tmp_path / "pid"

    def design(spec):
        started.write_text(str(os.getpid()))
        time.sleep(30)

    monkeypatch.setattr(batch_module, "design", design)

    def interrupt_once_running() -> None:
        deadline = time.monotonic() + 20
        while not started.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGINT)

    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        threading.Thread(target=interrupt_once_running, daemon=True).start()
        options = BatchOptions(out=tmp_path / "out", plots=False, timeout=40,
                               scheduler=cluster.scheduler_address)  # fmt: skip
        result = run_batch([SPECS / "paper-k300.yaml"], options)
        assert result.interrupted
        pid = int(started.read_text())
        deadline = time.monotonic() + 5
        while _alive(pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(pid)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True
