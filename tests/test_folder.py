"""Output folders: seahinf replaces what it wrote, never anything else, and atomically."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from sea_hinf import pipeline
from sea_hinf.cli import app
from sea_hinf.errors import OutputError
from sea_hinf.outputs import design_files
from sea_hinf.outputs.folder import (
    MARKER,
    add_files,
    check_writable,
    is_seahinf_output,
    read_marker,
    write_folder_atomically,
)
from tests.conftest import ROOT, SPECS, paper_design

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
    return [p for p in root.rglob(".*") if p.name != MARKER]


def fill_with(files: dict[str, str]):
    def fill(folder: Path) -> None:
        for name, text in files.items():
            (folder / name).write_text(text)

    return fill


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


@pytest.mark.parametrize("moves_before_interrupt", [0, 3, 12])
def test_interrupt_amid_the_moves_restores_previous_output(
    out, monkeypatch, moves_before_interrupt
):
    (out / "paper-k300" / "notes.txt").write_text("mine")
    before = snapshot(out / "paper-k300")
    rename, calls = Path.rename, []

    def interrupted(self, target):
        if ".seahinf-" in f"{self}{target}":  # a move into or out of the staging folder
            calls.append(self)
            if len(calls) == moves_before_interrupt + 1:
                raise KeyboardInterrupt
        return rename(self, target)

    monkeypatch.setattr(Path, "rename", interrupted)
    assert synth(out).exit_code == 130
    monkeypatch.setattr(Path, "rename", rename)
    assert len(calls) > moves_before_interrupt  # the interrupt did land inside the commit
    assert snapshot(out / "paper-k300") == before
    assert hidden(out) == []


def test_design_folder_marker(out):
    folder = out / "paper-k300"
    marker = read_marker(folder)
    assert marker["tool"] == "seahinf" and marker["kind"] == "design"
    assert marker["files"] == sorted(p.name for p in folder.iterdir() if p.name != MARKER)


def test_foreign_folder_needs_force_and_keeps_its_files(out):
    foreign = out / "paper-k300"
    for path in foreign.iterdir():
        path.unlink()
    (foreign / "notes.txt").write_text("mine")
    result = synth(out)
    assert result.exit_code == 2
    assert "was not written by seahinf; use --force" in result.output
    assert snapshot(foreign) == {"notes.txt": b"mine"}
    assert synth(out, "--force").exit_code == 0
    assert (foreign / "report.json").is_file() and (foreign / "notes.txt").read_text() == "mine"


def test_rewrite_replaces_what_seahinf_wrote_and_nothing_else(out):
    folder = out / "paper-k300"
    (folder / "notes.txt").write_text("mine")
    marker = read_marker(folder)
    (folder / "sampled.png").write_text("from an older run")  # listed: seahinf wrote it
    marker["files"].append("sampled.png")
    (folder / MARKER).write_text(json.dumps(marker))
    assert synth(out).exit_code == 0
    assert not (folder / "sampled.png").exists()
    assert (folder / "notes.txt").read_text() == "mine"
    assert "notes.txt" not in read_marker(folder)["files"]


def test_a_file_of_a_seahinf_name_that_seahinf_did_not_write_is_never_overwritten(out):
    folder = out / "paper-k300"
    marker = read_marker(folder)
    marker["files"].remove("report.md")
    (folder / MARKER).write_text(json.dumps(marker))
    (folder / "report.md").write_text("my own report")
    for extra in ((), ("--force",)):
        result = synth(out, *extra)
        assert result.exit_code == 2 and "report.md: exists and was not written" in result.output
        assert (folder / "report.md").read_text() == "my own report"


@pytest.mark.parametrize(
    "marker",
    [
        {"tool": "other", "kind": "design", "files": []},
        {"tool": "seahinf", "kind": "thesis", "files": []},
        {"tool": "seahinf", "kind": "design", "files": ["../../paper.tex"]},
        {"tool": "seahinf", "kind": "design", "files": "paper.tex"},
        "not an object",
    ],
    ids=["other-tool", "unknown-kind", "path-in-files", "files-not-a-list", "not-an-object"],
)
def test_a_marker_without_the_right_content_proves_nothing(tmp_path, marker):
    (tmp_path / MARKER).write_text(json.dumps(marker))
    (tmp_path / "paper.tex").write_text("mine")
    assert read_marker(tmp_path) is None and not is_seahinf_output(tmp_path)
    with pytest.raises(OutputError, match="was not written by seahinf; use --force"):
        check_writable(tmp_path)


def test_output_folder_has_ordinary_permissions(out):
    mask = os.umask(0)
    os.umask(mask)
    assert (out / "paper-k300").stat().st_mode & 0o777 == 0o777 & ~mask


def test_add_files_keeps_the_other_files_and_lists_both(tmp_path):
    add_files(tmp_path, {"a.txt": b"1"}, "batch")
    (tmp_path / "mine.txt").write_text("mine")
    add_files(tmp_path, {"b.txt": b"2", "a.txt": b"3"}, "batch")
    assert read_marker(tmp_path)["files"] == ["a.txt", "b.txt"]
    assert (tmp_path / "a.txt").read_bytes() == b"3" and (tmp_path / "mine.txt").exists()
    with pytest.raises(OutputError, match=r"mine\.txt: exists and was not written by seahinf"):
        add_files(tmp_path, {"mine.txt": b"4"}, "batch", force=True)
    assert (tmp_path / "mine.txt").read_text() == "mine"


KILLED_WRITER = """
import sys, time
from pathlib import Path
from sea_hinf.outputs.folder import write_folder_atomically

def fill(folder):
    (folder / "half.txt").write_text("half")
    print("filling", flush=True)
    time.sleep(60)

write_folder_atomically(Path(sys.argv[1]), fill, "design")
"""


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["kill-9", "sigterm"])
def test_staging_of_a_killed_writer_is_removed_by_the_next_run(tmp_path, sig):
    target = tmp_path / "out" / "k"
    writer = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(target)], cwd=ROOT,
                              stdout=subprocess.PIPE, text=True)  # fmt: skip
    assert writer.stdout.readline() == "filling\n"
    writer.send_signal(sig)
    writer.wait(timeout=10)
    assert len(list(target.glob(".seahinf-*.tmp"))) == 1  # what the killed run left
    assert is_seahinf_output(tmp_path / "out")  # not a foreign folder for compare --out out
    write_folder_atomically(target, fill_with({"done.txt": "x"}), "design")
    assert sorted(p.name for p in target.iterdir()) == [MARKER, "done.txt"]


def test_staging_of_a_live_writer_is_left_alone(tmp_path):
    target = tmp_path / "k"
    target.mkdir()
    live = target / ".seahinf-live.tmp"
    live.mkdir()
    marker = {"tool": "seahinf", "kind": "temporary", "pid": os.getppid(), "host": os.uname()[1]}
    (live / MARKER).write_text(json.dumps(marker))
    write_folder_atomically(target, fill_with({"done.txt": "x"}), "design")
    assert live.is_dir()


def _write_concurrently(target: str, writer: int) -> str:
    try:
        files = {f"f{i}.txt": f"{writer}" for i in range(5)}
        write_folder_atomically(Path(target), fill_with(files), "sweep")
    except OutputError as exc:
        return f"error: {exc}"
    return "ok"


def test_concurrent_writers_take_turns_and_the_last_wins(tmp_path):
    target = tmp_path / "shared"
    context = multiprocessing.get_context("fork")
    with context.Pool(6) as pool:
        results = pool.starmap(_write_concurrently, [(str(target), w) for w in range(24)])
    assert results == ["ok"] * 24
    names = sorted(p.name for p in target.iterdir())
    assert names == [MARKER, *(f"f{i}.txt" for i in range(5))]  # no .old, no staging left
    assert len({(target / f"f{i}.txt").read_text() for i in range(5)}) == 1  # one writer's
    assert not list(tmp_path.glob(".*"))


def test_failed_first_write_leaves_no_folder(tmp_path):
    def fail(folder):
        (folder / "half.txt").write_text("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_folder_atomically(tmp_path / "new", fail, "design")
    assert list(tmp_path.iterdir()) == []


def test_a_rewrite_keeps_another_commands_folder_it_does_not_list(tmp_path):
    """Issue 28: schedule into o, synth into o/paper-k3000, schedule into o again deleted
    o/paper-k3000 (a marked sub-folder its marker did not list)."""
    o = tmp_path / "o"
    write_folder_atomically(o, fill_with({"schedule.md": "one"}), "schedule")
    write_folder_atomically(o / "paper-k3000", fill_with({"report.md": "synth"}), "design")
    write_folder_atomically(o, fill_with({"schedule.md": "two"}), "schedule")
    assert (o / "paper-k3000" / "report.md").read_text() == "synth"
    assert (o / "schedule.md").read_text() == "two"


def test_a_user_folder_with_a_copied_marker_keeps_its_files(tmp_path):
    o = tmp_path / "o"
    write_folder_atomically(o, fill_with({"comparison.md": "one"}), "comparison")
    mine = o / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    (mine / MARKER).write_text((o / MARKER).read_text().replace("comparison.md", "notes.txt"))
    write_folder_atomically(o, fill_with({"comparison.md": "two"}), "comparison")
    assert (mine / "notes.txt").read_text() == "keep"


def test_a_symlinked_marker_is_no_marker(tmp_path):
    """A marker linked from another folder listing ``notes.txt`` removed the user's file."""
    other, o = tmp_path / "other", tmp_path / "o"
    write_folder_atomically(other, fill_with({"notes.txt": "seahinf's"}), "design")
    o.mkdir()
    (o / "notes.txt").write_text("the user's")
    (o / MARKER).symlink_to(other / MARKER)
    assert read_marker(o) is None
    for force in (False, True):  # not seahinf's folder; with --force the link is in the way
        with pytest.raises(OutputError):
            write_folder_atomically(o, fill_with({"report.md": "x"}), "design", force=force)
    assert (o / "notes.txt").read_text() == "the user's"


def _killed_amid_the_moves(target: str, moves: int) -> None:
    """A child that rewrites ``target`` and dies like kill -9 after ``moves`` moves."""
    from sea_hinf.outputs import folder

    real, count = folder.move, [0]

    def move(source, destination, journal):
        if count[0] == moves:
            os._exit(137)
        count[0] += 1
        real(source, destination, journal)

    folder.move = move
    write_folder_atomically(Path(target), fill_with({f"f{i}.txt": "new" for i in range(20)}),
                            "design")  # fmt: skip


@pytest.mark.parametrize("moves", [3, 21, 30])  # amid the eviction, after it, amid the install
def test_a_run_killed_amid_the_moves_loses_nothing(tmp_path, moves):
    """Issue 28: kill -9 during a commit left the previous files in the staging folder, and
    the next run deleted them with it. Its journal now puts them back first."""
    target = tmp_path / "out"
    write_folder_atomically(target, fill_with({f"f{i}.txt": "old" for i in range(20)}), "design")
    child = multiprocessing.get_context("fork").Process(
        target=_killed_amid_the_moves, args=(str(target), moves)
    )
    child.start()
    child.join()
    assert child.exitcode == 137
    assert len(list(target.glob(".seahinf-*.tmp"))) == 1  # the killed run's staging folder

    def fail(folder: Path) -> None:
        raise RuntimeError("the next run fails too")

    with pytest.raises(RuntimeError):
        write_folder_atomically(target, fail, "design")
    assert {p.name: p.read_text() for p in target.glob("f*.txt")} == {
        f"f{i}.txt": "old" for i in range(20)
    }
    write_folder_atomically(target, fill_with({"g.txt": "next"}), "design")
    assert sorted(p.name for p in target.iterdir()) == [MARKER, "g.txt"]


def test_an_interrupt_as_the_staging_folder_is_made_leaves_nothing(tmp_path, monkeypatch):
    """Issue 28: a SIGINT within about 1 ms of the staging folder's creation left it behind,
    once without a marker, and such a folder survived every later run."""
    from sea_hinf.outputs import folder

    target = tmp_path / "out"
    write_folder_atomically(target, fill_with({"a.txt": "one"}), "design")
    (target / ".seahinf-abandoned.tmp").mkdir()  # a run killed before it marked its folder
    real = folder.tempfile.mkdtemp

    def interrupted(*args, **kwargs):
        real(*args, **kwargs)
        raise KeyboardInterrupt  # after the folder exists, before it is marked

    monkeypatch.setattr(folder.tempfile, "mkdtemp", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_folder_atomically(target, fill_with({"a.txt": "two"}), "design")
    monkeypatch.undo()
    write_folder_atomically(target, fill_with({"a.txt": "two"}), "design")
    assert sorted(p.name for p in target.iterdir()) == [MARKER, "a.txt"]


def test_sigterm_is_an_interrupt_of_the_command(tmp_path):
    """Issue 28: synth and schedule did not handle SIGTERM (rc -15, nothing undone)."""
    code = (
        "import time\n"
        "from sea_hinf.cli.common import run_guarded\n"
        "def body():\n"
        "    print('ready', flush=True)\n"
        "    time.sleep(30)\n"
        "    return 0\n"
        "try:\n"
        "    run_guarded(body, False)\n"
        "except Exception as exit:  # typer.Exit, outside an app\n"
        "    raise SystemExit(exit.exit_code)\n"
    )
    process = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)  # fmt: skip
    assert process.stdout.readline().strip() == "ready"
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=20)
    assert process.returncode == 130 and "terminated" in err
