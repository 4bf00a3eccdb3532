"""Online redesign speed: one new member of a sampled schedule (issue 11).

``measure`` times :func:`sea_hinf.online_redesign.redesign_member` on the paper's
actuator (schedule over 300 / 2400 / 4500 N/m at 10 kHz with one sample of delay, new
targets between the members) after one :func:`~sea_hinf.online_redesign.prepare_redesign`,
with BLAS on one thread (its matrices are small; several threads were 2 to 3 times slower).
What is timed: the new target's spec, its own sampled path, the offset and 10 Lawson steps,
and the member's output map. What is not: verification. Stability needs none (every member
on the shared basis is in the cascade by construction); the matching is checked once per
target, outside the timing, by the discrete norm (``verify_sampled``, AB13DD on the Cayley
transform), and reported as ``worst_ratio`` against the cone program's fit on the same
basis. Run: ``python benchmarks/schedule_bench.py``; ``make bench`` calls ``measure()``
(``benchmarks/run.py``).
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from threadpoolctl import threadpool_limits

from sea_hinf.loading import load_spec, packaged_spec_paths
from sea_hinf.online_redesign import prepare_redesign, redesign_member, swept
from sea_hinf.sampled_schedule import design_sampled_schedule, fit_sampled_member, verify_sampled
from sea_hinf.schedule import build_output_map

GRID = (300.0, 2400.0, 4500.0)
TARGETS = (700.0, 1800.0, 3130.0, 4000.0)
RATE_HZ = 10_000.0


def measure(repeats: int = 20) -> dict:
    """Return the median redesign time (s) and the worst verified norm against the cone fit."""
    (path,) = [p for p in packaged_spec_paths() if p.stem == "paper-k3000"]
    schedule = design_sampled_schedule(load_spec(path), "stiffness", GRID, RATE_HZ)
    started = time.perf_counter()
    redesigner = prepare_redesign(schedule)
    prepare = time.perf_counter() - started
    times, ratios = [], []
    h, delay = schedule.sample_time, schedule.delay
    for value in TARGETS:
        with threadpool_limits(limits=1, user_api="blas"):  # small matrices: one thread
            for _ in range(repeats):
                started = time.perf_counter()
                C, D, _ = redesign_member(redesigner, value)
                times.append(time.perf_counter() - started)
        spec = swept(schedule, value)
        fast = verify_sampled(spec, schedule.controller(C, D), h, delay)
        q = fit_sampled_member(spec, schedule.observer, schedule.basis, h, delay)
        cone = verify_sampled(spec, schedule.controller(*build_output_map(
            schedule.observer, schedule.basis, q)), h, delay)  # fmt: skip
        ratios.append(fast / cone)
    return {
        "median_s": statistics.median(times),
        "prepare_s": prepare,
        "worst_ratio": float(np.max(ratios)),
        "targets": TARGETS,
        "eight_members": measure_schedule(path),
    }


MEMBERS = 8
"""Issue 30's schedule: 8 members over 300 to 4500 N/m, its goal 8 s of CPU."""


def measure_schedule(path, top: int = 6) -> dict:
    """``seahinf schedule``'s design of :data:`MEMBERS` members (BLAS on one thread, as the
    command runs it) under cProfile: CPU seconds, the shared realization's order, and the top
    entries by own time; the members' class tests at the rate (eigenvalues of each member's
    loop with each of the class's 2625 sampled environments) are the floor issue 30 meets."""
    import cProfile
    import pstats
    from pathlib import Path

    from sea_hinf.pipeline import schedule

    profiler, cpu = cProfile.Profile(), time.process_time()
    with threadpool_limits(limits=1, user_api="blas"):
        profiler.enable()
        result = schedule(load_spec(path), "stiffness", np.linspace(300.0, 4500.0, MEMBERS))
        profiler.disable()
    cpu = time.process_time() - cpu
    rows = sorted(pstats.Stats(profiler).stats.items(), key=lambda item: -item[1][2])[:top]
    return {
        "goal_cpu_seconds": 8.0,
        "cpu_seconds_profiled": cpu,
        "shared_states": int(result.sampled.A.shape[0]),
        "top_own_time": [
            {"function": f"{Path(file).name}:{line}({name})", "calls": calls, "seconds": own}
            for (file, line, name), (_, calls, own, _, _) in rows
        ],
    }


if __name__ == "__main__":
    print(measure())
