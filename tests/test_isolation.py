"""Forked workers: many tasks per worker, and a crash or a timeout costs only its own task."""

from __future__ import annotations

import faulthandler
import os
import signal
import threading
import time

import pytest

from sea_hinf.isolation import Computed, Status, StopRequest, Worker, run_children, run_split


def pid() -> int:
    return os.getpid()


def segfault() -> None:
    faulthandler.disable()  # pytest's traceback dump would only clutter the log
    os.kill(os.getpid(), signal.SIGSEGV)


def hang() -> None:
    time.sleep(60)


def fail() -> None:
    raise ZeroDivisionError("injected")


def run(funcs: list, jobs: int, timeout: float | None = None) -> list:
    """Run the functions as tasks; return what each gave, in task order."""
    results: dict[int, object] = {}
    tasks = [(index, func, ()) for index, func in enumerate(funcs)]
    run_children(tasks, jobs, timeout, StopRequest(), results.__setitem__)
    return [results[i] for i in range(len(funcs))]


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_worker_runs_many_tasks(jobs):
    """Every task used to fork its own child, whose OpenBLAS re-created (and spun) threads."""
    pids = run([pid] * 6, jobs)
    assert os.getpid() not in pids
    assert len(set(pids)) == jobs


@pytest.mark.parametrize(
    ("bad", "timeout", "status", "message"),
    [
        (segfault, None, Status.CRASHED, "worker died (killed by SIGSEGV) without a result"),
        (fail, None, Status.CRASHED, "ZeroDivisionError: injected"),
        (hang, 0.5, Status.TIMEOUT, "killed after the timeout of 0.5 s"),
    ],
)
def test_a_bad_task_ends_alone_and_the_next_runs(bad, timeout, status, message):
    first, verdict, last = run([pid, bad, pid], 1, timeout)
    assert isinstance(verdict, Computed) and verdict.status == status
    assert message in verdict.message
    assert isinstance(first, int) and isinstance(last, int)
    assert (last == first) == (bad is fail)  # a dead or killed worker is replaced


def test_a_killed_worker_leaves_no_scratch_folder():
    worker = Worker([(0, hang, ())])
    worker.start(0)
    assert not worker.ready(0.05)
    verdict = worker.kill_for_timeout(0.05)
    assert verdict.status == Status.TIMEOUT and not worker.scratch.exists()


def _record(folder, name: str):
    """A task that writes the pid it ran in to ``folder/name``."""
    return lambda: (folder / name).write_text(str(os.getpid()))


@pytest.mark.parametrize("count", [1, 2, 3, 7])
def test_split_tasks_each_run_once_and_half_in_a_child(tmp_path, count):
    tasks = [_record(tmp_path, f"t{i}") for i in range(count)]
    run_split(tasks)
    pids = [int((tmp_path / f"t{i}").read_text()) for i in range(count)]
    here = [p == os.getpid() for p in pids]
    assert here[0::2] == [True] * len(here[0::2])  # every other one here, the rest forked
    assert not any(here[1::2]) and len(set(pids[1::2])) <= 1


class UnpicklableError(Exception):
    def __init__(self) -> None:
        super().__init__("holds a lock")
        self.lock = threading.Lock()


def fail_unpicklably() -> None:
    raise UnpicklableError


@pytest.mark.parametrize(
    ("bad", "raised", "message"),
    [
        (fail, ZeroDivisionError, "injected"),
        (fail_unpicklably, RuntimeError, "UnpicklableError: holds a lock"),
        (segfault, RuntimeError, "killed by SIGSEGV"),
    ],
)
def test_a_failed_child_half_is_raised_here_after_both_ended(tmp_path, bad, raised, message):
    tasks = [_record(tmp_path, "mine"), bad, _record(tmp_path, "also mine")]
    with pytest.raises(raised, match=message):
        run_split(tasks)
    assert (tmp_path / "mine").exists() and (tmp_path / "also mine").exists()


def test_a_failed_half_here_kills_the_child(tmp_path):
    """Nothing is left writing once the error is raised: the child is killed and reaped."""

    def wait_forever() -> None:
        # written whole, then renamed: the parent saw the file exist before the pid was in
        # it, failed at once, the child was killed mid-write and int('') raised (issue 27)
        (tmp_path / "child.tmp").write_text(str(os.getpid()))
        os.replace(tmp_path / "child.tmp", tmp_path / "child")
        hang()

    def fail_once_child_started() -> None:
        deadline = time.monotonic() + 20
        while not (tmp_path / "child").exists():
            assert time.monotonic() < deadline, "the other half never started in a child"
            time.sleep(0.01)
        fail()

    started = time.monotonic()
    with pytest.raises(ZeroDivisionError):
        run_split([fail_once_child_started, wait_forever])
    assert time.monotonic() - started < 30
    with pytest.raises(ProcessLookupError):
        os.kill(int((tmp_path / "child").read_text()), 0)  # killed and reaped
