"""Many specs at once, for CI and design sweeps: ``seahinf batch``.

Every spec is read in a forked worker process (so that a spec file that blocks, such as a
FIFO, or crashes the loader is covered by the timeout and the isolation too), then designed
in another one, locally (``jobs`` workers, each taking the next spec as it ends one:
:class:`sea_hinf.isolation.Worker`) or as a task on a Dask cluster, so that a crash (even a
segfault in a numerical library) or a spec stuck past its timeout is recorded and killed
without touching the others. Every worker writes only in a scratch folder that the
process that forked it removes however the worker ended. Workers return the files
of a design as bytes; only this process writes into the output folder, each design folder
atomically (:func:`sea_hinf.outputs.folder.write_folder_atomically`), so an interrupted
batch leaves complete folders or none. The results do not depend on where or in which
order specs ran: the design of a spec is a pure function of the spec.

Each spec ends in exactly one :data:`STATUSES` entry. Output folders are named after the
specs; specs that share a name get ``<name>~1``, ``<name>~2``... in the order of their
resolved file paths (no bare ``<name>`` then, so none of them silently wins), and the
summary says so.
"""

from __future__ import annotations

import importlib
import os
import tempfile
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

from sea_hinf.batch_outcomes import BatchResult, SpecOutcome, summary_document
from sea_hinf.errors import OutputError, SeahinfError, SpecError, SpecIssue
from sea_hinf.isolation import (
    POLL_SECONDS,
    STOP_CHECK_SECONDS,
    Computed,
    Status,
    StopRequest,
    Worker,
    describe,
    run_children,
)
from sea_hinf.loading import find_spec_files, load_spec
from sea_hinf.outputs.design_files import write_design_files
from sea_hinf.outputs.folder import check_writable, write_folder_atomically
from sea_hinf.outputs.summary import SUMMARY_FILES, write_summary
from sea_hinf.pipeline import design
from sea_hinf.requirements import missed_requirements
from sea_hinf.spec import Spec


def usable_cores() -> int:
    """Return the cores this process may run on (its CPU affinity where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


@dataclass(frozen=True)
class BatchOptions:
    """How a batch runs; the CLI's options.

    Attributes
    ----------
    out
        Root of the output folders and of the summary files.
    jobs
        Specs run at the same time (local runs). Default: the usable cores.
    timeout
        Per-spec wall-clock limit, s, after which its worker is killed; None for none.
    force
        Write into output folders seahinf did not write (their files stay: seahinf never
        removes or overwrites a file it did not write).
    plots
        Write the PNG plots (most of a design's time; leave them out for large sweeps).
    scheduler
        Address of a Dask scheduler to run on instead of local processes.
    """

    out: Path
    jobs: int = field(default_factory=usable_cores)
    timeout: float | None = 600.0
    force: bool = False
    plots: bool = True
    scheduler: str | None = None


@dataclass(frozen=True)
class Job:
    """One spec to run: where it came from and the folder its results go to."""

    index: int
    source: str
    spec: Spec
    folder: str
    note: str = ""


OutcomeCallback = Callable[[SpecOutcome, list[SpecOutcome], int], None]
"""Called as each spec ends with (outcome, outcomes so far, total number of specs)."""
RunningCallback = Callable[[list[str]], None]
"""Called as the set of running specs changes, with their labels (output folder names)."""


def run_batch(
    paths: list[Path],
    options: BatchOptions,
    on_outcome: OutcomeCallback | None = None,
    on_running: RunningCallback | None = None,
) -> BatchResult:
    """Run every spec below ``paths`` and write the outputs and the summary files.

    ``on_running`` hears which specs run now, for a progress line: specs start in
    order, ``options.jobs`` at a time, so these are the first unfinished jobs (on Dask,
    the next ones the cluster takes).

    Never raises for a single spec's problem: each ends as one :class:`SpecOutcome`.
    Ctrl-C (SIGINT), SIGTERM or a KeyboardInterrupt stops the batch (a second signal stops
    at once): running workers are killed, finished outputs stay, the others are recorded
    as ``not_run`` and the summary is written.

    Raises
    ------
    SpecError
        A path does not exist, or no spec files were found (checked before anything runs).
    OutputError
        The output root or its summary files cannot be written (checked before any spec
        runs: a folder seahinf did not write needs ``force``, and a file there that seahinf
        did not write, e.g. a ``summary.md`` of the user's, is never overwritten).
    """
    started = time.monotonic()
    sources = _unique_files(find_spec_files([Path(p) for p in paths]))
    if not sources:
        where = ", ".join(map(str, paths))
        raise SpecError([SpecIssue("", f"no *.yaml or *.yml spec files in {where}")])
    check_writable(options.out, options.force, SUMMARY_FILES)
    total = len(sources)
    done: dict[int, SpecOutcome] = {}
    jobs: list[Job] = []

    def finish(index: int, outcome: SpecOutcome) -> None:
        done[index] = outcome
        if on_outcome is not None:
            on_outcome(outcome, list(done.values()), total)
        report_running()

    def report_running() -> None:
        if on_running is not None:
            pending = [job.folder for job in jobs if job.index not in done]
            on_running(pending[: max(1, options.jobs)])

    interrupted = False
    with StopRequest() as stop:
        try:
            jobs, outcomes = prepare_jobs(sources, options, stop)
            for index, outcome in outcomes.items():
                finish(index, outcome)
            report_running()
            if options.scheduler:
                _run_on_dask(jobs, options, finish, stop)
            else:
                _run_locally(jobs, options, finish, stop)
            stop.check()  # a stop that came as the last worker ended
        except KeyboardInterrupt:
            interrupted = True
        labels = {job.index: job.folder for job in jobs}
        ordered = [
            done.get(i)
            or SpecOutcome(
                str(sources[i]), labels.get(i, sources[i].stem), Status.NOT_RUN, "interrupted"
            )
            for i in range(total)
        ]
        result = BatchResult(ordered, interrupted, time.monotonic() - started)
        write_summary(summary_document(result), options.out, options.force)
    return result


def prepare_jobs(
    sources: list[Path], options: BatchOptions, stop: StopRequest | None = None
) -> tuple[list[Job], dict[int, SpecOutcome]]:
    """Read every spec in a worker and pick its output folder; invalid ones end here already.

    Returns the jobs to run and the outcomes of the specs that will not run, by index.
    """
    specs: dict[int, Spec] = {}
    ended: dict[int, SpecOutcome] = {}

    def loaded(index: int, value: Spec | Computed) -> None:
        if isinstance(value, Spec):
            specs[index] = value
        else:
            source = sources[index]
            ended[index] = SpecOutcome(
                str(source), source.stem, value.status, value.message, seconds=value.seconds
            )

    tasks = [(index, read_spec, (source,)) for index, source in enumerate(sources)]
    run_children(tasks, options.jobs, options.timeout, stop or StopRequest(), loaded)
    specs = dict(sorted(specs.items()))
    folders = assign_folders({i: (sources[i], spec.name) for i, spec in specs.items()})
    jobs = []
    for index, spec in specs.items():
        folder, note = folders[index]
        try:
            if folder in SUMMARY_FILES:
                raise OutputError(f"{folder}: the name is reserved for the batch summary")
            check_writable(options.out / folder, options.force)
        except OutputError as exc:
            ended[index] = SpecOutcome(
                str(sources[index]), folder, Status.INVALID, str(exc), note=note
            )
            continue
        jobs.append(Job(index, str(sources[index]), spec, folder, note))
    return jobs, ended


def assign_folders(named: dict[int, tuple[Path, str]]) -> dict[int, tuple[str, str]]:
    """Return ``(folder, note)`` per spec index: the spec name, unless it is shared.

    Specs sharing a name get ``name~1``, ``name~2``, ... in the order of their resolved
    paths, and a note saying which other files use the name.
    """
    by_name: dict[str, list[int]] = {}
    for index, (_, name) in named.items():
        by_name.setdefault(name, []).append(index)
    folders: dict[int, tuple[str, str]] = {}
    for name, indices in by_name.items():
        if len(indices) == 1:
            folders[indices[0]] = (name, "")
            continue
        ordered = sorted(indices, key=lambda i: str(named[i][0].resolve()))
        files = ", ".join(str(named[i][0]) for i in ordered)
        for k, index in enumerate(ordered, start=1):
            folders[index] = (f"{name}~{k}", f"name '{name}' is shared by {files}")
    return folders


def read_spec(source: Path) -> Spec | Computed:
    """Load one spec, or say why it is invalid; runs inside a worker."""
    try:
        return load_spec(source)
    except SpecError as exc:
        return Computed(Status.INVALID, str(exc))


def compute_design(spec: Spec, plots: bool = True) -> Computed:
    """Design one spec and render its output folder's files; runs inside a worker.

    The files are returned as bytes, not written in place, so that a worker on another
    machine needs no access to the output folder and only the batch's own process
    writes there.
    """
    started = time.perf_counter()
    try:
        result = design(spec)
        with tempfile.TemporaryDirectory(prefix="seahinf-") as tmp:  # no staging: it is ours
            write_design_files(result, Path(tmp), plots)
            files = {p.name: p.read_bytes() for p in sorted(Path(tmp).iterdir())}
    except SeahinfError as exc:
        status = Status.INVALID if isinstance(exc, SpecError | OutputError) else Status.FAILED
        return Computed(status, str(exc), seconds=time.perf_counter() - started)
    missed = missed_requirements(result.checks)
    return Computed(
        status=Status.MISSED if missed else Status.PASSED,
        message="; ".join(check.describe() for check in missed),
        norm=result.norm,  # the delivered controller (the passive one with synthesis.passive)
        checks=tuple(check.as_dict() for check in result.checks),
        files=files,
        seconds=time.perf_counter() - started,
    )


def run_isolated(
    spec: Spec, plots: bool, timeout: float | None, stop_event: str | None = None
) -> Computed:
    """Run :func:`compute_design` in a forked worker, killed after ``timeout`` seconds.

    The unit of work of a Dask task: a crash or a hang of the design ends as a
    ``crashed`` or ``timeout`` verdict instead of taking the worker down. The forked worker is
    killed too once the Dask event named ``stop_event`` is set (the batch was interrupted:
    cancelling a task does not stop a running one).
    """
    stop = None
    if stop_event is not None:
        from distributed import Event

        stop = Event(stop_event)
    worker = Worker([(0, compute_design, (spec, plots))])
    worker.start(0)
    checked = time.monotonic()
    try:
        while not worker.ready(POLL_SECONDS):
            if worker.overdue(timeout):
                return worker.kill_for_timeout(timeout)
            if stop is not None and time.monotonic() - checked > STOP_CHECK_SECONDS:
                checked = time.monotonic()
                if stop.is_set():
                    return Computed(Status.NOT_RUN, "interrupted")
        return worker.result()
    finally:
        worker.kill()


def _run_locally(
    jobs: list[Job], options: BatchOptions, finish: Callable, stop: StopRequest
) -> None:
    """Design the jobs in up to ``options.jobs`` forked workers at a time."""
    if options.plots:  # import matplotlib once here, not in every worker (about 1 s each)
        importlib.import_module("sea_hinf.outputs.plots")
    by_index = {job.index: job for job in jobs}
    tasks = [(job.index, compute_design, (job.spec, options.plots)) for job in jobs]
    run_children(
        tasks,
        options.jobs,
        options.timeout,
        stop,
        lambda i, computed: finish(i, store_outcome(by_index[i], computed, options)),
    )


def _run_on_dask(
    jobs: list[Job], options: BatchOptions, finish: Callable, stop: StopRequest
) -> None:
    """Run the jobs as tasks of the Dask cluster at ``options.scheduler``."""
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise OutputError("--scheduler needs Dask: pip install 'seahinf[distributed]'") from None
    try:
        client = Client(options.scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise OutputError(f"cannot reach the Dask scheduler {options.scheduler}: {exc}") from None
    from distributed import Event

    stop_event = Event(f"seahinf-stop-{uuid.uuid4().hex}", client=client)
    try:
        futures = {
            client.submit(
                run_isolated, job.spec, options.plots, options.timeout, stop_event.name,
                key=f"seahinf-{job.index}-{job.folder}", pure=False,
            ): job
            for job in jobs
        }  # fmt: skip
        try:
            completed = as_completed(futures)
            while not completed.is_empty():
                stop.check()
                if not completed.has_ready():
                    time.sleep(POLL_SECONDS)
                    continue
                for future in completed.next_batch(block=False):
                    job = futures[future]
                    try:
                        computed = future.result()
                    except Exception as exc:  # the worker died (KilledWorker) or similar
                        computed = Computed(Status.CRASHED, describe(exc))
                    finish(job.index, store_outcome(job, computed, options))
        finally:
            stop_event.set()  # a running task does not stop when cancelled: it watches this
            client.cancel(list(futures))
    finally:
        client.close()


def store_outcome(job: Job, computed: Computed, options: BatchOptions) -> SpecOutcome:
    """Write a computed design's files into ``out/<folder>`` atomically; return the outcome."""
    outcome = SpecOutcome(
        source=job.source,
        label=job.folder,
        status=computed.status,
        message=computed.message,
        norm=computed.norm,
        checks=computed.checks,
        seconds=computed.seconds,
        note=job.note,
    )
    if not computed.files:
        return outcome
    try:
        write_folder_atomically(
            options.out / job.folder,
            lambda tmp: _write_files(tmp, computed.files),
            "design",
            options.force,
        )
    except OutputError as exc:
        return replace(outcome, status=Status.INVALID, message=str(exc))
    return replace(outcome, folder=job.folder)


def _write_files(folder: Path, files: dict[str, bytes]) -> None:
    for name, data in files.items():
        (folder / name).write_bytes(data)


def _unique_files(paths: list[Path]) -> list[Path]:
    """Drop files listed twice (a file given directly and found in a folder too)."""
    seen: set[Path] = set()
    unique = []
    for path in paths:
        key = path.resolve()
        if key not in seen:
            seen.add(key)
            unique.append(path)
    return unique
