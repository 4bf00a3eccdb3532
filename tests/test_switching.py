"""The sampled schedule: designed for the sampled loop, a discrete cascade under any switching.

The family is designed at 10 kHz with the spec's one-sample computation delay (the paper's
actuator, 300 / 2400 / 4500 N/m). Every member's sampled loop must match its own sampled
optimum (SB10DD at the same rate and delay) within the stated cost, have the eigenvalues of
the fixed cascade, and stay bounded when switched at random every sample, interpolated
along a ramp or along a random parameter trajectory.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from sea_hinf.analysis.rate_coupling import assess_rate_coupling
from sea_hinf.analysis.safety import environment_class
from sea_hinf.analysis.sweep import swept_spec
from sea_hinf.at_rate import assess_member_couplings
from sea_hinf.sampled_plant import build_sampled_plant, sample_sea, sampled_loop_matrices
from sea_hinf.sampled_schedule import (
    SampledSchedule,
    design_sampled_schedule,
    interpolate_output_map,
    sampled_norm,
    verify_sampled,
)
from sea_hinf.switching import (
    interpolated_controllers,
    member_controllers,
    nearest_members,
    ramp_trajectory,
    simulate_sampled,
)
from sea_hinf.synthesis import hinf_norm
from sea_hinf.synthesis.discrete import synthesize_discrete
from tests.conftest import paper_spec
from tests.test_rate_coupling import oracle_radius

RATE_HZ = 10_000.0
STEPS = 3000  # 0.3 s at 10 kHz
SAMPLED = (300.0, 2400.0, 4500.0)
MAX_SAMPLED_COST_RATIO = 1.02
"""The stated cost of the sampled common realization: each member's verified discrete norm
within 2 % of its own sampled optimum (measured 0.993 to 0.994 at 10 kHz, 0.997 to 0.999 at
1 kHz; below 1 because the optimum is designed 1 % above its gamma)."""
MAX_INTERPOLATED_COST_RATIO = 2.0
"""The stated cost of an interpolated off-grid value, midway in compliance between
neighbours 1.9 times apart (2400 and 4500 N/m): measured 1.88 at 3130 N/m. It falls with the
neighbours' spacing (1.02 at 4200 between 3900 and 4500) but less at low stiffness (1.29
between 300 and 345): interpolation is for stability, redesign a member for matching."""


@cache
def sampled_of(values: tuple[float, ...], rate_hz: float = RATE_HZ) -> SampledSchedule:
    return design_sampled_schedule(paper_spec(3000), "stiffness", values, rate_hz)


NILPOTENT = 1e-4
"""Eigenvalues of a sampled loop below this modulus count as the nilpotent ones at 0."""


def sea_of(schedule: SampledSchedule):
    return sample_sea(schedule.spec, schedule.observer.measurements, schedule.sample_time,
                      schedule.delay)  # fmt: skip


def alone_peak(schedule: SampledSchedule) -> float:
    """The largest loop state of any member left in force alone over the run."""
    sea = sea_of(schedule)
    return max(
        np.max(simulate_sampled(sea, member_controllers(schedule, [i] * STEPS), 1.0).state_norm)
        for i in range(len(schedule.members))
    )


def check_sampled_members(schedule: SampledSchedule) -> None:
    for member in schedule.members:
        assert member.norm <= MAX_SAMPLED_COST_RATIO * member.optimum, member.value


def check_sampled_cascade(schedule: SampledSchedule) -> None:
    sea = sea_of(schedule)
    spectra = [
        np.sort_complex(np.linalg.eigvals(sampled_loop_matrices(sea, K)[0]))
        for K in member_controllers(schedule, range(len(schedule.members)))
    ]
    assert all(np.max(np.abs(s)) < 1.0 for s in spectra)
    count, rest = split_nilpotent(spectra[0])
    for s in spectra[1:]:
        assert split_nilpotent(s)[0] == count
        assert np.allclose(split_nilpotent(s)[1], rest, rtol=1e-6, atol=1e-6)


def split_nilpotent(spectrum: np.ndarray) -> tuple[int, np.ndarray]:
    """The count of eigenvalues at 0 and the others. Those at 0 (the delay and the FIR
    parts) form nilpotent blocks: rounding of eps splits a block of size m by eps^(1/m),
    up to 2e-6 at 1 kHz, so they are compared by count."""
    zero = np.abs(spectrum) < NILPOTENT
    return int(np.sum(zero)), spectrum[~zero]


def check_sampled_random_switching(schedule: SampledSchedule) -> None:
    indices = np.random.default_rng(0).integers(0, len(schedule.members), STEPS)
    run = simulate_sampled(sea_of(schedule), member_controllers(schedule, indices), 1.0)
    assert np.max(np.abs(run.force)) <= schedule.spec.sea.max_force
    assert np.max(run.state_norm) <= 1.5 * alone_peak(schedule)


def test_sampled_members_match_their_own_sampled_optimum_within_the_stated_cost():
    check_sampled_members(sampled_of(SAMPLED))


def test_sampled_loop_is_the_same_fixed_cascade_for_every_member():
    check_sampled_cascade(sampled_of(SAMPLED))


def test_sampled_random_switching_every_sample_stays_bounded():
    check_sampled_random_switching(sampled_of(SAMPLED))


def test_interpolated_ramp_and_random_trajectory_stay_bounded():
    schedule = sampled_of(SAMPLED)
    sea, peak = sea_of(schedule), alone_peak(schedule)
    ramp = ramp_trajectory(SAMPLED, np.arange(STEPS) * schedule.sample_time)
    wander = np.random.default_rng(2).uniform(SAMPLED[0], SAMPLED[-1], STEPS)
    for trajectory in (ramp, wander):
        run = simulate_sampled(sea, interpolated_controllers(schedule, trajectory), 1.0)
        assert np.max(np.abs(run.force)) <= schedule.spec.sea.max_force
        assert np.max(run.state_norm) <= 1.5 * peak
        if trajectory is ramp:  # the stiffest target reached and held
            assert run.link_position[-1] == pytest.approx(1.0 / SAMPLED[-1], rel=0.05)


OFF_GRID = 1.0 / (0.5 / SAMPLED[1] + 0.5 / SAMPLED[2])
"""An off-grid stiffness, midway in compliance between the two stiffest members (3130 N/m)."""


@cache
def own_sampled_optimum(value: float) -> float:
    """The verified norm of the value's own SB10DD design at the schedule's rate and delay."""
    schedule = sampled_of(SAMPLED)
    spec = swept_spec(schedule.spec, (("stiffness", value),))
    plant = build_sampled_plant(spec, RATE_HZ, schedule.delay)
    return synthesize_discrete(plant, schedule.sample_time, spec.synthesis, schedule.delay).norm


def test_interpolated_value_matches_within_the_stated_cost():
    schedule = sampled_of(SAMPLED)
    spec = swept_spec(schedule.spec, (("stiffness", OFF_GRID),))
    K = schedule.controller(*interpolate_output_map(schedule, OFF_GRID))
    norm = verify_sampled(spec, K, schedule.sample_time, schedule.delay)
    assert norm <= MAX_INTERPOLATED_COST_RATIO * own_sampled_optimum(OFF_GRID)


def test_sampled_norm_agrees_with_ab13dd_in_discrete_time():
    """The Cayley route against AB13DD with DICO = 'D' on a member's own SB10DD loop."""
    schedule = sampled_of(SAMPLED)
    spec = swept_spec(schedule.spec, (("stiffness", SAMPLED[0]),))
    loop = build_sampled_plant(spec, RATE_HZ, schedule.delay).close(schedule.optima[0])
    assert sampled_norm(loop) == pytest.approx(hinf_norm(loop, schedule.sample_time), rel=1e-8)


def test_interpolation_at_grid_values_is_the_member():
    schedule = sampled_of(SAMPLED)
    for member in schedule.members:
        C, D = interpolate_output_map(schedule, member.value)
        assert np.array_equal(C, member.C) and np.array_equal(D, member.D)


def test_independent_sampled_designs_switched_are_measured():
    """Not a guarantee but the measurement that motivates the common realization: the
    independent SB10DD designs switched at random every sample (state carried over) diverge
    (state 1e47 after 0.3 s with this seed), and through the ramp the force peaks far above
    the actuator's limit."""
    schedule = sampled_of(SAMPLED)
    sea = sea_of(schedule)
    indices = np.random.default_rng(0).integers(0, len(SAMPLED), STEPS)
    run = simulate_sampled(sea, [schedule.optima[i] for i in indices], 1.0)
    assert np.max(run.state_norm) > 1e6 * alone_peak(schedule)
    ramp = ramp_trajectory(SAMPLED, np.arange(STEPS) * schedule.sample_time)
    nearest = nearest_members(SAMPLED, ramp)
    run = simulate_sampled(sea, [schedule.optima[i] for i in nearest], 1.0)
    assert np.max(np.abs(run.force)) > 10 * schedule.spec.sea.max_force


@pytest.mark.oracle
def test_full_sampled_family_at_10_khz_and_1_khz():
    for rate in (RATE_HZ, 1000.0):
        schedule = sampled_of(tuple(np.linspace(300.0, 4500.0, 8)), rate)
        check_sampled_members(schedule)
        check_sampled_cascade(schedule)
        check_sampled_random_switching(schedule)


def test_a_long_interpolated_run_keeps_its_memory_bounded():
    """Issue 28: the ramp's simulation kept every sample's closed loop (an n x n matrix
    each): 0.56 GB per simulated second at 10 kHz. Now one loop in force is kept."""
    import tracemalloc

    schedule = sampled_of(SAMPLED)
    steps = 5000  # 0.5 s at 10 kHz, a new value every sample
    trajectory = np.linspace(SAMPLED[0], SAMPLED[-1], steps)
    controllers = interpolated_controllers(schedule, trajectory)
    tracemalloc.start()
    simulate_sampled(sea_of(schedule), controllers, 1.0)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 20e6  # was about 280 MB (5000 loops of 75 x 75 doubles, and their copies)


def test_member_couplings_agree_with_loops_closed_by_hand():
    """Issue 29: each member of schedule.h at its grid value against the class at the rate;
    the worst environment named is unstable in a loop sampled and closed by hand, with the
    same spectral radius, and just below its line's stiffest wall the loop is stable."""
    schedule = sampled_of(SAMPLED)
    couplings = assess_member_couplings(schedule.spec, schedule)
    assert len(couplings) == len(schedule.members)
    T = schedule.sample_time
    for member, coupling in zip(schedule.members, couplings, strict=True):
        controller = schedule.controller(member.C, member.D)
        worst = coupling.worst
        radius = oracle_radius(schedule.spec, controller, T, worst.mass, worst.damping,
                               worst.stiffness)  # fmt: skip
        assert radius == pytest.approx(coupling.radius, rel=1e-9)
        assert coupling.stable == (radius < 1.0)
        assert coupling.walls == ()  # schedule.md shows none: not refined
        environment = environment_class(schedule.spec.environment)
        full = assess_rate_coupling(schedule.spec, controller, T, schedule.delay, environment)
        assert (full.stable, full.unstable, full.worst) == (
            coupling.stable, coupling.unstable, coupling.worst)  # fmt: skip
        mass, damping, wall = full.walls[0]
        if np.isfinite(wall) and wall > 0:
            assert oracle_radius(schedule.spec, controller, T, mass, damping, 0.99 * wall) < 1.0
