"""Whole-process cost of ``seahinf synth`` on one spec, and where the time goes.

Three views, each from new processes (cold interpreter; the OS file cache is warm after
the first run, as it is for a user running the tool twice):

- wall time of the real command, ``seahinf synth SPEC --out DIR`` (plots included), and of
  the commands that should not pay for the numerics (``--version``, ``validate``,
  ``schema``);
- ``python -X importtime`` of the same synth run, self time summed per top-level package;
- phases, from in-process timers that this harness wraps around the product's functions
  (the product carries no instrumentation): imports, spec loading, synthesis, simulation,
  analyses, plots (every ``plot_*`` function, with matplotlib's layout, PNG rendering and
  mathtext parsing inside them; also in CPU time; all drawn in the one process, where the
  real command draws half of them in a forked child), the other files.

Run as a script with ``--phases SPEC OUT RESULT``, this module is the child of the phase
profile.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

BIN = Path(sys.executable).parent
PHASE_ORDER = (
    "import: command line (typer)",
    "import: spec and pipeline (pydantic, yaml, numpy, scipy, slycot)",
    "import: plots (matplotlib)",
    "spec loading",
    "synthesis",
    "simulation",
    "analyses (assess_design)",
    "plots",
    "report, controller and analysis files",
    "other",
)
PLOT_PARTS = ("plot drawing (FigureCanvasAgg.draw)", "PNG encoding (zlib)", "mathtext")
PLOTS_CPU = "plots (CPU time)"
"""The plots phase in CPU time of the process (the wall time is noisy on a shared machine)."""


def wall_times(command: list[str], runs: int) -> list[float]:
    """Run ``command`` ``runs`` times in new processes; return the wall times, s."""
    times = []
    for _ in range(runs):
        started = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True)
        times.append(time.perf_counter() - started)
    return times


def has_command(name: str) -> bool:
    """True when ``seahinf`` has the subcommand ``name`` (other issues add some)."""
    done = subprocess.run([str(BIN / "seahinf"), name, "--help"], capture_output=True)
    return done.returncode == 0


def command_times(spec: Path, out: Path, runs: int) -> dict:
    """Median and minimum wall times of synth and of the light commands."""
    seahinf = str(BIN / "seahinf")
    commands = {
        "synth (one spec, plots included)": [
            seahinf,
            "synth",
            str(spec),
            "--out",
            str(out),
            "--force",
        ]
    }
    commands["--version"] = [seahinf, "--version"]
    if has_command("validate"):
        commands["validate (one spec)"] = [seahinf, "validate", str(spec)]
    if has_command("schema"):
        commands["schema"] = [seahinf, "schema"]
    results = {}
    for name, command in commands.items():
        times = wall_times(command, runs)
        results[name] = {"median_s": statistics.median(times), "min_s": min(times), "runs": runs}
    return results


def import_profile(spec: Path, out: Path) -> dict:
    """``-X importtime`` of one synth run: self time per top-level package, s."""
    code = (
        "import sys; from sea_hinf.cli import main; "
        f"sys.argv = ['seahinf', 'synth', {str(spec)!r}, '--out', {str(out)!r}, '--force']; "
        "main()"
    )
    done = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", code], capture_output=True, text=True
    )
    per_package: dict[str, float] = defaultdict(float)
    for line in done.stderr.splitlines():
        if not line.startswith("import time:") or "self [us]" in line:
            continue
        self_us, _, name = (part.strip() for part in line.removeprefix("import time:").split("|"))
        per_package[name.split(".")[0]] += int(self_us) * 1e-6
    total = sum(per_package.values())
    ranked = sorted(per_package.items(), key=lambda item: -item[1])
    top = dict(ranked[:10])
    top["(all others)"] = total - sum(top.values())
    return {"total_s": total, "per_package_s": top}


def phase_profile(spec: Path, out: Path, runs: int) -> dict:
    """Median time per phase over ``runs`` child processes, s."""
    samples: dict[str, list[float]] = defaultdict(list)
    for _ in range(runs):
        with tempfile.NamedTemporaryFile(suffix=".json") as result:
            command = [sys.executable, __file__, "--phases", str(spec), str(out), result.name]
            subprocess.run(command, check=True, capture_output=True)
            for name, seconds in json.loads(Path(result.name).read_text()).items():
                samples[name].append(seconds)
    return {name: statistics.median(values) for name, values in samples.items()}


def main(spec: Path, runs: int = 5) -> dict:
    """All three views of ``seahinf synth`` on ``spec``."""
    with tempfile.TemporaryDirectory(prefix="seahinf-bench-") as tmp:
        out = Path(tmp)
        return {
            "spec": spec.name,
            "commands": command_times(spec, out, runs),
            "imports": import_profile(spec, out),
            "phases": phase_profile(spec, out, runs),
        }


def wrap_everywhere(owner: object, attribute: str, wrap) -> None:
    """Replace ``owner.attribute`` by ``wrap(original)``, also where sea_hinf's modules bound it
    by a from-import (a timer around a product function, seen by every caller)."""
    original = getattr(owner, attribute, None)
    if original is None:
        return
    wrapper = wrap(original)
    setattr(owner, attribute, wrapper)
    for module in list(sys.modules.values()):
        mine = module.__name__.startswith("sea_hinf") and module is not owner
        if mine and getattr(module, attribute, None) is original:
            setattr(module, attribute, wrapper)


def _child(spec: str, out: str, result: str) -> None:
    """Phase profile of one synth run: wrap the product's functions with timers."""
    totals: dict[str, float] = defaultdict(float)
    cpu: dict[str, float] = defaultdict(float)
    started = time.perf_counter()

    def mark(name: str, since: float) -> float:
        now = time.perf_counter()
        totals[name] += now - since
        return now

    t = started
    import sea_hinf.cli as cli

    t = mark(PHASE_ORDER[0], t)
    import sea_hinf.loading as loading
    import sea_hinf.pipeline as pipeline

    t = mark(PHASE_ORDER[1], t)
    import matplotlib.mathtext
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    import sea_hinf.outputs.plots as plots
    import sea_hinf.outputs.png as png

    t = mark(PHASE_ORDER[2], t)

    def timed(owner: object, attribute: str, name: str) -> None:
        def wrap(original):
            def wrapper(*args, **kwargs):
                begin, begin_cpu = time.perf_counter(), time.process_time()
                try:
                    return original(*args, **kwargs)
                finally:
                    totals[name] += time.perf_counter() - begin
                    cpu[name] += time.process_time() - begin_cpu

            return wrapper

        wrap_everywhere(owner, attribute, wrap)

    timed(loading, "load_spec", "spec loading")
    timed(pipeline, "build_generalized_plant", "synthesis")
    timed(pipeline, "synthesize", "synthesis")
    timed(pipeline, "evaluate_controller", "simulation")
    timed(pipeline, "assess_design", PHASE_ORDER[6])
    timed(pipeline, "write_design", "writing, all")
    for name in dir(plots):
        if name.startswith("plot_"):
            timed(plots, name, "plots")
    timed(FigureCanvasAgg, "draw", PLOT_PARTS[0])
    timed(png, "write_png", PLOT_PARTS[1])
    timed(matplotlib.mathtext.MathTextParser, "parse", PLOT_PARTS[2])
    # Every plot in this process, where the timers are: synth would draw half of them in a
    # forked child (isolation.run_split), whose time these timers would not see.
    import sea_hinf.outputs.design_files as design_files

    design_files.run_split = lambda plans: [plan() for plan in plans]
    t = time.perf_counter()
    cli.app(["synth", spec, "--out", out, "--force"], standalone_mode=False)
    run = time.perf_counter() - t
    totals[PHASE_ORDER[8]] = totals.pop("writing, all", 0.0) - totals["plots"]
    measured = sum(totals[name] for name in PHASE_ORDER[3:9])
    totals["other"] = run - measured
    totals["total"] = time.perf_counter() - started
    totals[PLOTS_CPU] = cpu["plots"]
    Path(result).write_text(json.dumps(totals))


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "--phases":
        _child(*sys.argv[2:])
    else:
        sys.exit("usage: process_bench.py --phases SPEC OUT RESULT (run benchmarks/run.py)")
