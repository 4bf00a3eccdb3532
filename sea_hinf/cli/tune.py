"""``seahinf tune``: the weights found from the spec's requirements by a seeded optimizer."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from sea_hinf.cli.batch import check_scheduler
from sea_hinf.cli.common import (
    EXIT_DESIGN_FAILED,
    EXIT_OK,
    OUT_ROOT,
    DebugOption,
    ForceOption,
    command,
    flag,
    non_negative,
    out_option,
    positive_int,
    run_guarded,
)


@command
def tune(
    spec: Annotated[Path, typer.Argument(help="Spec file (YAML) to tune.", metavar="SPEC")],
    trials: Annotated[
        int,
        typer.Option(metavar="N", callback=positive_int, help="Trials (full designs) in all."),
    ] = 100,
    seed: Annotated[
        int,
        typer.Option(
            metavar="S", callback=non_negative, help="Seed of the sampler: same seed, same result."
        ),
    ] = 0,
    resume: Annotated[
        bool, flag("--resume", "Continue the study of an earlier, interrupted run.")
    ] = False,
    jobs: Annotated[
        int,
        typer.Option(
            min=1,
            max=256,
            metavar="N",
            help="Trials at once, in forked processes (1: reproducible).",
        ),
    ] = 1,
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            metavar="ADDRESS",
            show_default=False,
            callback=check_scheduler,
            help="Run the trials on this Dask scheduler (e.g. tcp://host:8786), --jobs at once.",
        ),
    ] = None,
    no_plots: Annotated[bool, flag("--no-plots", "Write no PNG plots.")] = False,
    out: Annotated[Path | None, out_option(f"{OUT_ROOT}/<name>-tune")] = None,
    force: ForceOption = False,
    debug: DebugOption = False,
) -> None:
    """Find the weights that meet the spec's requirements best, by design trials.

    Every trial is a full verified design of the spec with the knobs of its tune: section
    set (default: weights.control, weights.error.dc_gain_factor and weights.error.cutoff,
    log-scaled); the spec's requirements are the constraints, the section's objective (default
    the max tracking error) is minimized over the designs that meet them. Optuna's TPE
    sampler, seeded; the study is kept in OUT.db, so that an interrupted run continues with
    --resume. Writes tuned.yaml (seahinf synth on it gives the best design), tune.json,
    tune.md (every trial), front.png and the best design's synth folder into OUT. Exit 1 when
    no trial meets every requirement (the closest one and the requirement that bound it).

    Example: seahinf tune specs/paper-k3000.yaml --trials 200
    """
    from sea_hinf.loading import load_spec_data
    from sea_hinf.outputs.folder import check_writable
    from sea_hinf.outputs.tune_files import FILES
    from sea_hinf.tuning import binding_requirement, run_tune, write_tune

    def body() -> int:
        loaded, data = load_spec_data(spec)
        folder = out or OUT_ROOT / f"{loaded.name}-tune"
        check_writable(folder, force, FILES)  # before the trials
        storage = folder.with_name(folder.name + ".db")
        storage.parent.mkdir(parents=True, exist_ok=True)
        objective = loaded.tune.objective if loaded.tune else "max_tracking_error"

        live = sys.stdout.isatty()  # a progress bar on a terminal, plain lines in a log
        shown_bar = []

        def report(trial, best, finished: int, total: int) -> None:
            shown_bar.append(live)
            lead = f"best {best.metrics[objective]:.4g}" if best else "no trial meets all yet"
            if live:
                bar = "#" * (30 * finished // total)
                typer.echo(f"\r[{bar:<30}] {finished}/{total} trials, {lead}", nl=False)
                return
            value = trial.metrics.get(objective)
            shown = "failed" if trial.failure else f"{objective} {value:.4g}" + (
                "" if trial.feasible else " (misses a requirement)")  # fmt: skip
            typer.echo(f"trial {trial.number} ({finished} of {total}): {shown}; {lead}")

        result = run_tune(loaded, data, trials, seed, storage, resume, report, jobs, scheduler)
        if any(shown_bar):
            typer.echo("")  # past the bar's line
        write_tune(result, folder, force, plots=not no_plots)
        if result.best is None:
            closest = result.closest()
            reason = (binding_requirement(closest) if closest is not None
                      else "no trial gave a design")  # fmt: skip
            typer.echo(
                f"{loaded.name}: no trial of {len(result.trials)} meets every requirement; "
                + (f"closest: trial {closest.number}, " if closest else "")
                + f"bound by {reason} -> {folder / 'tune.md'}",
                err=True,
            )
            return EXIT_DESIGN_FAILED
        best = result.best
        knobs = ", ".join(f"{k} = {v:.4g}" for k, v in best.knobs.items())
        typer.echo(
            f"{loaded.name}: best trial {best.number} ({objective} "
            f"{best.metrics[objective]:.4g}; {knobs}) -> {folder / 'tuned.yaml'}"
        )
        return EXIT_OK

    run_guarded(body, debug)
