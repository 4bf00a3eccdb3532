"""``seahinf synth``, ``validate``, ``init`` and ``schema``: one spec at a time."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from sea_hinf.cli.common import (
    EXIT_OK,
    OUT_ROOT,
    DebugOption,
    ForceOption,
    NoPlotsOption,
    SpecArgs,
    command,
    flag,
    out_option,
    run_guarded,
    run_per_spec,
)

if TYPE_CHECKING:  # loading imports pydantic and numpy: not needed for --version or --help
    from sea_hinf.spec import Spec


@command
def synth(
    specs: SpecArgs = None,
    out: Annotated[
        Path, out_option(f"{OUT_ROOT}, one folder {OUT_ROOT}/<name> per spec")
    ] = OUT_ROOT,
    no_plots: NoPlotsOption = False,
    force: ForceOption = False,
    debug: DebugOption = False,
) -> None:
    """Synthesize, verify and simulate the H-infinity (or passive) controller of each spec.

    Writes OUT/<name>/ with controller.json/.npz/.mat, controller.h, report.json, report.md,
    report.html and plots; nothing else in OUT is touched.

    Example: seahinf synth specs/paper-k3000.yaml
    """
    from sea_hinf.batch import usable_cores
    from sea_hinf.pipeline import design, write_design
    from sea_hinf.requirements import missed_requirements

    split = usable_cores() > 1  # the plots on two cores: this process has no other threads

    def act(spec: Spec) -> bool:
        result = design(spec)
        folder = write_design(result, out, force, plots=not no_plots, split_plots=split)
        typer.echo(summary_line(result) + f" -> {folder}")
        missed = missed_requirements(result.checks)
        for check in missed:
            typer.echo(f"{spec.name}: requirement missed: {check.describe()}", err=True)
        return not missed

    run_guarded(lambda: run_per_spec(specs, act), debug)


@command
def validate(specs: SpecArgs = None, debug: DebugOption = False) -> None:
    """Check specs without synthesizing: the same messages and exit codes as synth.

    Validates each file (fields, types, bounds, a proper and stable target), builds the
    generalized plant and checks the synthesis assumptions (e.g. sensors that can see
    the actuator's position). Nothing is written. Fast, for editors and pre-commit hooks.

    Example: seahinf validate specs/*.yaml
    """
    from sea_hinf.pipeline import check_spec

    def act(spec: Spec) -> bool:
        check_spec(spec)
        typer.echo(f"{spec.name}: ok")
        return True

    run_guarded(lambda: run_per_spec(specs, act), debug)


@command
def init(
    path: Annotated[Path, typer.Argument(help="File to write.", metavar="[FILE]")] = Path(
        "spec.yaml"
    ),
    force: Annotated[bool, flag("--force", "Overwrite an existing file.")] = False,
    debug: DebugOption = False,
) -> None:
    """Write a commented example spec (the paper's actuator) to start a design from.

    Refuses to overwrite an existing file unless --force is given.

    Example: seahinf init my-sea.yaml && seahinf synth my-sea.yaml
    """
    from sea_hinf.outputs.spec_template import write_spec_template

    def body() -> int:
        written = write_spec_template(path, force)
        typer.echo(f"wrote {written}; check it with: seahinf validate {written}")
        return EXIT_OK

    run_guarded(body, debug)


@command
def schema() -> None:
    """Print the JSON Schema of spec files, for editors that check YAML as it is typed.

    Point a YAML language server at the saved file (README, "Editor support").

    Example: seahinf schema > seahinf-spec.schema.json
    """
    import json

    from sea_hinf.loading import spec_json_schema

    typer.echo(json.dumps(spec_json_schema(), indent=2))


def summary_line(result) -> str:
    """One line per design: the verified gamma and the tracking it gives."""
    from sea_hinf.outputs.passive_report import delivered_name

    syn, m, units = result.synthesis, result.evaluation.metrics, result.spec.units
    return (
        f"{result.spec.name}: gamma {syn.gamma_design:.4g} "
        f"(optimum in [{syn.gamma_lower:.4g}, {syn.gamma_upper:.4g}]), "
        f"verified norm {syn.norm:.4g}, closed loop stable; "
        + (
            f"delivered {delivered_name(result)}, verified norm {result.norm:.4g}; "
            if result.passive
            else ""
        )
        + f"max tracking error {m.max_tracking_error * 100:.2f} %, "
        f"peak {units.force_word} {units.force.show(m.peak_force, 3)}" + _as_it_runs(result)
    )


def _as_it_runs(result) -> str:
    """The loop that runs, when it is not the design itself: the continuous design
    discretized at a rate, or a sampled design reduced (else '')."""
    impl, units = result.spec.implementation, result.spec.units
    if impl.design == "sampled":  # the figures above are of the loop that runs, unless reduced
        reduction = result.rate_reduction
        if reduction is None or reduction.selected.order == reduction.orders[-1].order:
            return ""
        m = reduction.selected.metrics
        return (f"; as it runs, reduced to order {reduction.selected.order}: max tracking "
                f"error {m.max_tracking_error * 100:.2f} %, peak {units.force_word} "
                f"{units.force.show(m.peak_force, 3)}")  # fmt: skip
    running = dict(result.routes).get("discretized")
    if running is None:
        return ""
    where = (
        f"; as it runs at {impl.control_rate_hz:g} Hz, {impl.computation_delay} sample(s) late: "
    )
    if not running.stable:
        return where + "UNSTABLE"
    return (where + f"max tracking error {running.max_tracking_error * 100:.2f} %, peak "
            f"{units.force_word} {units.force.show(running.peak_force, 3)}")  # fmt: skip
