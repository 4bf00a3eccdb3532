"""Forked workers: many tasks per worker, and a crash or a timeout costs only its own task."""

from __future__ import annotations

import faulthandler
import os
import signal
import time

import pytest

from sea_hinf.isolation import Computed, Status, StopRequest, Worker, run_children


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
