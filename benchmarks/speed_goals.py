"""The speed goals of issue 12, each measured and judged: figure and met / not met.

Where users wait: the analyses of a design, the plots, the whole ``seahinf synth`` process,
batch throughput, the synthesis itself and ``make test``. The machine is usually shared,
so goals are judged on ratios measured in the same run and on CPU time where the wall time
is noisy (medians of repeated runs). ``measure(quick=True)`` runs every goal in well under
a minute with fewer repeats, a small batch and without the test suite (its last full
figure, if any, is shown instead).
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SPEC = ROOT / "specs" / "paper-k3000.yaml"
PAPER = tuple(ROOT / "specs" / f"paper-k{k}.yaml" for k in (300, 3000, 4500))
DEPENDENCIES = (
    "import numpy, scipy.linalg, slycot, pydantic, yaml, typer, matplotlib; "
    "matplotlib.use('Agg'); import matplotlib.pyplot"
)
"""The bare imports of what ``seahinf synth`` needs (plots included), for the process goal."""
LIMITS = {
    "analyses": 2.0,
    "plots": 0.5,
    "process": 2.0,
    "batch_per_core": 10.0,
    "batch_speedup": 1.8,
    "synthesis": 0.020,
    "test_suite": 60.0,
}
LAST_TEST_RUN = HERE / "results" / "test_suite.json"


def cpu_medians(functions: list, runs: int) -> list[float]:
    """Median CPU times of several functions, their runs interleaved (after one warm-up each).

    Interleaved, so that a change of the machine's load during the measurement weighs on
    every function alike (the ratios of the goals are then steadier).
    """
    for function in functions:
        function()
    times: list[list[float]] = [[] for _ in functions]
    for _ in range(runs):
        for function, spent in zip(functions, times, strict=True):
            started = time.process_time()
            function()
            spent.append(time.process_time() - started)
    return [statistics.median(spent) for spent in times]


def analyses_ratio(runs: int) -> dict:
    """``design(spec)`` against ``design(spec, analyze=False)`` on paper k3000, CPU time."""
    from sea_hinf.loading import load_spec
    from sea_hinf.pipeline import design

    spec = load_spec(SPEC)
    full, bare = cpu_medians([lambda: design(spec), lambda: design(spec, analyze=False)], runs)
    ratio = full / bare
    return _goal(
        "design with all default analyses <= 2x without",
        ratio <= LIMITS["analyses"],
        f"{ratio:.2f}x ({full * 1e3:.0f} ms vs {bare * 1e3:.0f} ms CPU, paper k3000)",
        ratio=ratio,
        with_analyses_s=full,
        without_s=bare,
    )


def synthesis_per_case(runs: int) -> dict:
    """Median of ``build_generalized_plant`` + ``synthesize`` per paper case, CPU time.

    Also the part of it spent inside SLICOT's compiled SB10FD and AB13DD (their count is
    fixed by the search's path, which the goal keeps): the floor no Python change can go
    below, measured in the same run on separate, instrumented runs.
    """
    from sea_hinf.loading import load_spec
    from sea_hinf.plant import build_generalized_plant
    from sea_hinf.reproducible import single_threaded_blas
    from sea_hinf.synthesis import synthesize

    @single_threaded_blas
    def synthesize_spec(spec):
        return synthesize(build_generalized_plant(spec), spec.synthesis)

    specs = [load_spec(path) for path in PAPER]
    times = cpu_medians([lambda spec=spec: synthesize_spec(spec) for spec in specs], runs)
    medians = {spec.name: seconds for spec, seconds in zip(specs, times, strict=True)}
    floors = {spec.name: slicot_seconds(lambda spec=spec: synthesize_spec(spec), runs)
              for spec in specs}  # fmt: skip
    slowest = max(medians.values())
    figures = ", ".join(
        f"{name} {s * 1e3:.1f} ms (SLICOT {floors[name] * 1e3:.1f})" for name, s in medians.items()
    )
    return _goal(
        "synthesis <= 20 ms per paper case (median)",
        slowest <= LIMITS["synthesis"],
        figures,
        per_case_s=medians,
        slicot_per_case_s=floors,
    )


def slicot_seconds(function, runs: int) -> float:
    """Median CPU time of one ``function()`` spent inside slycot's compiled SB10FD and AB13DD."""
    from slycot import _wrapper

    spent = [0.0]

    def timed(routine):
        def call(*args):
            started = time.process_time()
            try:
                return routine(*args)
            finally:
                spent[0] += time.process_time() - started

        return call

    originals = {name: getattr(_wrapper, name) for name in ("sb10fd", "ab13dd")}
    per_run = []
    try:
        for name, routine in originals.items():
            setattr(_wrapper, name, timed(routine))
        for _ in range(runs):
            spent[0] = 0.0
            function()
            per_run.append(spent[0])
    finally:
        for name, routine in originals.items():
            setattr(_wrapper, name, routine)
    return statistics.median(per_run)


def process_ratio(runs: int) -> dict:
    """Wall time of ``seahinf synth SPEC`` against the bare import of its dependencies.

    Both in new processes, interleaved, in the same run; medians. Both with OpenBLAS on one
    thread, as ``seahinf`` starts it: with its default pool, the bare import alone took
    0.15 s longer while another job ran (0.75 s against 0.60 s), which flattered the ratio.
    """
    seahinf = str(Path(sys.executable).parent / "seahinf")
    synth_times, import_times = [], []
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    with tempfile.TemporaryDirectory(prefix="seahinf-goal-") as out:
        for _ in range(runs):
            for command, times in (
                ([seahinf, "synth", str(SPEC), "--out", out, "--force"], synth_times),
                ([sys.executable, "-c", DEPENDENCIES], import_times),
            ):
                started = time.perf_counter()
                subprocess.run(command, check=True, capture_output=True, env=env)
                times.append(time.perf_counter() - started)
    synth, imports = statistics.median(synth_times), statistics.median(import_times)
    ratio = synth / imports
    return _goal(
        "whole-process synth <= 2x the bare import of its dependencies",
        ratio <= LIMITS["process"],
        f"{ratio:.2f}x (synth {synth:.2f} s, imports {imports:.2f} s, wall medians, "
        "OpenBLAS on one thread in both)",
        ratio=ratio,
        synth_s=synth,
        imports_s=imports,
    )


def plots_time(runs: int) -> dict:
    """CPU time inside the ``plot_*`` functions of one synth (process_bench's phase profile).

    CPU time, because the wall time of the same work doubled when other jobs ran.
    """
    import process_bench

    with tempfile.TemporaryDirectory(prefix="seahinf-goal-") as out:
        phases = process_bench.phase_profile(SPEC, Path(out), runs)
    plots = phases.get(process_bench.PLOTS_CPU, float("nan"))
    draw, png = (phases.get(name, 0.0) for name in process_bench.PLOT_PARTS[:2])
    return _goal(
        "plots of one synth <= 0.5 s",
        plots <= LIMITS["plots"],
        f"{plots:.2f} s CPU ({phases.get('plots', 0.0):.2f} s wall; drawing {draw:.2f} s, "
        f"PNG encoding {png:.2f} s, wall medians)",
        phases_s=phases,
    )


def batch_goals(count: int, rounds: int, dask: bool) -> tuple[dict, dict, dict]:
    """Batch without plots: specs per second on one core, and 2 jobs over 1."""
    import batch_throughput

    results = batch_throughput.main(count, rounds, dask=dask)
    one = results["runs"]["jobs 1"]
    per_cpu = 1.0 / one["cpu_seconds_per_spec"]
    speedup = results["speedup_jobs2_over_jobs1"]
    per_core = _goal(
        "batch without plots >= 10 specs/s per core",
        per_cpu >= LIMITS["batch_per_core"],
        f"{per_cpu:.1f} specs per CPU second ({one['specs_per_second']:.1f} specs/s wall, "
        f"jobs 1, {one['specs']} specs)",
        specs_per_cpu_second=per_cpu,
    )
    scaling = _goal(
        "batch: two jobs >= 1.8x one",
        speedup >= LIMITS["batch_speedup"],
        f"{speedup:.2f}x (load after: {results['runs']['jobs 2']['load_average_1min_after']})",
        speedup=speedup,
    )
    return per_core, scaling, results


def test_suite(quick: bool) -> dict:
    """Wall time of ``make test``'s pytest run (the Makefile's options), s."""
    name = "make test under 60 s on 2 cores"
    if quick:
        if LAST_TEST_RUN.exists():
            last = json.loads(LAST_TEST_RUN.read_text())
            return _goal(
                name,
                last["seconds"] < LIMITS["test_suite"],
                f"{last['seconds']:.0f} s (last full bench, not rerun in --quick)",
                **last,
            )
        return _goal(name, False, "not measured (--quick; run the full bench)")
    command = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *_xdist()]
    started = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    seconds = time.perf_counter() - started
    summary = (done.stdout.strip().splitlines() or [""])[-1]
    record = {"seconds": seconds, "summary": summary, "command": " ".join(command[1:])}
    LAST_TEST_RUN.parent.mkdir(exist_ok=True)
    LAST_TEST_RUN.write_text(json.dumps(record, indent=2) + "\n")
    met = done.returncode == 0 and seconds < LIMITS["test_suite"]
    return _goal(name, met, f"{seconds:.0f} s ({summary})", **record)


def _xdist() -> list[str]:
    """``-n 2`` when pytest-xdist is installed (as ``make test`` runs it), else nothing."""
    import importlib.util

    return ["-n", "2"] if importlib.util.find_spec("xdist") else []


def measure(quick: bool = False) -> dict:
    """Every goal, measured; ``quick`` for a smoke check in under a minute."""
    runs = 3 if quick else 9
    goals = {
        "analyses": analyses_ratio(runs),
        "synthesis": synthesis_per_case(runs),
        "process": process_ratio(2 if quick else 5),
        "plots": plots_time(1 if quick else 3),
    }
    per_core, scaling, batch = batch_goals(16 if quick else 200, 1 if quick else 2, not quick)
    goals["batch_per_core"], goals["batch_speedup"] = per_core, scaling
    goals["test_suite"] = test_suite(quick)
    return {"quick": quick, "goals": goals, "batch": batch}


def table(goals: dict) -> list[str]:
    """Markdown rows: goal, figure, met."""
    lines = ["| goal | measured | met |", "|---|---|---|"]
    for goal in goals.values():
        lines.append(f"| {goal['goal']} | {goal['detail']} | {'yes' if goal['met'] else 'NO'} |")
    return lines


def _goal(goal: str, met: bool, detail: str, **figures) -> dict:
    return {"goal": goal, "met": bool(met), "detail": detail, **figures}
