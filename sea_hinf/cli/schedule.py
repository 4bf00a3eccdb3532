"""``seahinf schedule``: a family of controllers over a target parameter, one realization."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from sea_hinf.cli.common import (
    EXIT_DESIGN_FAILED,
    EXIT_OK,
    OUT_ROOT,
    DebugOption,
    ForceOption,
    command,
    load_specs,
    out_option,
    run_guarded,
)
from sea_hinf.cli.sweep import RangeOption, TargetSpecArg


@command
def schedule(
    spec: TargetSpecArg,
    stiffness: RangeOption = None,
    damping: RangeOption = None,
    mass: RangeOption = None,
    out: Annotated[Path | None, out_option(f"{OUT_ROOT}/<name>-schedule")] = None,
    force: ForceOption = False,
    debug: DebugOption = False,
) -> None:
    """Design controllers over a range of one target field, safe to switch among at run time.

    Every member shares one realization (same states, A and B; its own C and D), so the
    loop stays stable for any switching sequence among them, and for any parameter
    trajectory when the output map is interpolated. Writes schedule.json (continuous),
    schedule.h (C99, designed for the sampled loop at implementation.control_rate_hz or
    10 kHz with its computation delay; step functions taking the member index or the
    parameter's value every call), schedule.md (each member's verified norm against its own
    optimum, continuous and sampled) and schedule-ramp.png (the ramp over the range during
    a force step) into OUT.

    Example: seahinf schedule specs/paper-k3000.yaml --stiffness 300:4500:8
    """
    from sea_hinf.analysis.sweep import parse_range
    from sea_hinf.outputs.folder import check_writable
    from sea_hinf.outputs.schedule_files import FILES as SCHEDULE_FILES
    from sea_hinf.pipeline import schedule as design_family
    from sea_hinf.pipeline import write_schedule
    from sea_hinf.requirements import missed_requirements
    from sea_hinf.schedule import check_grid

    given = [(name, text) for name, text in
             (("stiffness", stiffness), ("damping", damping), ("mass", mass)) if text]  # fmt: skip
    if len(given) != 1:
        raise typer.BadParameter("give one range: --stiffness, --damping or --mass START:STOP:N")
    parameter, text = given[0]
    try:
        values = parse_range(text, parameter)
        check_grid(values)
    except ValueError as exc:
        raise typer.BadParameter(str(exc), param_hint=f"--{parameter}") from None

    def body() -> int:
        (loaded,) = load_specs([spec])
        folder = out or OUT_ROOT / f"{loaded.name}-schedule"
        check_writable(folder, force, SCHEDULE_FILES)  # before designing
        result = design_family(loaded, parameter, values)
        family = result.schedule
        unit = getattr(loaded.units, parameter).unit
        for m in family.members:
            typer.echo(
                f"{parameter} {m.value:g} {unit}: norm {m.norm:.4g}, own optimum "
                f"{m.optimum:.4g} (ratio {m.cost_ratio:.4f}), fit {m.design_time * 1e3:.0f} ms"
            )
        for m in result.sampled.members:
            typer.echo(
                f"sampled {parameter} {m.value:g} {unit}: norm {m.norm:.4g}, own sampled "
                f"optimum {m.optimum:.4g} (ratio {m.cost_ratio:.4f})"
            )
        write_schedule(result, folder, force)
        typer.echo(f"schedule ({family.A.shape[0]} shared states) -> {folder / 'schedule.md'}")
        missed = missed_requirements(result.checks)
        for check in missed:
            typer.echo(f"{loaded.name}: requirement missed: {check.describe()}", err=True)
        return EXIT_DESIGN_FAILED if missed else EXIT_OK

    run_guarded(body, debug)
