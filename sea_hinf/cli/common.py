"""The ``seahinf`` command line's shared parts: the app, options, error mapping, spec loading.

Exit codes: 0 success, 1 a design failed (no verified controller, a deployable controller
that fails its loop, or a requirement missed), 2 bad input (spec, arguments, output folder),
3 an internal error (a bug: please report it with the ``--debug`` traceback). Messages go
to stderr without a traceback unless ``--debug`` is given. The ``cli`` package is the only
importer of typer.
"""

from __future__ import annotations

import gc
import inspect
import signal
import threading
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from sea_hinf.errors import DesignError, SeahinfError, SpecError, SpecIssue
from sea_hinf.version import __version__

if TYPE_CHECKING:  # loading imports pydantic and numpy: not needed for --version or --help
    from sea_hinf.spec import Spec


EXIT_OK, EXIT_DESIGN_FAILED, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
    help="H-infinity model-matching impedance control design for series elastic actuators.",
)


OUT_ROOT = Path("out")
"""Where every command writes by default, each into its own place, so that running the
README's examples one after another keeps every result: synth ``out/<name>/``, compare
``out/compare/``, sweep ``out/<name>-sweep/``, batch ``out/batch/``."""


COMPARE_OUT = OUT_ROOT / "compare"


BATCH_OUT = OUT_ROOT / "batch"


SpecArgs = Annotated[
    list[Path] | None,
    typer.Argument(
        help="Spec files (YAML). Without any: the paper's three cases, shipped with seahinf.",
        show_default=False,
        metavar="SPEC",
        callback=lambda paths: check_spec_paths(paths),
    ),
]


def out_option(default: str) -> object:
    """Return the ``--out`` option, saying where the command writes by default."""
    return typer.Option(
        "--out", "-o", help=f"Output folder. Default: {default}.", metavar="DIR", show_default=False
    )


def flag(name: str, text: str) -> object:
    """Return an on/off option shown without a value type (``--no-plots``, not ``<bool>``)."""
    return typer.Option(name, help=text, metavar="")


ForceOption = Annotated[
    bool,
    flag(
        "--force",
        "Write into an existing folder that seahinf did not write. Files seahinf did not "
        "write are never removed or overwritten, with or without --force.",
    ),
]


DebugOption = Annotated[
    bool, flag("--debug", "Show the traceback of an internal error (a bug, exit code 3).")
]


NoPlotsOption = Annotated[
    bool, flag("--no-plots", "Skip the PNG plots: several times faster per spec.")
]


BOOLEAN_WORDS = frozenset({"true", "false", "yes", "no", "on", "off", "1", "0"})
"""Words a user may write after a flag (``--debug true``) that are then read as a spec file."""


def check_spec_paths(paths: list[Path] | None) -> list[Path] | None:
    """Refuse a flag's would-be value (``--debug true``) read as a spec file: a usage error."""
    for path in paths or ():
        if path.name.lower() in BOOLEAN_WORDS and not path.exists():
            raise typer.BadParameter(
                f"{path}: no such file; on/off options take no value (--debug, not --debug {path})"
            )
    return paths


def positive_int(value: int | None) -> int | None:
    """Check a count such as ``--jobs`` (typer's own range check prints ``[x>=1]``)."""
    if value is not None and value < 1:
        raise typer.BadParameter(f"must be at least 1, got {value}")
    return value


def non_negative(value: float) -> float:
    """Check a duration such as ``--timeout``."""
    if value < 0:
        raise typer.BadParameter(f"must be 0 or more, got {value:g}")
    return value


JobsOption = Annotated[
    int | None,
    typer.Option(
        "--jobs",
        "-j",
        metavar="N",
        callback=positive_int,
        help="Specs designed at once, each in its own process. Default: all cores.",
        show_default=False,
    ),
]


def command(func: Callable) -> Callable:
    """Register ``func`` as a command, its docstring's paragraphs rewrapped to the terminal.

    typer keeps the line breaks of every paragraph but the first, so a docstring wrapped
    for the source breaks mid-sentence at 80 columns; joining each paragraph's lines lets
    the terminal wrap it.
    """
    paragraphs = inspect.cleandoc(func.__doc__ or "").split("\n\n")
    text = "\n\n".join(" ".join(p.split("\n")) for p in paragraphs)
    return app.command(help=text)(func)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"seahinf {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Show the version."),
    ] = False,
) -> None:
    """H-infinity model-matching impedance control design for series elastic actuators."""


def run_guarded(body: Callable[[], int], debug: bool) -> None:
    """Run a command body, mapping seahinf errors to messages and exit codes.

    While it runs, the objects that exist already (the imported modules' hundreds of
    thousands) are kept out of the garbage collector's passes (``gc.freeze``): they live as
    long as the process, and walking them again cost about 5 % of a synth's plotting time
    (benchmarks/process_bench.py). Unfrozen afterwards, so that a caller's garbage (a test
    session's, say) is collected as usual.
    """
    gc.freeze()
    previous = _raise_on_sigterm()
    try:
        code = body()
    except SeahinfError as exc:
        if debug:
            traceback.print_exc()
        typer.echo(f"error: {exc}" if not isinstance(exc, SpecError) else str(exc), err=True)
        code = exc.exit_code
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (Terminated): the same exit code
        typer.echo("terminated" if isinstance(exc, Terminated) else "interrupted", err=True)
        code = 130
    except Exception as exc:  # a bug: say so, briefly, unless asked for the traceback
        if debug:
            traceback.print_exc()
        typer.echo(
            f"internal error: {type(exc).__name__}: {exc} (rerun with --debug for the traceback)",
            err=True,
        )
        code = EXIT_INTERNAL
    finally:
        gc.unfreeze()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    raise typer.Exit(code)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where it lands: an interrupted write is undone as for Ctrl-C."""


def _raise_on_sigterm() -> signal.Handlers | Callable | int | None:
    """Turn SIGTERM into :class:`Terminated` (main thread only); return the old handler."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def handle(signum: int, frame: object) -> None:
        raise Terminated

    return signal.signal(signal.SIGTERM, handle)


def load_specs(paths: list[Path] | None) -> list[Spec]:
    """Load every spec before anything runs; all problems of all files in one error."""
    from sea_hinf.loading import load_spec, packaged_spec_paths

    errors: list[SpecError] = []
    specs: list[Spec] = []
    first: dict[str, Path] = {}
    for path in paths or packaged_spec_paths():
        try:
            spec = load_spec(path)
        except SpecError as exc:
            errors.append(exc)
            continue
        if spec.name in first:
            message = f"'{spec.name}' is also used by {first[spec.name]}; names pick output folders"
            errors.append(SpecError([SpecIssue("name", message)], str(path)))
        first.setdefault(spec.name, path)
        specs.append(spec)
    if errors:
        raise SpecError.merge(errors)
    return specs


def run_per_spec(paths: list[Path] | None, act: Callable[[Spec], bool]) -> int:
    """Load all specs, then ``act`` on each; a failed design is reported, never stops the rest.

    Returns the exit code: 1 when any design failed or ``act`` returned False, else 0.
    """
    failed = 0
    for spec in load_specs(paths):
        try:
            failed += not act(spec)
        except DesignError as exc:
            typer.echo(f"{spec.name}: design failed: {exc}", err=True)
            failed += 1
    return EXIT_DESIGN_FAILED if failed else EXIT_OK


def main() -> None:
    """Console-script entry point.

    Everything left when the command ends is frozen for the garbage collector
    (``gc.freeze``): the interpreter's teardown then frees what it must without walking
    the imports' hundreds of thousands of objects in its collections, 0.1 to 0.2 s of every
    ``seahinf synth`` (benchmarks/process_bench.py). Files are closed and atexit handlers
    run as usual.
    """
    try:
        app(prog_name="seahinf")
    finally:
        gc.freeze()
