"""``seahinf tune`` on the paper's cases (issue 31): the goals and the time they take.

``measure`` runs the command as a user does (a child process, 200 trials, seed 0, no plots,
``--jobs 2`` on this machine's two cores) on the paper's k_des 3000 N/m case with
``requirements: {max_peak_force: 15}`` and on 4500 N/m with ``{max_peak_force: 20}``, and
records each best max tracking error against the issue's goal (2.0 % and 2.9 %, within 3
minutes). Run: ``python benchmarks/tune_bench.py``; ``make bench`` calls ``measure()``
(``benchmarks/run.py``).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

SPECS = Path(__file__).resolve().parent.parent / "specs"
CASES = (("paper-k3000", 15.0, 0.020), ("paper-k4500", 20.0, 0.029))
"""Spec, the peak-force requirement, and the max tracking error the tune must reach."""
TRIALS, LIMIT_S = 200, 180.0


def measure() -> dict:
    """Return per case: the best error, its goal, the wall time and whether both are met."""
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, force, goal in CASES:
            data = yaml.safe_load((SPECS / f"{name}.yaml").read_text())
            data["requirements"] = {"max_peak_force": force}
            spec = Path(tmp) / f"{name}.yaml"
            spec.write_text(yaml.safe_dump(data))
            out = Path(tmp) / f"{name}-tune"
            started = time.perf_counter()
            subprocess.run([sys.executable, "-m", "sea_hinf.cli", "tune", str(spec), "--trials",
                            str(TRIALS), "--jobs", "2", "--no-plots", "--out", str(out)],
                           check=True, capture_output=True)  # fmt: skip
            seconds = time.perf_counter() - started
            doc = json.loads((out / "tune.json").read_text())
            best = doc["trials"][doc["best"]]["metrics"]
            rows[name] = {
                "max_peak_force": force,
                "best_max_tracking_error": best["max_tracking_error"],
                "best_peak_force": best["peak_force"],
                "goal": goal,
                "wall_s": seconds,
                "met": best["max_tracking_error"] <= goal and seconds <= LIMIT_S,
            }
    return rows


if __name__ == "__main__":
    print(json.dumps(measure(), indent=2))
