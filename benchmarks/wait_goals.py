"""The speed goals of issue 30, each measured beside the floor it is held at.

Where users wait: a ``synthesis.passive: true`` or ``environment`` design, ``compare
--passive``, a passive ``sweep`` and an 8-member ``schedule``. Each command runs as
``seahinf`` runs it (``--no-plots``), in a child process of its own (``--child``) with timers
around what the design cannot shed without changing what it delivers, its floor:

- the cone solver: Clarabel's own solve time of every cone program (``solve_cones``);
- the exact tests: the positive-real test (``assess_passivity``), the class test
  (``assess_coupled_stability``), the box test of every round (``BoxRows.unstable``), the
  box-safety analysis (``assess_box_safety``) and the class test at the loop rate
  (``assess_rate_coupling``: the schedule's members, 2625 sampled environments each).

Nested calls count once (the outermost). A goal whose floor alone is above it cannot be met
by trimming the rest: only by a cheaper cone program or fewer exact tests, which change the
design, or by a faster solver (none measured faster on these programs: the design note).
CPU times are of the whole child process (user + system); ``compare``'s wall time is also
measured as the command runs on every core (its floor there: the floor's CPU over the cores).
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml
from process_bench import wrap_everywhere

HERE = Path(__file__).resolve().parent
SPECS = HERE.parent / "specs"
CASES = ("paper-k300", "paper-k3000", "paper-k4500")
GOALS = {"beyond_plain_cpu": 2.0, "ratio": 2.5, "compare_wall": 10.0, "sweep_wall": 20.0,
         "schedule_cpu": 8.0}  # fmt: skip
EXACT_TESTS = (
    ("sea_hinf.analysis.passivity", "assess_passivity"),
    ("sea_hinf.analysis.coupled", "assess_coupled_stability"),
    ("sea_hinf.analysis.uncertainty", "assess_box_safety"),
    ("sea_hinf.analysis.rate_coupling", "assess_rate_coupling"),
)


def run_timed(arguments: list[str]) -> dict:
    """Run ``seahinf ARGUMENTS`` in a timed child: wall, CPU, solver and exact-test seconds,
    and the exit code (1, a design that failed, is timed too; anything else raises)."""
    with tempfile.NamedTemporaryFile(suffix=".json") as result:
        command = [sys.executable, __file__, "--child", result.name, *arguments]
        subprocess.run(command, check=True, capture_output=True, cwd=HERE.parent)
        figures = json.loads(Path(result.name).read_text())
    if figures["exit"] not in (0, 1):
        raise RuntimeError(f"seahinf {' '.join(arguments)} exited {figures['exit']}")
    return figures


def run_wall(arguments: list[str]) -> float:
    """Wall seconds of ``seahinf ARGUMENTS`` as a user runs it (every core)."""
    started = time.perf_counter()
    subprocess.run([str(Path(sys.executable).parent / "seahinf"), *arguments],
                   capture_output=True, cwd=HERE.parent)  # fmt: skip
    return time.perf_counter() - started


def _variant(case: str, passive: object, folder: Path) -> Path:
    """The shipped spec ``case`` with ``synthesis.passive`` set, written into ``folder``."""
    data = yaml.safe_load((SPECS / f"{case}.yaml").read_text())
    data.setdefault("synthesis", {})["passive"] = passive
    path = folder / f"{case}-{passive}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def measure() -> dict:
    """Every goal of issue 30: the measured figure, the goal and the floor."""
    rows: dict = {}
    with tempfile.TemporaryDirectory(prefix="seahinf-wait-") as tmp:
        folder, out = Path(tmp), str(Path(tmp) / "out")
        for case in CASES:
            runs = {}
            for passive in (False, True, "environment"):
                spec = str(_variant(case, passive, folder))
                runs[passive] = run_timed(["synth", spec, "--no-plots", "-o", out, "--force"])
            plain = runs[False]
            for passive in (True, "environment"):
                run = runs[passive]
                beyond = run["cpu"] - plain["cpu"]
                floor = run["solver"] + run["exact"] - plain["exact"]
                rows[f"{case}, passive: {str(passive).lower()}"] = {
                    "measured": beyond, "goal": GOALS["beyond_plain_cpu"], "floor": floor,
                    "ratio": run["cpu"] / plain["cpu"], "run": run, "plain": plain,
                }  # fmt: skip
        compare = ["compare", "--passive", "--no-plots", "-o", out, "--force"]
        timed = run_timed([*compare, "--jobs", "1"])
        cores = len(os.sched_getaffinity(0))
        rows["compare --passive, three cases"] = {
            "measured": run_wall(compare), "goal": GOALS["compare_wall"],
            "floor": (timed["solver"] + timed["exact"]) / cores, "run": timed, "cores": cores,
        }  # fmt: skip
        sweep = ["sweep", str(SPECS / "k3000-passive.yaml"), "--stiffness", "300:4500:9",
                 "-o", out, "--force"]  # fmt: skip
        timed = run_timed(sweep)
        rows["sweep k3000-passive, 9 points"] = {
            "measured": run_wall(sweep), "goal": GOALS["sweep_wall"],
            "floor": timed["solver"] + timed["exact"], "run": timed,
        }  # fmt: skip
        schedule = run_timed(["schedule", str(SPECS / "paper-k3000.yaml"), "--stiffness",
                              "300:4500:8", "-o", out, "--force"])  # fmt: skip
        rows["schedule paper-k3000, 8 members"] = {
            "measured": schedule["cpu"], "goal": GOALS["schedule_cpu"],
            "floor": schedule["solver"] + schedule["exact"], "run": schedule,
        }  # fmt: skip
    return {"goals": rows}


def markdown(figures: dict) -> list[str]:
    """The goals table: measured, goal, floor, met, and whether the floor is above the goal."""
    lines = [
        "",
        "## Speed goals (issue 30)",
        "",
        "Each command with `--no-plots`, in a child process with timers (benchmarks/"
        "wait_goals.py). Floor: seconds in the cone solver and the exact tests (positive-real, "
        "class, box, class at the rate), which no change that keeps the design removes; "
        "`compare`'s floor on the cores is that CPU over the cores.",
        "",
        "| goal | measured (s) | goal (s) | floor (s) | met | floor above the goal |",
        "|---|---|---|---|---|---|",
    ]
    for name, row in figures["goals"].items():
        if ", passive: " in name:
            what = (f"CPU beyond the plain synth (process {row['ratio']:.1f}x the plain one, "
                    f"goal {GOALS['ratio']:g}x)")  # fmt: skip
        elif name.startswith("schedule"):
            what = "CPU"
        else:
            what = "wall"
        if row["run"]["exit"]:
            name += " (design failed: exit 1)"
        met = "yes" if row["measured"] <= row["goal"] else "NO"
        above = "yes" if row["floor"] > row["goal"] else "no"
        lines.append(f"| {name}: {what} | {row['measured']:.1f} | {row['goal']:g} | "
                     f"{row['floor']:.1f} | {met} | {above} |")  # fmt: skip
    return lines


def _child(result: str, arguments: list[str]) -> None:
    """One command with timers around the floor's functions (see the module's docstring)."""
    started = time.perf_counter()  # the imports are part of what a user waits for
    import importlib

    import sea_hinf.cli as cli
    import sea_hinf.outputs.design_files as design_files
    import sea_hinf.passive_problem as problem
    import sea_hinf.pipeline  # noqa: F401  (imports what the timers wrap, where it is bound)
    from sea_hinf.box_stability import BoxRows

    floor = {"solver": 0.0, "exact": 0.0}
    depth = [0]

    def exact(original):
        def wrapper(*args, **kwargs):
            depth[0] += 1
            begin = time.process_time()
            try:
                return original(*args, **kwargs)
            finally:
                depth[0] -= 1
                if not depth[0]:
                    floor["exact"] += time.process_time() - begin

        return wrapper

    def solver(original):
        def wrapper(*args, **kwargs):
            solved = original(*args, **kwargs)
            floor["solver"] += solved[1]
            return solved

        return wrapper

    # what synth splits into a forked child (isolation.run_split) runs here, where the timers are
    design_files.run_split = lambda plans: [plan() for plan in plans]
    wrap_everywhere(problem, "solve_cones", solver)
    wrap_everywhere(BoxRows, "unstable", exact)
    for module, name in EXACT_TESTS:
        wrap_everywhere(importlib.import_module(module), name, exact)
    try:
        code = cli.app(arguments, standalone_mode=False)
    except SystemExit as exc:
        code = exc.code
    usage = [resource.getrusage(who) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
    figures = {"wall": time.perf_counter() - started, "exit": code or 0,
               "cpu": sum(u.ru_utime + u.ru_stime for u in usage)}  # fmt: skip
    Path(result).write_text(json.dumps({**figures, **floor}))


if __name__ == "__main__":
    if len(sys.argv) > 3 and sys.argv[1] == "--child":
        _child(sys.argv[2], sys.argv[3:])
    else:
        print(json.dumps(measure(), indent=2))
