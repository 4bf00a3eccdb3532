"""``seahinf sweep``: both controllers over a grid of targets or spring dampings."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from sea_hinf.cli.common import (
    EXIT_OK,
    OUT_ROOT,
    DebugOption,
    ForceOption,
    command,
    load_specs,
    out_option,
    run_guarded,
)

RangeOption = Annotated[
    str | None,
    typer.Option(
        metavar="START:STOP:N",
        help="Sweep this target field over N values from START to STOP, ends included; "
        "START:STOP:N:log spaces them on a log scale.",
        show_default=False,
    ),
]


TargetSpecArg = Annotated[
    Path,
    typer.Argument(help="Spec file (YAML) with a mass-spring-damper target.", metavar="SPEC"),
]
"""The one spec a sweep or a schedule varies the target of."""


@command
def sweep(
    spec: TargetSpecArg,
    stiffness: RangeOption = None,
    damping: RangeOption = None,
    mass: RangeOption = None,
    spring_damping: Annotated[
        str | None,
        typer.Option(
            help="Sweep actuator.spring_damping, the damper parallel to the spring.",
            metavar="START:STOP:N",
        ),
    ] = None,
    rate: Annotated[
        str | None,
        typer.Option(
            metavar="START:STOP:N",
            help="Sweep the loop rate (Hz) instead of the target: both routes (the "
            "continuous design discretized, and design: sampled) with the spec's "
            "computation_delay; START:STOP:N:log spaces the rates on a log scale. Writes "
            "rate_sweep.json, .md and .png into OUT (default out/<name>-rate-sweep).",
            show_default=False,
        ),
    ] = None,
    max_error: Annotated[
        float | None,
        typer.Option(
            metavar="SHARE",
            help="Largest max tracking error (a share: 0.15 is 15 %) for a target to count "
            "as rendered. Default: the spec's requirements.max_tracking_error, else 0.15.",
            show_default=False,
        ),
    ] = None,
    out: Annotated[
        Path | None,
        out_option(f"{OUT_ROOT}/<name>-sweep (<name>-spring-damping-sweep with --spring-damping)"),
    ] = None,
    force: ForceOption = False,
    debug: DebugOption = False,
) -> None:
    """Design H-infinity and the passivity-based baseline over a range of targets.

    Gamma, tracking error and peak force against the swept target fields, and the largest
    value of the first one each controller renders under the spec's weights and
    requirements. A spec with synthesis.passive adds the passive design's curve (the price
    of passivity; a few seconds per point). Two or three ranges sweep their grid: the first
    is the x axis, one curve per value of the others. Writes sweep.json, sweep.md and
    sweep.png into OUT.

    Example: seahinf sweep specs/paper-k3000.yaml --stiffness 300:4500:8 --damping 15:60:4
    (or --spring-damping 0:40:5: what a damper parallel to the spring buys)
    """
    from sea_hinf.analysis.sweep import DEFAULT_MAX_ERROR, check_grid_size, parse_range
    from sea_hinf.outputs.folder import check_writable
    from sea_hinf.outputs.sweep_files import FILES as SWEEP_FILES
    from sea_hinf.pipeline import sweep as run
    from sea_hinf.pipeline import write_sweep

    ranges = (("stiffness", stiffness), ("damping", damping), ("mass", mass),
              ("spring_damping", spring_damping))  # fmt: skip
    given = {name: text for name, text in ranges if text}
    if rate is not None:
        if given:
            raise typer.BadParameter(
                "sweeps the loop rate alone: give either --rate or target ranges "
                f"(--{', --'.join(n.replace('_', '-') for n in given)}), not both",
                param_hint="--rate",
            )
        _sweep_rate(spec, rate, out, force, debug)
        return
    if not given:
        raise typer.BadParameter("give a range, e.g. --stiffness START:STOP:N (see -h)")
    if max_error is not None and not 0 <= max_error < float("inf"):  # NaN fails too
        raise typer.BadParameter(  # 0 is a bound (exact tracking), not "unset"
            f"must be a finite number, 0 or more, got {max_error:g}", param_hint="--max-error"
        )
    grid = {}
    for parameter, text in given.items():
        try:
            grid[parameter] = parse_range(text, parameter)
        except ValueError as exc:
            hint = "--" + parameter.replace("_", "-")
            raise typer.BadParameter(str(exc), param_hint=hint) from None
    try:
        check_grid_size(grid)
    except ValueError as exc:
        raise typer.BadParameter(str(exc)) from None

    def body() -> int:
        (loaded,) = load_specs([spec])
        # a spring-damping sweep gets its own folder: it overwrote the target sweep's
        kind = "-spring-damping-sweep" if "spring_damping" in given else "-sweep"
        folder = out or OUT_ROOT / f"{loaded.name}{kind}"
        check_writable(folder, force, SWEEP_FILES)  # before designing
        default = loaded.requirements.max_tracking_error or DEFAULT_MAX_ERROR
        bound = default if max_error is None else max_error
        result = run(loaded, grid, bound)
        for point in result.points:
            typer.echo(sweep_line(point, loaded.units))
        write_sweep(result, folder, force)
        for limit in result.limits:
            unit = result.unit(result.parameter)
            where = "".join(f" at {p} {v:g} {result.unit(p)}" for p, v in limit.others)
            passive = f", passive {_or_none(limit.passive, unit)}" if result.has_passive else ""
            typer.echo(
                f"largest {result.parameter} rendered{where}: H-infinity "
                f"{_or_none(limit.hinf, unit)}, baseline {_or_none(limit.baseline, unit)}" + passive
            )
        typer.echo(f"sweep -> {folder / 'sweep.md'}")
        return EXIT_OK

    run_guarded(body, debug)


def _sweep_rate(spec: Path, text: str, out: Path | None, force: bool, debug: bool) -> None:
    """``seahinf sweep SPEC --rate``: both routes against the loop rate."""
    from sea_hinf.analysis.rate_sweep import parse_rates
    from sea_hinf.outputs.documents import percent, rate, value
    from sea_hinf.outputs.folder import check_writable
    from sea_hinf.outputs.rate_sweep_files import FILES as RATE_SWEEP_FILES
    from sea_hinf.pipeline import sweep_rate, write_rate_sweep

    try:
        rates = parse_rates(text)
    except ValueError as exc:
        raise typer.BadParameter(str(exc), param_hint="--rate") from None

    def body() -> int:
        (loaded,) = load_specs([spec])
        folder = out or OUT_ROOT / f"{loaded.name}-rate-sweep"
        check_writable(folder, force, RATE_SWEEP_FILES)  # before designing
        result = sweep_rate(loaded, rates)
        for point in result.points:
            parts = []
            for label, side in (("discretized", point.discretized), ("sampled", point.sampled)):
                if not side.available:
                    parts.append(f"{label} unavailable")
                elif not side.stable:
                    parts.append(f"{label} UNSTABLE (spectral radius {side.spectral_radius:.5g})")
                else:
                    parts.append(
                        f"{label} radius {side.spectral_radius:.4g}, max error "
                        f"{percent(side.max_tracking_error)}, peak "
                        f"{value(side.peak_force, loaded.units.force, 3)}"
                    )
            typer.echo(f"{rate(point.rate_hz)}: " + "; ".join(parts))
        write_rate_sweep(result, folder, force)
        typer.echo(f"rate sweep -> {folder / 'rate_sweep.md'}")
        return EXIT_OK

    run_guarded(body, debug)


def sweep_line(point, units) -> str:
    """One line per grid point: gamma and tracking of each controller."""
    setting = ", ".join(f"{p} {v:g}" for p, v in point.setting)
    parts = [f"{setting}:"]
    sides = (("H-infinity", point.hinf), ("baseline", point.baseline), ("passive", point.passive))
    for label, side in sides:
        if side is None:
            continue
        if not side.available:
            parts.append(f"{label} unavailable;")
        else:
            gamma = f"gamma {side.gamma:.4g}, " if side.gamma is not None else ""
            parts.append(
                f"{label} {gamma}max error {side.max_tracking_error * 100:.2f} %, "
                f"peak {units.force_word} {units.force.show(side.peak_force, 3)} "
                f"({'renders' if side.renders else 'no'});"
            )
    return " ".join(parts).rstrip(";")


def _or_none(value: float | None, unit: str) -> str:
    return "none" if value is None else f"{value:g} {unit}"
