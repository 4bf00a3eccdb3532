"""``seahinf compare``: the paper's benchmark against the passivity-based controller."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from sea_hinf.cli.common import (
    COMPARE_OUT,
    EXIT_DESIGN_FAILED,
    EXIT_OK,
    DebugOption,
    ForceOption,
    JobsOption,
    NoPlotsOption,
    SpecArgs,
    command,
    flag,
    load_specs,
    out_option,
    run_guarded,
)

if TYPE_CHECKING:  # loading imports pydantic and numpy: not needed for --version or --help
    from sea_hinf.spec import Spec


@command
def compare(
    specs: SpecArgs = None,
    out: Annotated[Path, out_option(str(COMPARE_OUT))] = COMPARE_OUT,
    jobs: JobsOption = None,
    no_plots: NoPlotsOption = False,
    passive: Annotated[
        bool,
        flag(
            "--passive",
            "Add the passive design (synthesis.passive: true unless the spec sets it) as a "
            "third controller; a few seconds per case. Specs that set synthesis.passive "
            "always get it.",
        ),
    ] = False,
    rate: Annotated[
        float | None,
        typer.Option(
            metavar="HZ",
            help="Also run every controller in the sampled loop at this rate (Hz): the "
            "baseline's static gains, the H-infinity design discretized and designed in "
            "discrete time, and the passive design (with --passive) discretized; each "
            "alone and against the spec's environment class at the rate (comparison.md, "
            '"At ... Hz").',
            show_default=False,
        ),
    ] = None,
    delay: Annotated[
        int | None,
        typer.Option(
            metavar="N",
            help="Samples of computation delay with --rate (default 1).",
            min=0,
            max=8,
            show_default=False,
        ),
    ] = None,
    force: ForceOption = False,
    debug: DebugOption = False,
) -> None:
    """Benchmark each spec's H-infinity design against the passivity-based controller.

    The paper's Figs. 5 to 8: both controllers under the same force step. Writes OUT as a
    whole (replacing what seahinf wrote there, nothing else): comparison.md/.html/.csv/.json
    (metrics of both controllers in every case), summary.png and summary_force.png (all
    cases side by side) and OUT/<name>/ (the synth folder plus compare_step.png and
    compare_force.png). A target the baseline cannot render is reported as such; exit
    code 1 only when an H-infinity design fails (a failed passive design is shown as such).

    Example: seahinf compare   (the paper's three cases, into out/compare/)
    """
    from sea_hinf.errors import SpecError, SpecIssue
    from sea_hinf.outputs.comparison import FILES as COMPARISON_FILES
    from sea_hinf.outputs.folder import check_writable
    from sea_hinf.pipeline import write_comparison

    if rate is not None and not 0 < rate < float("inf"):  # NaN fails too
        raise typer.BadParameter(f"must be a positive number of Hz, got {rate:g}",
                                 param_hint="--rate")  # fmt: skip
    if delay is not None and rate is None:  # the delay is of the sampled loop only
        raise typer.BadParameter("needs --rate HZ: it delays the sampled loop's controller",
                                 param_hint="--delay")  # fmt: skip

    def body() -> int:
        loaded = load_specs(specs)
        clashes = [spec.name for spec in loaded if spec.name in COMPARISON_FILES]
        if clashes:
            message = "is the name of a file compare writes beside the cases; rename the spec"
            raise SpecError.merge([SpecError([SpecIssue("name", message)], n) for n in clashes])
        names = [*(spec.name for spec in loaded), *COMPARISON_FILES]
        check_writable(out, force, names)  # before designing
        started = time.monotonic()

        def report(done: int, comparison) -> None:
            name = comparison.spec.name
            if comparison.hinf_error is not None:
                typer.echo(f"{name}: design failed: {comparison.hinf_error}", err=True)
            if comparison.baseline_error is not None:
                typer.echo(f"{name}: baseline unavailable: {comparison.baseline_error.message}")
            if comparison.passive_error is not None:
                typer.echo(f"{name}: passive design failed: {comparison.passive_error}", err=True)
            elapsed = time.monotonic() - started
            typer.echo(f"[{done}/{len(loaded)}, {elapsed:.0f} s] {comparison_line(comparison)}")

        cores = jobs or usable_jobs()
        comparisons = compare_all(
            loaded, cores, report, passive, rate, 1 if delay is None else delay
        )
        what = "files" if no_plots else "files and plots"
        cases = f"{len(loaded)} case" + ("" if len(loaded) == 1 else "s")
        typer.echo(f"writing {what} of {cases} into {out} ...")
        folder = write_comparison(comparisons, out, force, not no_plots, split_plots=cores > 1)
        typer.echo(f"comparison -> {folder / 'comparison.md'}, {folder / 'comparison.html'}")
        return EXIT_DESIGN_FAILED if any(c.hinf_error for c in comparisons) else EXIT_OK

    run_guarded(body, debug)


def usable_jobs() -> int:
    """Return the cores this process may use (the batch's default for ``--jobs``)."""
    from sea_hinf.batch import usable_cores

    return usable_cores()


def compare_all(
    loaded: list[Spec],
    jobs: int,
    report: Callable[[int, object], None],
    passive: bool = False,
    rate: float | None = None,
    delay: int = 1,
) -> list:
    """Compare every spec, up to ``jobs`` at once in forked children (as ``batch`` runs them).

    ``passive``: add the passive design to every case; ``rate``, ``delay``: every controller
    also at that loop rate (:func:`sea_hinf.pipeline.compare`).

    ``report(done, comparison)`` is called as each case ends, in the order they end. A
    child that crashes is an internal error (exit 3), named by its spec.
    """
    from sea_hinf.isolation import Computed, StopRequest, run_children
    from sea_hinf.pipeline import compare as compare_spec

    results: dict[int, object] = {}

    def finished(index: int, value: object) -> None:
        if isinstance(value, Computed):  # a crash: the child left no comparison
            raise RuntimeError(f"{loaded[index].name}: {value.message}")
        results[index] = value
        report(len(results), value)

    if jobs <= 1 or len(loaded) <= 1:  # no fork needed: the same work in this process
        for index, spec in enumerate(loaded):
            finished(index, compare_spec(spec, passive, rate, delay))
    else:
        with StopRequest() as stop:
            tasks = [
                (i, compare_spec, (spec, passive, rate, delay)) for i, spec in enumerate(loaded)
            ]
            run_children(tasks, jobs, None, stop, finished)
    return [results[i] for i in range(len(loaded))]


def comparison_line(comparison) -> str:
    """One line per compared spec: tracking and peak force of each controller that exists."""
    parts = []
    sides = (
        ("H-infinity", comparison.design),
        ("passivity-based", comparison.baseline),
        ("passive design", comparison.passive),
    )
    for label, side in sides:
        if side is not None:
            m, units = side.evaluation.metrics, comparison.spec.units
            parts.append(
                f"{label} max error {m.max_tracking_error * 100:.2f} %, overshoot "
                f"{m.overshoot * 100:.2f} %, peak {units.force_word} "
                f"{units.force.show(m.peak_force, 3)}"
            )
    return f"{comparison.spec.name}: " + ("; ".join(parts) or "no controller")
