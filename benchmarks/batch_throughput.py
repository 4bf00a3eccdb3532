"""Throughput of ``seahinf batch``: specs per second for 1 and 2 local jobs and a Dask cluster.

Generates a grid of specs over the target's stiffness and damping (the paper's actuator and
weights) in a temporary folder, runs the same batch with ``--jobs 1``, ``--jobs 2`` and on a
local Dask cluster of two single-threaded worker processes, all without plots (the sweep
setting), plus a short run with plots to show what they cost. Checks that every run gives
byte-identical ``controller.json`` and ``report.json`` files. Not part of ``make test``.

Run: ``.venv/bin/python benchmarks/batch_throughput.py [--count N]``; results go to
``benchmarks/results/batch_throughput.{md,json}``. ``main()`` returns the results dict.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import yaml

from sea_hinf.batch import BatchOptions, run_batch
from sea_hinf.loading import packaged_spec_paths

RESULTS = Path(__file__).resolve().parent / "results"
STIFFNESS = (300.0, 4500.0)
"""Target stiffness range, N/m: the paper's softest and stiffest cases."""
DAMPING = (20.0, 60.0)
"""Target damping range, N/(m/s), around the paper's 49."""
PLOTTED = 12
"""Specs of the extra run with plots."""


def write_grid(folder: Path, count: int) -> list[Path]:
    """Write about ``count`` specs, a stiffness x damping grid, into ``folder``."""
    base = yaml.safe_load(next(p for p in packaged_spec_paths() if "k3000" in p.name).read_text())
    n_damping = max(1, round(np.sqrt(count / 2)))
    n_stiffness = max(1, int(np.ceil(count / n_damping)))
    paths = []
    for k in np.linspace(*STIFFNESS, n_stiffness):
        for b in np.linspace(*DAMPING, n_damping):
            name = f"grid-k{k:.0f}-b{b:.1f}"
            spec = {**base, "name": name, "description": "throughput benchmark grid point"}
            spec["target"] = {"mass": 0.2, "damping": float(b), "stiffness": float(k)}
            path = folder / f"{name}.yaml"
            path.write_text(yaml.safe_dump(spec, sort_keys=False))
            paths.append(path)
    return paths[:count]


def timed_run(specs: list[Path], out: Path, **options) -> dict:
    """Run one batch; return its wall time, throughput, CPU time and status counts.

    CPU time is that of the forked local workers (reaped children) plus this process's
    (the batch's own: collecting results, writing the folders and the summary), also
    given alone; Dask's workers are not our children, so it is None there.
    """
    shutil.rmtree(out, ignore_errors=True)
    workers_before, own_before = _cpu(resource.RUSAGE_CHILDREN), _cpu(resource.RUSAGE_SELF)
    started = time.perf_counter()
    result = run_batch(specs, BatchOptions(out=out, **options))
    seconds = time.perf_counter() - started
    own = _cpu(resource.RUSAGE_SELF) - own_before
    cpu = _cpu(resource.RUSAGE_CHILDREN) - workers_before + own
    local = not options.get("scheduler")
    return {
        "specs": len(specs),
        "seconds": round(seconds, 2),
        "specs_per_second": round(len(specs) / seconds, 3),
        "cpu_seconds_per_spec": round(cpu / len(specs), 3) if local else None,
        "batch_process_cpu_seconds_per_spec": round(own / len(specs), 4),
        "load_average_1min_after": round(os.getloadavg()[0], 2),
        "counts": {k: v for k, v in result.counts().items() if v},
    }


def best(runs: list[dict]) -> dict:
    """Return the fastest of repeated runs (the least disturbed by other load)."""
    return {**max(runs, key=lambda r: r["specs_per_second"]), "rounds": len(runs)}


def _cpu(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def same_files(first: Path, second: Path) -> bool:
    """True when both output roots hold byte-identical controller.json and report.json."""
    names = sorted(p.name for p in first.iterdir() if p.is_dir())
    return all(
        (first / n / f).read_bytes() == (second / n / f).read_bytes()
        for n in names
        for f in ("controller.json", "report.json")
    )


def main(count: int = 200, rounds: int = 2, dask: bool = True) -> dict:
    """Run the benchmark on ``count`` generated specs; write and return the results.

    The set-ups run ``rounds`` times, interleaved, and the fastest round of each is
    reported: on a shared machine the other load varies from one minute to the next.
    The Dask cluster lives only while its own set-up runs: idle, its scheduler and two
    workers took 9 % of a core (heartbeats), which the local runs would have paid for.
    ``dask=False`` (the quick bench) skips the Dask cluster and the run with plots.
    """
    with tempfile.TemporaryDirectory(prefix="seahinf-bench-") as tmp:
        root = Path(tmp)
        (root / "specs").mkdir()
        specs = write_grid(root / "specs", count)
        setups: dict[str, dict] = {"jobs 1": {"jobs": 1}, "jobs 2": {"jobs": 2}}
        if dask:
            setups["dask, 2 workers"] = {}
        measured: dict[str, list[dict]] = {name: [] for name in setups}
        startups = []
        for _ in range(rounds):
            for name, options in setups.items():
                out = root / name.replace(" ", "_").replace(",", "")
                if name.startswith("dask"):
                    with _local_cluster(startups) as address:
                        measured[name].append(timed_run(specs, out, plots=False, scheduler=address))
                else:
                    measured[name].append(timed_run(specs, out, plots=False, **options))
        others = ("jobs_2", "dask_2_workers") if dask else ("jobs_2",)
        identical = all(same_files(root / "jobs_1", root / other) for other in others)
        runs = {name: best(values) for name, values in measured.items()}
        if dask:
            runs["dask, 2 workers"]["cluster_startup_seconds"] = round(min(startups), 2)
            runs["jobs 2, with plots"] = timed_run(
                specs[:PLOTTED], root / "plots", jobs=2, plots=True
            )
    results = {
        "benchmark": "seahinf batch throughput",
        "grid": {"stiffness_N_per_m": STIFFNESS, "damping_Ns_per_m": DAMPING, "specs": count},
        "machine": {
            "cores": len(os.sched_getaffinity(0)),
            "python": platform.python_version(),
            "platform": platform.platform(),
        },
        "rounds": rounds,
        "runs": runs,
        "speedup_jobs2_over_jobs1": round(
            runs["jobs 2"]["specs_per_second"] / runs["jobs 1"]["specs_per_second"], 2
        ),
        "identical_files_across_runs": identical,
    }
    write_results(results)
    return results


@contextmanager
def _local_cluster(startups: list[float]) -> Iterator[str]:
    """A local Dask cluster of two single-threaded worker processes; its start-up is noted."""
    from dask.distributed import LocalCluster

    started = time.perf_counter()
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        startups.append(time.perf_counter() - started)
        yield cluster.scheduler_address


def write_results(results: dict) -> None:
    """Write batch_throughput.json and batch_throughput.md into benchmarks/results/."""
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "batch_throughput.json").write_text(json.dumps(results, indent=2) + "\n")
    machine = results["machine"]
    lines = [
        "# seahinf batch throughput",
        "",
        f"{results['grid']['specs']} generated specs (target stiffness "
        f"{STIFFNESS[0]:g}-{STIFFNESS[1]:g} N/m x damping {DAMPING[0]:g}-{DAMPING[1]:g} "
        f"N/(m/s)), no plots unless stated; {machine['cores']} cores, Python "
        f"{machine['python']}. Each set-up ran {results['rounds']} times, interleaved; the "
        "fastest round is shown (the machine is shared; 'load after' is its 1-minute load "
        "average). Rerun: `.venv/bin/python benchmarks/batch_throughput.py`.",
        "",
        "| run | specs | wall time (s) | specs/s | CPU s per spec (batch process) | load after "
        "| outcomes |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, run in results["runs"].items():
        counts = ", ".join(f"{n} {s}" for s, n in run["counts"].items())
        own = run["batch_process_cpu_seconds_per_spec"]
        cpu = "" if run["cpu_seconds_per_spec"] is None else f"{run['cpu_seconds_per_spec']:.3f}"
        cpu += f" ({own:.3f})" if cpu else ""
        lines.append(
            f"| {name} | {run['specs']} | {run['seconds']:.1f} | "
            f"{run['specs_per_second']:.2f} | {cpu} | {run['load_average_1min_after']:.1f} | "
            f"{counts} |"
        )
    dask = results["runs"].get("dask, 2 workers")
    startup = (
        f"Dask cluster start-up (not in its wall time): {dask['cluster_startup_seconds']:.1f} s."
        if dask
        else "Dask not run (quick bench)."
    )
    lines += [
        "",
        f"Speed-up of 2 jobs over 1: {results['speedup_jobs2_over_jobs1']:.2f}x. {startup}",
        f"controller.json and report.json identical across the runs: "
        f"{'yes' if results['identical_files_across_runs'] else 'NO'}.",
        "",
    ]
    (RESULTS / "batch_throughput.md").write_text("\n".join(lines))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=200, help="number of generated specs")
    parser.add_argument("--rounds", type=int, default=2, help="repetitions of each set-up")
    arguments = parser.parse_args()
    print(json.dumps(main(arguments.count, arguments.rounds), indent=2))
