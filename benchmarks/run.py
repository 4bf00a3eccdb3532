"""``make bench``: speed and optimality of seahinf, against python-control and Octave.

Writes ``benchmarks/results/bench.md`` (tables for people, quoted in the README) and
``bench.json`` (everything measured). Sections:

1. synthesis per paper case and sensor-noise level (``synthesis_bench``): seahinf in
   process, python-control's ``hinfsyn`` on the balanced and the unbalanced plant and, if
   GNU Octave with its control package is installed, Octave's ``hinfsyn``, each peer in a
   child process under a time limit;
2. the whole ``seahinf synth`` process on one spec and where its time goes
   (``process_bench``);
3. batch throughput (``batch_throughput``);
4. the speed goals of issue 12 (``speed_goals``), each with its figure and met / not met,
   also printed on stdout. ``--quick`` measures only those, with fewer repeats, a small
   batch and no test-suite run, in under a minute (a smoke check: ``make bench-quick``);
5. the benchmarks of :data:`EXTRA_BENCHES` that are present (``benchmarks/<name>.py`` with
   ``measure() -> dict``), each dict shown as a table.

Not part of ``make test``: timings depend on the machine and on what else runs on it
(the load average is recorded at the start and at the end).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import sys
from importlib import metadata
from pathlib import Path

import process_bench
import speed_goals
import synthesis_bench
from peers import octave_version

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
SPEC = HERE.parent / "specs" / "paper-k3000.yaml"
LIBRARIES = ("numpy", "scipy", "control", "slycot", "matplotlib", "pydantic", "typer")
EXTRA_BENCHES = (
    "wait_goals",
    "passive_bench",
    "schedule_bench",
    "tune_bench",
    "certificate_bench",
)
"""Benchmarks of other commands (issue 30's goals, the passive design, the scheduled family,
the stiffness certificate at the rate), imported and run only when their file exists: each
has ``measure() -> dict``."""


def machine() -> dict:
    """What the numbers were measured on."""
    import numpy as np

    cpu = next(
        (
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if line.startswith("model name")
        ),
        platform.processor(),
    )
    blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
    return {
        "cores": len(os.sched_getaffinity(0)),
        "cpu": cpu,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "libraries": {name: metadata.version(name) for name in LIBRARIES},
        "blas": f"{blas.get('name')} {blas.get('version')}",
        "environment": {
            name: os.environ.get(name, "(unset)")
            for name in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS")
        },
        "octave": octave_version() or "not installed (Octave rows skipped)",
        "load_average_start": os.getloadavg(),
    }


def extra_benches() -> dict:
    """Run every benchmark of :data:`EXTRA_BENCHES` that is present; name -> its dict.

    One that fails is recorded as ``{"error": ...}`` and the others still run.
    """
    results = {}
    for name in EXTRA_BENCHES:
        if not (HERE / f"{name}.py").exists():
            continue
        print(f"{name} ...", file=sys.stderr)
        try:
            results[name] = importlib.import_module(name).measure()
        except Exception as exc:  # a broken peer bench must not lose the others
            results[name] = {"error": f"{type(exc).__name__}: {exc}"}
    return results


def extra_markdown(extra: dict) -> list[str]:
    """A section per extra benchmark: its own ``markdown(figures)`` where it has one, else its
    figures as a two-column table."""
    lines = []
    for name, figures in extra.items():
        module = importlib.import_module(name) if (HERE / f"{name}.py").exists() else None
        if hasattr(module, "markdown") and "error" not in figures:  # a bench's own table
            lines += module.markdown(figures)
            continue
        lines += ["", f"## {name}", "", "| figure | value |", "|---|---|"]
        lines += [f"| {key} | {json.dumps(value)} |" for key, value in figures.items()]
    return lines


def batch_markdown() -> str:
    """The batch section: ``batch_throughput``'s table, without its title."""
    table = RESULTS / "batch_throughput.md"
    text = table.read_text() if table.exists() else "Not measured.\n"
    return "\n".join(line for line in text.splitlines() if not line.startswith("# ")).strip() + "\n"


def render(results: dict, batch_md: str) -> str:
    """The markdown report."""
    m = results["machine"]
    libraries = ", ".join(f"{k} {v}" for k, v in m["libraries"].items())
    env = ", ".join(f"{k}={v}" for k, v in m["environment"].items())
    start, end = _loads(m["load_average_start"]), _loads(m["load_average_end"])
    load = f"{start} at the start, {end} at the end"
    syn = results["synthesis"]
    lines = [
        "# seahinf benchmarks",
        "",
        f"Machine: {m['cores']} cores, {m['cpu']}; {m['platform']}; Python {m['python']}; "
        f"{libraries}; BLAS {m['blas']}; {env}; {m['octave']}. Load average {load} "
        "(the machine was shared: timings are noisy, medians are quoted).",
        "Rerun: `make bench` (or `.venv/bin/python benchmarks/run.py --help`).",
        "",
        "## Goals",
        "",
        "| goal | met | detail |",
        "|---|---|---|",
    ]
    for name, goal in syn["goals"].items():
        detail = goal["detail"]
        lines.append(f"| {name.replace('_', ' ')} | {'yes' if goal['met'] else 'NO'} | {detail} |")
    synth_s = results["process"]["commands"]["synth (one spec, plots included)"]["median_s"]
    lines.append(
        f"| whole-process synth of one spec within a few seconds | "
        f"{'yes' if synth_s < 5 else 'NO'} | median {synth_s:.2f} s (below) |"
    )
    lines += ["", "## Speed goals (issue 12)", "", *speed_goals.table(results["speed"]["goals"])]
    lines += [
        "",
        "## Synthesis: seahinf",
        "",
        "Median of in-process runs of `build_generalized_plant` + `synthesize` (bisection, "
        "verification of every gamma, final design 1 % above the optimum). Verified norm: "
        "the larger of AB13DD (seahinf's `hinf_norm`) and `control.linfnorm` on the loop "
        "closed with `lower_lft`. Lower bound: seahinf's `gamma_lower` (largest gamma not "
        "achieved); best known: smallest verified norm of any stable loop seen, any solver.",
        "",
        "| case | sensor noise (m) | time, median (min) (ms) | SB10FD calls | optimum bracket "
        "| verified norm | norm / lower bound | norm / best known "
        "| fastest controller pole (rad/s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for case in syn["cases"]:
        s = case["seahinf"]
        if s["status"] != "ok":
            lines.append(
                f"| {case['case']} | {case['sensor_noise']:.0e} | design failed: "
                f"{s['message'].splitlines()[0]} | | | | | | |"
            )
            continue
        lines.append(
            f"| {case['case']} | {case['sensor_noise']:.0e} | {s['seconds_median'] * 1e3:.1f} "
            f"({s['seconds_min'] * 1e3:.1f}) | "
            f"{s['sb10fd_calls']} | [{s['gamma_lower']:.5g}, {s['gamma_upper']:.5g}] | "
            f"{_norm(s)} | {_ratio(s['norm_over_lower_bound'])} | "
            f"{_ratio(s['norm_over_best_known'])} | {s['fastest_controller_pole']:.3g} |"
        )
    lines += [
        "",
        "## Synthesis: peers on the same plant",
        "",
        f"Each peer runs in a child process, killed after {syn['time_limit_seconds']:g} s "
        '("timeout"); times are of the solver call alone (median when it was fast enough '
        "to repeat). python-control's `hinfsyn(P, nmeas, 1)` on the plant as built "
        "(unbalanced) and after seahinf's state balancing (balanced); Octave's "
        "`hinfsyn` on the balanced plant. Norms are verified exactly as seahinf's; "
        '"AB13DD / linfnorm" shows both when they disagree by more than 0.1 %.',
        "",
        "| case | sensor noise (m) | solver | time (s) | reported gamma | verified norm | "
        "norm / seahinf's | norm / lower bound | fastest controller pole (rad/s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for case in syn["cases"]:
        for p in case["peers"]:
            label = f"{p['solver']} ({p['coordinates']})"
            head = f"| {case['case']} | {case['sensor_noise']:.0e} | {label} |"
            if p["status"] != "ok":
                what = "timeout" if p["status"] == "timeout" else f"error: {p['message']}"
                lines.append(f"{head} {what} | | | | | |")
            elif not p["stable"]:
                lines.append(
                    f"{head} {p['seconds']:.3g} | {p['gamma']:.5g} | unstable loop | | | "
                    f"{p['fastest_controller_pole']:.3g} |"
                )
            else:
                lines.append(
                    f"{head} {p['seconds']:.3g} | {p['gamma']:.5g} | {_norm(p)} | "
                    f"{_ratio(p['norm_over_seahinf'])} | {_ratio(p['norm_over_lower_bound'])} | "
                    f"{p['fastest_controller_pole']:.3g} |"
                )
    lines += _process_section(results["process"])
    lines += ["", "## Batch throughput", "", batch_md]
    lines += extra_markdown(results.get("extra", {}))
    return "\n".join(lines)


def _process_section(process: dict) -> list[str]:
    lines = [
        "",
        f"## Whole process: `seahinf synth {process['spec']}`",
        "",
        "Wall time of new processes (median of the runs; plots included):",
        "",
        "| command | median (s) | min (s) |",
        "|---|---|---|",
    ]
    for name, run in process["commands"].items():
        lines.append(f"| `seahinf {name}` | {run['median_s']:.2f} | {run['min_s']:.2f} |")
    phases = process["phases"]
    lines += [
        "",
        "Where the time of one synth goes (in-process timers wrapped around the product's "
        "functions by `benchmarks/process_bench.py`, median over runs):",
        "",
        "| phase | seconds |",
        "|---|---|",
    ]
    for name in process_bench.PHASE_ORDER:
        if name in phases:
            lines.append(f"| {name} | {phases[name]:.3f} |")
    lines.append(f"| **total** | **{phases['total']:.3f}** |")
    parts = ", ".join(
        f"{name} {phases[name]:.3f} s" for name in process_bench.PLOT_PARTS if name in phases
    )
    lines += [
        "",
        f"Inside the plots: {parts or 'not measured'} (mathtext is part of the other two).",
        "",
        f"`python -X importtime` of the same run: {process['imports']['total_s']:.2f} s of "
        "imports (self time per top-level package; importtime itself adds overhead):",
        "",
        "| package | seconds |",
        "|---|---|",
    ]
    for name, seconds in process["imports"]["per_package_s"].items():
        lines.append(f"| {name} | {seconds:.3f} |")
    return lines


def _norm(entry: dict) -> str:
    if entry.get("norms_agree", True) or entry.get("norm_linfnorm") is None:
        return f"{entry['norm']:.5g}"
    return f"{entry['norm']:.5g} ({entry['norm_ab13dd']:.5g} / {entry['norm_linfnorm']:.5g})"


def _ratio(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.4f}"


def _loads(values) -> str:
    return "/".join(f"{v:.1f}" for v in values)


def rerender() -> None:
    """Rewrite bench.md (goals re-checked) from the measurements in bench.json."""
    results = json.loads((RESULTS / "bench.json").read_text())
    results["synthesis"]["goals"] = synthesis_bench.goals(results["synthesis"]["cases"])
    (RESULTS / "bench.json").write_text(json.dumps(results, indent=2) + "\n")
    (RESULTS / "bench.md").write_text(render(results, batch_markdown()))


def print_goals(goals: dict) -> None:
    """Print every speed goal with its figure and verdict (the line ``make bench`` ends on)."""
    for goal in goals.values():
        print(f"{'met    ' if goal['met'] else 'NOT MET'}  {goal['goal']}: {goal['detail']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9, help="seahinf runs per case")
    parser.add_argument("--limit", type=float, default=30.0, help="peer time limit, s")
    parser.add_argument("--runs", type=int, default=5, help="new processes per command")
    parser.add_argument("--no-octave", action="store_true", help="skip Octave")
    parser.add_argument(
        "--quick", action="store_true", help="only the speed goals, small and fast (< 1 min)"
    )
    parser.add_argument(
        "--render-only", action="store_true", help="rewrite bench.md from bench.json, no runs"
    )
    args = parser.parse_args()
    if args.render_only:
        rerender()
        return
    RESULTS.mkdir(exist_ok=True)
    if args.quick:
        speed = speed_goals.measure(quick=True)
        (RESULTS / "quick.json").write_text(json.dumps(speed, indent=2) + "\n")
        (RESULTS / "quick.md").write_text(
            "# seahinf speed goals (quick)\n\n" + "\n".join(speed_goals.table(speed["goals"]))
        )
        print_goals(speed["goals"])
        return
    info = machine()
    octave = not args.no_octave and not info["octave"].startswith("not installed")
    print("synthesis: seahinf and peers per case and noise level ...", file=sys.stderr)
    synthesis = synthesis_bench.main(args.repeats, args.limit, octave)
    print("whole process: seahinf synth ...", file=sys.stderr)
    process = process_bench.main(SPEC, args.runs)
    print("speed goals, batch throughput and the test suite ...", file=sys.stderr)
    speed = speed_goals.measure(quick=False)
    extra = extra_benches()
    info["load_average_end"] = os.getloadavg()
    results = {
        "machine": info,
        "synthesis": synthesis,
        "process": process,
        "batch": speed.pop("batch"),
        "speed": speed,
        "extra": extra,
    }
    (RESULTS / "bench.json").write_text(json.dumps(results, indent=2) + "\n")
    (RESULTS / "bench.md").write_text(render(results, batch_markdown()))
    print(f"wrote {RESULTS / 'bench.md'} and bench.json", file=sys.stderr)
    print_goals(speed["goals"])
    for name, figures in extra.items():
        print(f"{name}: " + ", ".join(f"{key} {value}" for key, value in figures.items()))


if __name__ == "__main__":
    main()
