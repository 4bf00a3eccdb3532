"""Passivity of the sampled admittance, against the energy of an independent simulation.

The oracle never lifts: it simulates the continuous SEA (its exact transition on a fine
grid, from a 40-digit matrix exponential) under the discrete controller with its delay,
once per unit force on each fine step of a long horizon, and takes the symmetric part of
the map from the force history to the energy put in. Its smallest eigenvalue is a finite
section of the lifted operator's (block Toeplitz, symbol ``He G``): never below the lifted
minimum, and tending to it as the horizon grows. A negative value is a force history that
draws energy from the loop.
"""

from __future__ import annotations

from functools import cache

import mpmath
import numpy as np
import pytest

from sea_hinf.analysis.discretization import assess_sampling
from sea_hinf.analysis.passivity import assess_passivity
from sea_hinf.analysis.sampled_passivity import assess_sampled_passivity, lift_admittance
from sea_hinf.at_rate import build_baseline_controller, synthesize_at
from sea_hinf.baseline import BASELINE_SENSORS
from sea_hinf.lti import Lti
from sea_hinf.pipeline import design
from sea_hinf.plant import build_physical_loop_plant
from sea_hinf.sampled_plant import sample_sea, sampled_loop_matrices
from sea_hinf.spec import Spec
from tests.conftest import paper_design, spec_with

RATE = {"control_rate_hz": 1000, "computation_delay": 1}


def energy_minimum(spec: Spec, controller: Lti, T: float, delay: int, fine: int,
                   periods: int) -> float:  # fmt: skip
    """Smallest eigenvalue of the energy's symmetric part over ``periods`` periods, forces
    constant on ``T / fine``, divided by the step (the unit of ``min Re Y``, (m/s)/N)."""
    plant = build_physical_loop_plant(spec)
    h = T / fine
    growth, Bd = exact_step(plant, h)
    b_force, b_motor = Bd[:, plant.inputs.index("F_ext")], Bd[:, plant.inputs.index("u")]
    Cy = plant.C[[plant.outputs.index(name) for name in controller.inputs]]
    c_q = plant.C[plant.outputs.index("link_position")]
    steps = fine * periods
    x, xk = np.zeros((plant.order, steps)), np.zeros((controller.order, steps))
    waiting = [np.zeros((1, steps))] * delay
    displacement = np.zeros((steps, steps))  # row j: the link's displacement over step j
    for k in range(periods):
        y = Cy @ x
        waiting.append(controller.C @ xk + controller.D @ y)
        xk = controller.A @ xk + controller.B @ y
        applied = waiting.pop(0)[0]
        for i in range(fine):
            j = k * fine + i
            step = growth @ x + np.outer(b_motor, applied)
            step[:, j] += b_force  # column j: a unit force on step j
            displacement[j] = c_q @ step
            x = x + step
    return float(np.linalg.eigvalsh((displacement + displacement.T) / (2 * h))[0])


def exact_step(plant: Lti, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi - I, Gamma)`` of the SEA over ``h``, each entry rounded once from 40 digits
    (``Phi - I`` directly: a difference of positions in double loses ``eps / h``)."""
    n, m = plant.order, plant.B.shape[1]
    with mpmath.workdps(40):
        block = mpmath.zeros(n + m, n + m)
        for i, j in np.ndindex(n, n + m):
            value = plant.A[i, j] if j < n else plant.B[i, j - n]
            block[i, j] = mpmath.mpf(float(value)) * mpmath.mpf(h)
        exponential = mpmath.expm(block)
        for i in range(n):
            exponential[i, i] -= 1
        rounded = np.array([[float(exponential[i, j]) for j in range(n + m)] for i in range(n)])
    return rounded[:, :n], rounded[:, n:]


@cache
def sampled_controller(k_des: int) -> tuple[Spec, Lti]:
    spec = spec_with(k_des, implementation=RATE)
    return spec, synthesize_at(spec, 1000.0)[1].controller


@pytest.mark.parametrize("k_des", [300, 3000, 4500])
def test_the_sampled_designs_draw_energy_as_the_simulation_finds(k_des):
    """The paper's designs made at 1 kHz, one sample late, are not passive: the lifted
    minimum is a lower bound of the simulated energy over 200 periods, within 1 % of it."""
    spec, K = sampled_controller(k_des)
    result = assess_sampled_passivity(spec, K, 1e-3, 1, 8)
    oracle = energy_minimum(spec, K, 1e-3, 1, 8, 200)
    assert result.stable and not result.passive and result.negative_bands
    assert result.min_real <= oracle * (1 - 1e-9) < 0
    assert oracle <= 0.99 * result.min_real
    # the worst force history's dominant frequency: between the continuous design's
    # negative band and the delay's phase lag (the continuous minima sit at 1146 to 1266)
    assert 500 < result.at_frequency < 1500


@pytest.mark.parametrize("k_des", [300, 3000])
def test_the_minimum_converges_as_the_force_is_resolved_finer(k_des):
    """Forces on T/8, T/16, T/32: each class holds the coarser one, so the minimum can only
    fall, and it moves by under 0.2 %; a finer oracle is still bounded by the lifted figure."""
    spec, K = sampled_controller(k_des)
    minima = [assess_sampled_passivity(spec, K, 1e-3, 1, m).min_real for m in (8, 16, 32)]
    assert minima[2] <= minima[1] * (1 - 1e-12) <= minima[0] * (1 - 2e-12)
    assert minima[2] == pytest.approx(minima[0], rel=2e-3)
    assert minima[1] <= energy_minimum(spec, K, 1e-3, 1, 16, 60)


def test_the_lifted_state_map_is_the_sampled_loop():
    """The period-to-period map is the sampled loop's, whatever the sub-intervals."""
    spec, K = sampled_controller(3000)
    A = sampled_loop_matrices(sample_sea(spec, K.inputs, 1e-3, 1), K)[0]
    for m in (1, 4, 16):
        lifted = lift_admittance(spec, K, 1e-3, 1, m)
        assert np.allclose(lifted.A, A, rtol=1e-10, atol=1e-12 * np.abs(A).max())


def test_as_the_rate_grows_the_figure_becomes_the_continuous_one():
    """The continuous k_des 3000 N/m design, Tustin without delay: its sampled minimum
    approaches the continuous min Re Y (-1.50e-4 (m/s)/N at 1230 rad/s): 3 % more negative
    at 50 kHz (the hold's half-sample lag), 1 % at 200 kHz."""
    d = paper_design(3000)
    continuous = assess_passivity(d.evaluation.loop)
    errors = []
    for rate in (50_000.0, 200_000.0):
        fast = d.spec.model_copy(update={"implementation": d.spec.implementation.model_copy(
            update={"control_rate_hz": rate, "computation_delay": 0})})  # fmt: skip
        discrete = assess_sampling(fast, d.synthesis.controller, rate, "tustin", 0).controller
        result = assess_sampled_passivity(fast, discrete.as_lti(), 1.0 / rate, 0, 8)
        assert result.min_real < continuous.min_real < 0
        assert result.at_frequency == pytest.approx(continuous.at_frequency, rel=0.02)
        errors.append(result.min_real / continuous.min_real - 1)
    assert errors[1] < 0.01 < errors[0] < 0.04


def test_a_sampled_spring_on_an_undamped_link_draws_energy_even_at_50_khz():
    """The passivity-based baseline's static gains feed the link position back: a sampled
    spring on a link without damping (Colgate and Schenkel: a sampled spring needs physical
    damping). At 50 kHz without delay it draws -1.31e-11 (m/s)/N, as the simulation finds
    (converging from above as the horizon grows); 0.3 N s/m of link damping makes it
    passive, with or without a sample of delay; at 1 kHz one sample late it draws 1e5 times
    more."""
    undamped = spec_with(300).with_sensors(BASELINE_SENSORS)
    K = build_baseline_controller(undamped)
    fast = assess_sampled_passivity(undamped, K, 2e-5, 0, 8)
    assert fast.stable and not fast.passive
    assert fast.min_real == pytest.approx(-1.312e-11, rel=2e-3)
    horizons = [energy_minimum(undamped, K, 2e-5, 0, 8, n) for n in (100, 200)]
    assert fast.min_real < horizons[1] < horizons[0] < 0
    assert horizons[1] < 0.85 * fast.min_real
    damped = spec_with(300, actuator={"link_damping": 0.3}).with_sensors(BASELINE_SENSORS)
    for delay in (0, 1):
        result = assess_sampled_passivity(damped, K, 2e-5, delay, 8)
        assert result.passive and result.min_real > 0
        oracle = energy_minimum(damped, K, 2e-5, delay, 8, 200)
        assert oracle == pytest.approx(result.min_real, rel=1e-4)
    slow = assess_sampled_passivity(undamped, K, 1e-3, 1, 8)
    assert slow.stable and not slow.passive and slow.min_real < 1e5 * fast.min_real
    assert slow.min_real <= energy_minimum(undamped, K, 1e-3, 1, 8, 200) <= 0.96 * slow.min_real


def random_cases(seed: int, count: int) -> list[tuple[Spec, Lti, float, int]]:
    """Controllers on the baseline's sensors at random gains, rates, delays and link
    dampings, a random first-order filter on the motor velocity: loops unstable alone are
    dropped."""
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < count:
        link = {"link_damping": float(rng.choice([0.0, 0.3, 3.0]))}
        spec = spec_with(int(rng.choice([300, 3000, 4500])), actuator=link)
        spec = spec.with_sensors(BASELINE_SENSORS)
        T = 1.0 / float(rng.choice([1000.0, 2000.0, 5000.0, 20000.0]))
        delay = int(rng.integers(0, 3))
        gains = [-rng.uniform(0, 3000), -rng.uniform(0, 40), rng.uniform(0, 0.8) * 5500]
        pole = rng.uniform(0.0, 0.9)
        K = Lti(np.array([[pole]]), np.array([[0.0, 1.0 - pole, 0.0]]),
                np.array([[gains[1]]]), np.array([[gains[0], 0.0, gains[2]]]),
                tuple(f"y_{s}" for s in BASELINE_SENSORS), ("u",))  # fmt: skip
        if lift_admittance(spec, K, T, delay, 1).is_stable():
            cases.append((spec, K, T, delay))
    return cases


def check_against_oracle(case: tuple) -> bool:
    """The verdict and the minimum against the simulated energy; True when not passive."""
    spec, K, T, delay = case
    result = assess_sampled_passivity(spec, K, T, delay, 8)
    oracle = energy_minimum(spec, K, T, delay, 8, 150)
    rounding = 1e-9 * 1e-3  # (m/s)/N: relative to the admittances' size here
    assert result.min_real <= oracle + rounding  # a finite section never goes lower
    if result.passive:
        assert oracle >= -rounding
    else:  # the simulation draws energy too, most of what the lifted minimum says
        assert oracle < 0.5 * result.min_real < 0
    return not result.passive


def test_verdicts_agree_with_the_energy_on_seeded_random_loops():
    outcomes = [check_against_oracle(case) for seed in (0, 1) for case in random_cases(seed, 4)]
    assert any(outcomes) and not all(outcomes)  # both verdicts occur (2 active, 6 passive)


@pytest.mark.oracle
def test_verdicts_agree_with_the_energy_on_a_large_family():
    outcomes = [check_against_oracle(case) for case in random_cases(100, 40)]
    assert any(outcomes) and not all(outcomes)  # both verdicts occur


def test_passive_is_held_on_the_loop_that_runs():
    """``requirements.passive`` with ``design: sampled`` (it was refused): the k_des 3000 N/m
    sampled design at 1 kHz draws energy, so it misses, and report.json says so for it and
    for the baseline at the same rate (unstable there: no figure)."""
    from sea_hinf.outputs.report import build_report

    spec = spec_with(3000, implementation={**RATE, "design": "sampled"},
                     requirements={"passive": True})  # fmt: skip
    d = design(spec)
    check = {c.name: c for c in d.checks}["passive"]
    assert not check.passed and "the loop that runs, at 1 kHz" in check.detail
    assert d.running.passivity.min_real == pytest.approx(-2.242e-3, rel=1e-3)
    doc = build_report(d, plots=False)["passivity_at_rate"]
    assert not doc["hinf"]["passive"] and doc["hinf"]["sub_samples"] == 16
    assert doc["baseline"]["stable"] is False and doc["baseline"]["min_real"] is None


def test_a_discretized_design_is_held_on_both_loops():
    """The continuous k_des 300 N/m design discretized at 1 kHz: passive is missed on both
    the continuous loop and the one that runs, and the detail names both."""
    spec = spec_with(300, implementation=RATE, requirements={"passive": True})
    check = {c.name: c for c in design(spec).checks}["passive"]
    assert not check.passed
    assert "min Re Y(jw)" in check.detail and "the loop that runs" in check.detail
