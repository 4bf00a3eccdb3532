"""Synthesis speed and optimality: seahinf against python-control's and Octave's hinfsyn.

For each paper case and sensor-noise level, every solver gets the SAME generalized plant
(``build_generalized_plant``, with ``ncon = 1`` and ``nmeas`` the spec's measurements).
Every controller, whoever designed it, is judged the same way: the loop is closed with
``lower_lft`` on the unscaled plant, its stability checked, and its H-infinity norm
computed twice, by seahinf's ``hinf_norm`` (AB13DD without scaling) and independently by
``control.linfnorm`` (AB13DD with scaling, tolerance 1e-10). The larger of the two is the
verified norm used in the comparisons; a disagreement between them is reported.

seahinf's lower bracket ``gamma_lower`` is the largest gamma it could not achieve, so
``norm / gamma_lower`` says how far a norm is above the optimum. It is a proof only when
SB10FD refused that gamma; when SB10FD succeeded and the verified norm exceeded gamma by a
hair (recorded as ``lower_bound_verdict``), the optimum is at most that norm instead. The
best known norm is the smallest verified norm of any stable loop seen, by any solver.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from peers import run_hinfsyn, run_octave

from sea_hinf.errors import DesignError
from sea_hinf.loading import load_spec, packaged_spec_paths, spec_from_data
from sea_hinf.lti import Lti
from sea_hinf.plant import GeneralizedPlant, build_generalized_plant
from sea_hinf.reproducible import single_threaded_blas
from sea_hinf.spec import Spec
from sea_hinf.synthesis import SynthesisResult, balance_states, hinf_norm, synthesize

NOISE_LEVELS = (1e-8, 1e-7, 1e-6, 1e-5)
"""Sensor-noise regularization levels, m (docs/design-note.md, section "Regularization")."""
AGREEMENT = 1e-3
"""Relative difference above which the two norm computations are reported as disagreeing."""


def paper_specs() -> list[Spec]:
    """The paper's three cases, as shipped in the package."""
    return [load_spec(p) for p in packaged_spec_paths() if p.stem.startswith("paper-k")]


def with_noise(spec: Spec, noise: float) -> Spec:
    """Return ``spec`` with ``synthesis.sensor_noise`` set to ``noise`` (validated)."""
    data = spec.model_dump()
    data["synthesis"] = {**data["synthesis"], "sensor_noise": noise}
    return spec_from_data(data)


@single_threaded_blas
def time_seahinf(spec: Spec, repeats: int) -> tuple[list[float], SynthesisResult, GeneralizedPlant]:
    """Time ``build_generalized_plant`` + ``synthesize`` ``repeats`` times, in process.

    With BLAS on one thread, as ``seahinf`` and ``design`` run it: on OpenBLAS's default
    pool the threads only spin on these small matrices. With the other core busy, paper
    k300 at 1e-7 m took 98 to 159 ms on the default pool, 35 to 37 ms on one thread.
    """
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        plant = build_generalized_plant(spec)
        result = synthesize(plant, spec.synthesis)
        times.append(time.perf_counter() - started)
    return times, result, plant


def verify(plant: GeneralizedPlant, controller: Lti) -> dict:
    """Close the loop on the unscaled plant; report stability, both norms, fastest pole."""
    import control

    loop = plant.close(controller)
    poles = np.linalg.eigvals(controller.A) if controller.order else np.array([0.0])
    fastest = float(np.max(np.abs(poles)))
    if not loop.is_stable():
        return {"stable": False, "fastest_controller_pole": fastest}
    ab13dd = hinf_norm(loop)
    try:
        linf = float(control.linfnorm(loop.to_control())[0])
    except Exception as exc:  # AB13DD with scaling can fail to converge: say so
        linf, note = None, f"linfnorm failed: {type(exc).__name__}"
    else:
        note = None
    norms = [n for n in (ab13dd, linf) if n is not None]
    agree = linf is not None and abs(ab13dd - linf) <= AGREEMENT * max(norms)
    return {
        "stable": True,
        "norm_ab13dd": ab13dd,
        "norm_linfnorm": linf,
        "norms_agree": agree,
        "norm": max(norms),
        "fastest_controller_pole": fastest,
        **({"note": note} if note else {}),
    }


def run_peer(solver: str, plant: GeneralizedPlant, coordinates: str, limit: float) -> dict:
    """Run a peer solver on the plant in the given coordinates and verify its controller."""
    system = plant.system
    if coordinates == "balanced":
        system = system.similar(np.diag(balance_states(system)))
    runner = run_hinfsyn if solver == "python-control" else run_octave
    reply = runner(system, plant.n_measurements, limit)
    entry = {"solver": solver, "coordinates": coordinates, **reply}
    if reply["status"] != "ok":
        return entry
    K = reply.pop("K")
    entry.pop("K")
    matrices = (np.array(K[key], dtype=float, ndmin=2) for key in "ABCD")
    controller = Lti(*matrices, plant.measurements, plant.control)
    entry.update(verify(plant, controller))
    return entry


def bench_case(spec: Spec, noise: float, repeats: int, limit: float, octave: bool) -> dict:
    """Benchmark one paper case at one noise level: seahinf and every peer available."""
    spec = with_noise(spec, noise)
    head = {"case": spec.name, "k_des": spec.target.static_stiffness(), "sensor_noise": noise}
    try:
        times, result, plant = time_seahinf(spec, repeats)
    except DesignError as exc:  # recorded as this case's outcome; peers still run
        plant = build_generalized_plant(spec)
        peers = _peers(plant, limit, octave)
        for peer in peers:
            peer.update({"norm_over_seahinf": None, "norm_over_lower_bound": None})
        return {**head, "seahinf": {"status": "failed", "message": str(exc)}, "peers": peers}
    mine = verify(plant, result.controller)
    lower_attempt = next((a for a in result.attempts if a.gamma == result.gamma_lower), None)
    upper_norm = result.gamma_upper  # the least verified norm the search found
    stable_attempts = [a.norm for a in result.attempts if a.norm is not None]
    peers = _peers(plant, limit, octave)
    # Every stable loop seen is an achieved norm, also those just above their gamma.
    verified = [mine["norm"], *stable_attempts] + [p["norm"] for p in peers if p.get("stable")]
    best = min(verified)
    lower = result.gamma_lower or None  # 0: gamma_min itself was achieved, no bound
    for peer in peers:
        if peer.get("stable"):
            peer["norm_over_seahinf"] = peer["norm"] / mine["norm"]
            peer["norm_over_lower_bound"] = peer["norm"] / lower if lower else None
    return {
        **head,
        "seahinf": {
            "status": "ok",
            "seconds_median": statistics.median(times),
            "seconds_min": min(times),
            "runs": len(times),
            "sb10fd_calls": len(result.attempts),
            "gamma_lower": result.gamma_lower,
            "gamma_upper": result.gamma_upper,
            "gamma_design": result.gamma_design,
            "lower_bound_verdict": lower_attempt.verdict if lower_attempt else "gamma_min",
            **mine,
            "best_bisection_norm": upper_norm,
            "norm_over_lower_bound": mine["norm"] / lower if lower else None,
            "norm_over_best_known": mine["norm"] / best,
        },
        "best_known_norm": best,
        "peers": peers,
    }


def _peers(plant: GeneralizedPlant, limit: float, octave: bool) -> list[dict]:
    peers = [
        run_peer("python-control", plant, coordinates, limit)
        for coordinates in ("balanced", "unbalanced")
    ]
    if octave:
        peers.append(run_peer("octave", plant, "balanced", limit))
    return peers


def goals(cases: list[dict]) -> dict:
    """Check the benchmark's goals over all cases; each entry is (met, detail)."""
    failed = [f"{c['case']} eps {c['sensor_noise']:g}" for c in cases if "norm" not in c["seahinf"]]
    cases = [c for c in cases if "norm" in c["seahinf"]]
    mine = [c["seahinf"] for c in cases]
    not_worse = [
        c["case"] + f" eps {c['sensor_noise']:g}"
        for c in cases
        for p in c["peers"]
        if p.get("stable") and p["norm"] < c["seahinf"]["norm"] * (1 - AGREEMENT)
    ]
    best_not_worse = [
        c["case"] + f" eps {c['sensor_noise']:g}"
        for c in cases
        for p in c["peers"]
        if p.get("stable") and p["norm"] < c["seahinf"]["best_bisection_norm"] * (1 - AGREEMENT)
    ]
    worst_ratio = max(m["norm_over_best_known"] for m in mine)
    worst_best = max(c["seahinf"]["best_bisection_norm"] / c["best_known_norm"] for c in cases)
    slowest = max(m["seconds_median"] for m in mine)
    slowest_min = max(m["seconds_min"] for m in mine)
    return {
        "seahinf_designs_every_case": {
            "met": not failed,
            "detail": "design failed: " + ", ".join(failed) if failed else "",
        },
        "norm_no_worse_than_python_control": {
            "met": not not_worse,
            "detail": "a peer did better on: " + ", ".join(not_worse) if not_worse else "",
        },
        "best_bisection_controller_no_worse_than_python_control": {
            "met": not best_not_worse,
            "detail": "the controller at seahinf's gamma_upper, before the back-off"
            + ("; a peer did better on: " + ", ".join(best_not_worse) if best_not_worse else ""),
        },
        "within_1_percent_of_best_known": {
            "met": worst_ratio <= 1.01,
            "detail": f"worst final norm / best known = {worst_ratio:.5f}; "
            f"worst gamma_upper controller's norm / best known = {worst_best:.5f}",
        },
        "each_synthesis_under_1_s": {
            "met": slowest < 1.0,
            "detail": f"slowest median {slowest:.3f} s",
        },
        "each_synthesis_under_50_ms": {
            "met": slowest < 0.05,
            "detail": f"slowest median {slowest * 1e3:.1f} ms, slowest minimum "
            f"{slowest_min * 1e3:.1f} ms",
        },
    }


def main(repeats: int = 9, limit: float = 30.0, octave: bool = True) -> dict:
    """Run every case at every noise level; return the results."""
    cases = [
        bench_case(spec, noise, repeats, limit, octave)
        for spec in paper_specs()
        for noise in NOISE_LEVELS
    ]
    return {"cases": cases, "goals": goals(cases), "time_limit_seconds": limit}
