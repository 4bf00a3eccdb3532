"""Time the passive design (issue 17) on the paper's three cases, as the wiring calls it.

``design_passive(spec, mode, objective)`` with its defaults and BLAS on one thread (as
``synth`` runs it: the rounds, hence the design, depend on the last bits), per case, mode
and objective: wall and CPU seconds (the machine is shared, so CPU time is the steadier
figure), seconds in the cone solver, rounds, and the figures of the kept design. A case the
defaults cannot design is recorded with its error, not dropped.
"""

from __future__ import annotations

import time
from pathlib import Path

from sea_hinf.errors import DesignError
from sea_hinf.loading import load_spec, packaged_spec_paths
from sea_hinf.passive_design import MODES, OBJECTIVES, design_passive
from sea_hinf.reproducible import single_threaded_blas

CASES = ("paper-k300", "paper-k3000", "paper-k4500")
GOAL_SECONDS = 2.0
"""The issue's aim per case."""


@single_threaded_blas
def measure(cases: tuple[str, ...] = CASES) -> dict:
    """Return ``{case: {"mode/objective": figures}}`` for the passive design of each case."""
    paths = {p.stem: p for p in packaged_spec_paths()}
    results: dict = {"goal_seconds": GOAL_SECONDS}
    for case in cases:
        spec = load_spec(paths[case])
        rows = {}
        for mode in MODES:
            for objective in OBJECTIVES:
                wall, cpu = time.perf_counter(), time.process_time()
                try:
                    design = design_passive(spec, mode=mode, objective=objective)
                except DesignError as error:
                    row = {"error": str(error)}
                else:
                    metrics = design.evaluation.metrics
                    row = {
                        "verified": design.verified,
                        "weighted_norm": design.weighted_norm,
                        "step_error": metrics.max_tracking_error,
                        "rounds": design.rounds,
                        "solver_seconds": design.solver_time,
                    }
                row["wall_seconds"] = time.perf_counter() - wall
                row["cpu_seconds"] = time.process_time() - cpu
                rows[f"{mode}/{objective}"] = row
        results[case] = rows
    results["profile"] = profile(paths["paper-k3000"])
    results["sampled_environment"] = measure_sampled({c: paths[c] for c in cases})
    return results


SAMPLED = {"control_rate_hz": 1000.0, "design": "sampled", "computation_delay": 1}
SAMPLED_GOAL_SECONDS = 5.0
"""Issue 29's aim for a sampled ``passive: environment`` design, CPU."""


def measure_sampled(paths: dict) -> dict:
    """``design: sampled`` with ``passive: environment`` at 1 kHz, one sample late, per case
    (the default class: each fails, with its certified figures searched) and paper k_des
    300 N/m against contacts of 1 N s/m or more (it meets the class, not the default margin
    floors; delivered with them waived): CPU seconds in process and the outcome."""
    from sea_hinf.pipeline import design

    runs = [(case, path, None, {}) for case, path in paths.items()]
    damped = ("paper-k300, contact damping >= 1 N s/m", paths["paper-k300"], [1.0, 100.0])
    runs += [(*damped, {}), (damped[0] + ", margin floors waived", *damped[1:],
                             {"min_gain_margin": 0.0, "min_phase_margin": 0.0})]  # fmt: skip
    rows: dict = {"goal_seconds": SAMPLED_GOAL_SECONDS}
    for name, path, damping, waived in runs:
        data = load_spec(path).model_dump()
        data["synthesis"]["passive"] = "environment"
        data["implementation"].update(SAMPLED)
        data["requirements"].update(waived)
        if damping:
            data["environment"]["damping"] = damping
        spec = type(load_spec(path)).model_validate(data)
        cpu = time.process_time()
        try:
            result = design(spec)
        except DesignError as error:
            outcome = {"delivered": False, "reason": error.message}
        else:  # designed: delivered (exit 0) only when every requirement holds
            missed = [c.name for c in result.checks if not c.passed]
            outcome = {"delivered": not missed, "missed_requirements": missed,
                       "stable_in_class": result.running.coupling.stable,
                       "step_error": result.evaluation.metrics.max_tracking_error}  # fmt: skip
        rows[name] = {**outcome, "cpu_seconds": time.process_time() - cpu}
    return rows


def profile(path, top: int = 10) -> dict:
    """Where a passive design's CPU time goes: cProfile's top entries by own time (issue 30:
    the profile first, kept in the bench output so that the next person sees it)."""
    import cProfile
    import pstats

    spec = load_spec(path)
    profiler = cProfile.Profile()
    cpu = time.process_time()
    profiler.enable()
    design = design_passive(spec, mode="passive", objective="weighted")
    profiler.disable()
    cpu = time.process_time() - cpu
    stats = pstats.Stats(profiler).stats
    rows = sorted(stats.items(), key=lambda item: -item[1][2])[:top]
    return {
        "case": f"{path.stem} passive/weighted",
        "cpu_seconds": cpu,
        "rounds": design.rounds,
        "solver_seconds": design.solver_time,
        "top_own_time": [
            {"function": f"{Path(file).name}:{line}({name})", "calls": calls, "seconds": own}
            for (file, line, name), (_, calls, own, _, _) in rows
        ],
    }


if __name__ == "__main__":
    import json

    print(json.dumps(measure(), indent=2))
