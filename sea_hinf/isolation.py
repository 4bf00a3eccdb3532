"""Work in forked, killable children: crash isolation, timeouts and clean interrupts.

What ``seahinf batch`` runs each spec in, locally or inside a Dask task. A task whose
worker segfaults, hangs past its timeout or is killed by a signal ends as one
:class:`Status` verdict instead of taking the batch down, and leaves no temporary file
behind.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import select
import shutil
import signal
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

POLL_SECONDS = 0.02
"""Longest wait for a worker's result before timeouts and stop requests are looked at (a
result itself is read as soon as it is ready); small against a design (~0.2 s)."""
STOP_CHECK_SECONDS = 0.25
"""How often a Dask task asks the scheduler whether the batch was interrupted."""


class Status(str, Enum):
    """How one spec of a batch ended (its value is what summaries and JUnit show)."""

    PASSED = "passed"
    """Designed, every requirement met."""
    FAILED = "failed"
    """No verified controller."""
    MISSED = "missed"
    """Designed, but a requirement was missed."""
    INVALID = "invalid"
    """A bad spec or an unwritable output."""
    CRASHED = "crashed"
    """An unexpected error or a dead worker."""
    TIMEOUT = "timeout"
    """Killed after the per-spec timeout."""
    NOT_RUN = "not_run"
    """Interrupted before it finished."""

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


@dataclass(frozen=True)
class Computed:
    """What a worker sends back: the verdict and, for a design, its files' bytes."""

    status: Status
    message: str = ""
    norm: float | None = None
    checks: tuple[dict, ...] = ()
    files: dict[str, bytes] = field(default_factory=dict)
    seconds: float = 0.0


class StopRequest:
    """Turns SIGINT and SIGTERM into a flag that the schedulers check between steps.

    A KeyboardInterrupt raised wherever the signal happens to land can be lost (Python
    swallows one raised inside ``os.fork``'s at-fork handlers, for one); a flag is seen at
    the next check. A second signal raises at once. Handlers can only be installed in the
    main thread; elsewhere the process's own handling stays.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested = False
        self._previous: dict[int, object] = {}

    def __enter__(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread():
            for signum in self.SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc_info: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def _handle(self, signum: int, frame: object) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def check(self) -> None:
        """Raise KeyboardInterrupt if a stop was requested."""
        if self.requested:
            raise KeyboardInterrupt


class Worker:
    """A forked process that runs the tasks it is sent, one at a time, until it is killed.

    ``os.fork`` rather than :mod:`multiprocessing`: the worker inherits the imported
    numerics and the task list (nothing is imported or pickled to start a task: the parent
    sends the task's position), and it works inside daemonic Dask workers (which
    multiprocessing refuses to give children). One worker runs many tasks because what a
    fresh process pays once is large against a design: a forked OpenBLAS re-creates its
    thread pool at the first call that sets its thread count, and the new threads
    busy-wait (measured on two cores with one idle: about 200 ms CPU per forked child, as
    much as a whole design of the paper's k_des 3000 spec). A task that crashes its
    worker (even a segfault) or overruns its timeout still ends as one verdict: the worker
    is killed and the next task gets a new one. Results come back pickled through a pipe,
    read as soon as they are ready (no polling delay). The worker ignores SIGINT: Ctrl-C
    is for the batch's process, which kills the workers. Its temporary files go into a
    scratch folder that :meth:`kill` removes, so that nothing is left however it ended.
    """

    def __init__(self, tasks: list[tuple[int, Callable, tuple]]) -> None:
        self.scratch = Path(tempfile.mkdtemp(prefix="seahinf-"))
        self.status: int | None = None
        self.position: int | None = None
        self.started = time.monotonic()
        orders, self._orders = os.pipe()
        self._results, results = os.pipe()
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child; coverage does not follow a fork
            os.close(self._orders)
            os.close(self._results)
            _worker_main(tasks, orders, results, self.scratch)
        os.close(orders)
        os.close(results)
        self.pid = pid

    def start(self, position: int) -> None:
        """Run ``tasks[position]`` next (the worker is idle)."""
        self.position, self.started = position, time.monotonic()
        with contextlib.suppress(BrokenPipeError):  # it died: result() says so
            os.write(self._orders, position.to_bytes(_HEADER, "little"))

    def fileno(self) -> int:
        """The pipe that becomes readable when the running task ends (for ``select``)."""
        return self._results

    def ready(self, seconds: float = 0.0) -> bool:
        """Return True once the running task has ended, waiting up to ``seconds``."""
        return bool(select.select([self._results], [], [], seconds)[0])

    def overdue(self, timeout: float | None) -> bool:
        """Return True when the running task has run longer than ``timeout`` seconds."""
        return timeout is not None and self.elapsed() > timeout

    def elapsed(self) -> float:
        """Return the seconds since the running task started."""
        return time.monotonic() - self.started

    def stopped_by_signal(self) -> bool:
        """True when the worker died of SIGTERM or SIGINT (sent to the whole group, say)."""
        status = self.status
        return (
            status is not None
            and os.WIFSIGNALED(status)
            and os.WTERMSIG(status) in (signal.SIGTERM, signal.SIGINT)
        )

    def kill(self) -> None:
        """Kill the worker if it still runs, reap it and remove its scratch folder."""
        if self.status is None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, signal.SIGKILL)
            _, self.status = os.waitpid(self.pid, 0)
            os.close(self._orders)
            os.close(self._results)
        shutil.rmtree(self.scratch, ignore_errors=True)

    def kill_for_timeout(self, timeout: float | None) -> Computed:
        """Kill the worker and return the timeout verdict of its task."""
        self.kill()
        return Computed(
            Status.TIMEOUT, f"killed after the timeout of {timeout:g} s", seconds=timeout
        )

    def result(self) -> object:
        """Return what the ended task computed, or a crash verdict if the worker died.

        Call it once :meth:`ready`; a dead worker is reaped (its :attr:`status` is set).
        """
        seconds = self.elapsed()
        message = _read_message(self._results)
        if message is None:
            self.kill()
            how = _exit_description(self.status or 0)
            return Computed(
                Status.CRASHED, f"worker died ({how}) without a result", seconds=seconds
            )
        kind, value = pickle.loads(message)
        if kind == "error":
            return Computed(Status.CRASHED, value, seconds=seconds)
        return value


_HEADER = 8
"""Bytes of a task's position (parent to worker) and of a result's length (worker to parent)."""
_CHUNK = 1 << 20
"""Largest single read from a worker's pipe, bytes."""
_UNTIL_CLOSED = 1 << 62
"""A read size no pipe reaches: read until the writer closes it."""


def _worker_main(
    tasks: list[tuple[int, Callable, tuple]], orders: int, results: int, scratch: Path
) -> None:  # pragma: no cover - runs in the forked worker
    """Body of a worker: run each task it is sent, send back its pickled result, never return."""
    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        tempfile.tempdir = str(scratch)  # this process's temporary files: removed by the parent
        while order := _read_exactly(orders, _HEADER):
            _, func, args = tasks[int.from_bytes(order, "little")]
            try:
                payload = ("ok", func(*args))
            except BaseException as exc:
                payload = ("error", describe(exc))
            data = pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)
            _write_all(results, len(data).to_bytes(_HEADER, "little") + data)
    except BaseException:
        code = 1
    finally:
        os._exit(code)


def _read_exactly(fd: int, size: int) -> bytes:
    """Read ``size`` bytes from ``fd``; fewer (maybe none) if the writer closed it first."""
    chunks, left = [], size
    while left:
        chunk = os.read(fd, min(left, _CHUNK))
        if not chunk:
            break
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _read_message(fd: int) -> bytes | None:
    """Read one length-prefixed message; None when the worker died before sending it whole."""
    header = _read_exactly(fd, _HEADER)
    if len(header) < _HEADER:
        return None
    size = int.from_bytes(header, "little")
    message = _read_exactly(fd, size)
    return message if len(message) == size else None


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


def run_children(
    tasks: list[tuple[int, Callable, tuple]],
    jobs: int,
    timeout: float | None,
    stop: StopRequest,
    on_result: Callable[[int, object], None],
) -> None:
    """Run ``(index, func, args)`` tasks in up to ``jobs`` forked :class:`Worker` processes.

    Tasks start in their order, ``jobs`` at a time; a worker takes the next task when its
    last one ends, and a worker that died or was killed is replaced by a new one. Calls
    ``on_result(index, value)`` with what ``func`` returned, or a crash or timeout
    :class:`Computed`. A worker that died of the SIGTERM or SIGINT that stops the batch
    (sent to the whole process group) did not crash: its task gets no result and ends
    ``not_run``.
    """
    waiting = list(reversed(range(len(tasks))))
    idle: list[Worker] = []
    running: list[Worker] = []
    try:
        while waiting or running:
            stop.check()
            while waiting and len(running) < max(1, jobs):
                worker = idle.pop() if idle else Worker(tasks)
                worker.start(waiting.pop())
                running.append(worker)
            ready = select.select(running, [], [], POLL_SECONDS)[0]
            ended = [(worker, worker.result()) for worker in ready]
            ended += [
                (worker, worker.kill_for_timeout(timeout))
                for worker in running
                if worker not in ready and worker.overdue(timeout)
            ]
            for worker, value in ended:
                running.remove(worker)
                if worker.status is None:
                    idle.append(worker)
                if not (worker.stopped_by_signal() and stop.requested):
                    on_result(tasks[worker.position][0], value)
    finally:
        for worker in idle + running:
            worker.kill()


def run_split(tasks: Sequence[Callable[[], object]]) -> None:
    """Run independent ``tasks``, every other one in a forked child, the rest here.

    How ``seahinf synth`` draws its plots: each writes its own file and takes 30 to 80 ms,
    so a second core halves the wait (0.19 s of a synth's 0.38 s of plots on an idle
    2-core machine). Returns when both halves have ended. An exception in the child is
    raised here (pickled back; its type and message when it cannot be pickled), after both
    ended; one here kills the child first, so that nothing is left writing. Only for a
    process without threads of its own (a command line, not a library caller): a fork
    copies only the thread that calls it.
    """
    if len(tasks) < 2 or not hasattr(os, "fork"):
        for task in tasks:
            task()
        return
    theirs, mine = tasks[1::2], tasks[0::2]
    readable, writable = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child; coverage does not follow a fork
        code = 0
        try:
            os.close(readable)
            for task in theirs:
                task()
        except BaseException as exc:
            code = 1
            _write_all(writable, _pickled(exc))
        finally:
            os._exit(code)
    os.close(writable)
    try:
        for task in mine:
            task()
    except BaseException:
        os.kill(pid, signal.SIGKILL)
        raise
    finally:
        message = _read_exactly(readable, _UNTIL_CLOSED)
        os.close(readable)
        _, status = os.waitpid(pid, 0)
    if message:
        raise pickle.loads(message)
    if status:
        raise RuntimeError(
            f"the forked half of the tasks ended without a result ({_exit_description(status)})"
        )


def _pickled(exc: BaseException) -> bytes:
    try:
        return pickle.dumps(exc, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:  # an exception that carries something unpicklable
        return pickle.dumps(RuntimeError(f"{type(exc).__name__}: {exc}"))


def describe(exc: BaseException) -> str:
    """Return ``Type: message`` and the innermost frame, for a crash report."""
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _exit_description(status: int) -> str:
    if os.WIFSIGNALED(status):
        return f"killed by {signal.Signals(os.WTERMSIG(status)).name}"
    return f"exit code {os.WEXITSTATUS(status)}"
