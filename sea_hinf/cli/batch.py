"""``seahinf batch``: many specs in parallel, for CI, with a live progress line."""

from __future__ import annotations

import re
import shutil
import sys
import threading
import time
from pathlib import Path
from typing import Annotated

import typer

from sea_hinf.cli.common import (
    BATCH_OUT,
    DebugOption,
    ForceOption,
    JobsOption,
    NoPlotsOption,
    command,
    non_negative,
    out_option,
    run_guarded,
)


@command
def batch(
    paths: Annotated[
        list[Path],
        typer.Argument(
            help="Spec files, and folders searched for *.yaml/*.yml at any depth.",
            show_default=False,
            metavar="PATH",
        ),
    ],
    out: Annotated[Path, out_option(str(BATCH_OUT))] = BATCH_OUT,
    jobs: JobsOption = None,
    timeout: Annotated[
        float,
        typer.Option(
            "--timeout",
            metavar="SECONDS",
            callback=non_negative,
            help="Per-spec limit; its worker is killed after it (0: none).",
        ),
    ] = 600.0,
    no_plots: NoPlotsOption = False,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            metavar="ADDRESS",
            help="Run on this Dask scheduler (e.g. tcp://host:8786) instead of local "
            "processes; needs Dask (the 'distributed' extra).",
            show_default=False,
            callback=check_scheduler,
        ),
    ] = None,
    force: ForceOption = False,
    debug: DebugOption = False,
) -> None:
    """Design every spec below PATHS in parallel, check its requirements, summarize.

    Writes OUT/<name>/ per spec (as synth does) and OUT/summary.json, summary.md and
    junit.xml. Exit code: 0 all passed; 1 a synthesis failed, a requirement was missed,
    a spec crashed or timed out; 2 a spec was invalid; 130 interrupted (Ctrl-C).

    Example: seahinf batch specs/ --jobs 2   (every shipped spec, into out/batch/)
    """
    from sea_hinf.batch import BatchOptions, run_batch
    from sea_hinf.batch_outcomes import summary_document
    from sea_hinf.outputs.summary import render_outcome_line, render_table

    live = sys.stdout.isatty()
    line = LiveProgress(time.monotonic())

    def progress(outcome, outcomes, total: int) -> None:
        if live:
            line.update([o.status for o in outcomes], total, outcome.label)
        else:
            typer.echo(render_outcome_line(outcome.as_dict(), len(outcomes), total))

    def body() -> int:
        settings = {"jobs": jobs} if jobs else {}
        options = BatchOptions(
            out=out, timeout=timeout or None, force=force, plots=not no_plots,
            scheduler=scheduler, **settings,
        )  # fmt: skip
        with line.ticking(live):
            result = run_batch(paths, options, progress, line.set_running)
        width = shutil.get_terminal_size().columns
        typer.echo(render_table(summary_document(result), width))
        typer.echo(f"summary: {out / 'summary.md'}, {out / 'summary.json'}, {out / 'junit.xml'}")
        if result.interrupted:
            typer.echo("interrupted: specs marked not_run did not run", err=True)
        return result.exit_code()

    run_guarded(body, debug)


class LiveProgress:
    """The batch's one-line terminal progress: bar, counts, elapsed time, specs running, last.

    A ticker thread redraws it every :attr:`TICK` seconds from the start, so the line
    shows the batch is alive before the first spec ends.
    """

    TICK = 0.5

    def __init__(self, started: float) -> None:
        self.started = started
        self.statuses: list[str] = []
        self.total = 0
        self.last = ""
        self.running: list[str] = []
        self.lock = threading.Lock()

    def update(self, statuses: list[str], total: int, last: str) -> None:
        """Record a finished spec and redraw."""
        with self.lock:
            self.statuses, self.total, self.last = list(statuses), total, last
        self.draw()

    def set_running(self, labels: list[str]) -> None:
        """Record the specs running now (redrawn at the next tick)."""
        with self.lock:
            self.running = list(labels)

    def render(self) -> str:
        """Return the line: :func:`render_progress` (once the total is known), time, last spec."""
        from sea_hinf.outputs.summary import render_progress

        elapsed = f"{time.monotonic() - self.started:.0f} s"
        with self.lock:
            running = f"  running: {', '.join(self.running)}" if self.running else ""
            if not self.total:
                return f"running specs ... {elapsed}{running}"
            bar = render_progress(self.statuses, self.total)
            return f"{bar}  {elapsed}{running}  last: {self.last}"

    def draw(self) -> None:
        """Rewrite the terminal line, cut to the terminal's width."""
        width = shutil.get_terminal_size().columns
        typer.echo("\r" + self.render()[: width - 1].ljust(width - 1), nl=False)

    def ticking(self, live: bool):
        """Context manager: redraw every tick while the batch runs (only on a terminal)."""
        import contextlib

        @contextlib.contextmanager
        def ticker():
            if not live:
                yield
                return
            stop = threading.Event()
            thread = threading.Thread(target=self._tick, args=(stop,), daemon=True)
            thread.start()
            try:
                yield
            finally:
                stop.set()
                thread.join()
                self.draw()
                typer.echo()

        return ticker()

    def _tick(self, stop: threading.Event) -> None:
        while not stop.wait(self.TICK):
            self.draw()


SCHEDULER_ADDRESS = re.compile(
    r"((tcp|tls|ws|wss|ucx)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):[0-9]{1,5}|inproc://\S+"
)
"""A Dask scheduler address: host (or [IPv6]) and port, after an optional protocol; or
an in-process one. Checked here because Dask refuses others with a bare ValueError."""


def check_scheduler(value: str | None) -> str | None:
    if value is not None and not SCHEDULER_ADDRESS.fullmatch(value):
        raise typer.BadParameter(f"expected an address such as tcp://host:8786, got {value!r}")
    return value
