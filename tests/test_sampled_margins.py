"""Margins of the sampled loop, against dense unit-circle grids and loops closed by hand."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from sea_hinf.analysis import sampled_margins
from sea_hinf.analysis.margins import estimate_delays
from sea_hinf.analysis.sampled_margins import (
    DelayedLoop,
    assess_sampled_margins,
    find_delay_margin,
    sampled_loop_transfer,
    solve_delay,
)
from sea_hinf.at_rate import build_baseline_controller
from sea_hinf.baseline import BASELINE_SENSORS
from sea_hinf.errors import DesignError
from sea_hinf.loading import spec_from_data
from sea_hinf.pipeline import design
from sea_hinf.sampled_plant import SampledLti
from sea_hinf.spec_fields import SIGNAL_ROWS
from tests.conftest import spec_with
from tests.test_rate_coupling import oracle_radius, random_sampled_designs

SAMPLED = {"control_rate_hz": 1000, "design": "sampled", "computation_delay": 1}


@cache
def sampled_design(k_des: int, requirements: tuple = ()):
    return design(spec_with(k_des, implementation=SAMPLED, requirements=dict(requirements)))


def closed_radius(loop: SampledLti, factor: float) -> float:
    """Spectral radius of ``1 / (1 + factor L)``: the loop closed by hand at a gain."""
    return float(np.max(np.abs(np.linalg.eigvals(loop.A - factor * loop.B @ loop.C))))


@pytest.mark.parametrize("k_des", [300, 3000, 4500])
def test_crossovers_agree_with_a_dense_unit_circle_grid(k_des):
    """Every sign change of |L| - 1 on 200,000 points up to the Nyquist frequency (python-
    control's own state-space evaluation) is a crossover found, and the converse; python-
    control's stability_margins, which goes through a transfer function, misses them on
    these 60-state loops (at k_des 4500 N/m it reports crossovers at 318, 438 and 444 rad/s
    where |L| is 0.70 and 0.65)."""
    d = sampled_design(k_des)
    K, T = d.synthesis.controller, 1e-3
    margins = assess_sampled_margins(d.spec, K, T, 1)
    loop = sampled_loop_transfer(d.spec, K, T, 1).to_control()
    omega = np.linspace(0.05, np.pi / T, 200_001)
    magnitude = np.abs(np.squeeze(loop(np.exp(1j * omega * T))))
    above = magnitude > 1.0
    grid = omega[np.flatnonzero(above[:-1] != above[1:])]
    found = np.array(margins.gain_crossovers)
    assert len(found) == len(grid)
    assert np.allclose(found, grid, rtol=2e-4)
    assert margins.closed_loop_stable


@pytest.mark.parametrize("k_des", [300, 3000, 4500])
def test_the_gain_margin_is_where_the_loop_closed_by_hand_turns_unstable(k_des):
    d = sampled_design(k_des)
    K, T = d.synthesis.controller, 1e-3
    margins = assess_sampled_margins(d.spec, K, T, 1)
    loop = sampled_loop_transfer(d.spec, K, T, 1)
    assert closed_radius(loop, 1.0) < 1.0
    factor = margins.gain_margin
    assert np.isfinite(factor) and factor > 1.0
    assert (
        closed_radius(loop, factor * (1 - 1e-4)) < 1.0 <= closed_radius(loop, factor * (1 + 1e-4))
    )
    # the phase margin sits where |L| = 1, at the angle L has there
    w = margins.phase_margin_frequency
    value = loop.freqresp(np.array([w]))[0, 0, 0]
    assert abs(value) == pytest.approx(1.0, abs=1e-6)
    assert np.remainder(np.angle(value, deg=True), 360) - 180 == pytest.approx(
        margins.phase_margin, abs=1e-6
    )


def test_a_margin_requirement_is_held_on_the_loop_that_runs():
    """With design: sampled the margin requirements are checked at the rate (they were
    refused): the k_des 3000 N/m sampled design has 26.4 degrees at 1 kHz, so 45 is missed."""
    d = sampled_design(3000, (("min_phase_margin", 45.0), ("min_delay_margin", 1e-3)))
    checks = {c.name: c for c in d.checks}
    phase, delay = checks["min_phase_margin"], checks["min_delay_margin"]
    assert not phase.passed and phase.measured == pytest.approx(26.42, abs=0.05)
    assert delay.passed and delay.measured == pytest.approx(1.34e-3, rel=1e-2)
    assert "the loop that runs, at 1 kHz" in phase.detail
    assert d.running.margins.delay_margin == pytest.approx(delay.measured)


def check_margins_against_oracle(case: tuple) -> bool:
    """Each margin against the loop closed by hand at it, just inside and just outside: the
    gain factors, the phase as a complex gain of unit modulus, the delay as a longer
    computation delay, a fraction of a sample included (the hold switching inside the
    period, not a phase of exp(-j w tau): within 0.05 % of it on the sampled designs of
    this family, 37 % low on one baseline loop), and stable at shorter delays. True when
    the loop is stable."""
    spec, K, T, delay = case
    margins = assess_sampled_margins(spec, K, T, delay)
    rows = np.array([SIGNAL_ROWS[name.removeprefix("y_")] for name in K.inputs])

    def radius(gain: complex = 1.0, extra: float = 0.0) -> float:
        return oracle_radius(spec, K, T, 0.0, 0.0, 0.0, rows, delay=delay + extra, gain=gain)

    assert margins.closed_loop_stable == (radius() < 1.0)
    if not margins.closed_loop_stable:
        return False
    inside, outside = 1 - 1e-4, 1 + 1e-4
    if np.isfinite(margins.gain_margin):
        gm = margins.gain_margin
        assert radius(gm * inside) < 1.0 <= radius(gm * outside)
    if margins.lower_gain_margin > 0:
        low = margins.lower_gain_margin
        assert radius(low * outside) < 1.0 <= radius(low * inside)
    if np.isfinite(margins.phase_margin):
        turn = np.radians(margins.phase_margin)
        assert radius(np.exp(-1j * turn * inside)) < 1.0 <= radius(np.exp(-1j * turn * outside))
    if np.isfinite(margins.delay_margin):
        samples = margins.delay_margin / T
        assert radius(extra=samples * (1 - 1e-6)) < 1.0 <= radius(extra=samples * (1 + 1e-6))
        assert max(radius(extra=samples * f) for f in (0.2, 0.4, 0.6, 0.8)) < 1.0
    return True


def with_baselines(cases: tuple) -> list[tuple]:
    """Each sampled design and the baseline's static gains at its rate and delay (on the
    baseline's sensors): loops stable and unstable alone."""
    baselines = [(spec.with_sensors(BASELINE_SENSORS), build_baseline_controller(spec), T, delay)
                 for spec, _, T, delay in cases]  # fmt: skip
    return [*cases, *baselines]


@pytest.mark.parametrize("k_des", [300, 3000, 4500])
def test_margins_of_the_paper_designs_agree_with_loops_closed_by_hand(k_des):
    d = sampled_design(k_des)
    check_margins_against_oracle((d.spec, d.synthesis.controller, 1e-3, 1))


def test_margins_agree_with_loops_closed_by_hand_on_seeded_random_designs():
    """Issue 29: the margins at the rate of sampled designs at random targets, rates and
    delays, and of the baseline's gains there, each where the loop closed by hand turns
    unstable."""
    outcomes = [
        check_margins_against_oracle(c) for c in with_baselines(random_sampled_designs(0, 6))
    ]
    assert any(outcomes) and not all(outcomes)  # loops stable and unstable alone


@pytest.mark.oracle
def test_margins_agree_with_loops_closed_by_hand_on_a_large_family():
    outcomes = [check_margins_against_oracle(c)
                for c in with_baselines(random_sampled_designs(100, 24))]  # fmt: skip
    assert any(outcomes) and not all(outcomes)


FLAT_BAND = {
    "name": "flat-band",
    "actuator": {"spring_stiffness": 1525.03, "link_damping": 0.0, "motor_damping": 32.979,
                 "link_mass": 1.73757, "motor_mass": 0.122403, "max_force": 10.8118},
    "target": {"mass": 2.87741, "damping": 28.2057, "stiffness": 806.084},
    "weights": {"sense": ["motor_position"]},
    "implementation": {"control_rate_hz": 500.0, "computation_delay": 1, "design": "sampled"},
}  # fmt: skip
"""Found by random specs: one sensor at 500 Hz, a design whose loop stays near -1 from 130 to
600 rad/s (|1 + L| about 0.002), so every delay has a near-solution and Newton wandered from
the phase estimates of the crossovers; the design failed, "could not be solved"."""


def test_a_loop_near_minus_one_over_a_band_gets_its_delay_margin():
    d = design(spec_from_data(FLAT_BAND), analyze=False)
    margins = d.running.margins
    assert check_margins_against_oracle((d.spec, d.synthesis.controller, 1 / 500, 1))
    assert 0 < margins.delay_margin < 1e-4  # a fraction of a sample: the loop is fragile
    assert margins.phase_margin < 1.0


def paper_loop() -> tuple[DelayedLoop, np.ndarray, np.ndarray]:
    """The paper k3000 sampled design's delayed loop, its gain crossovers (found here on a
    dense grid) and their phase estimates."""
    d = sampled_design(3000)
    K, spec = d.synthesis.controller, d.spec
    loop = sampled_loop_transfer(spec, K, 1e-3, 1)
    crossovers = find_gain_crossovers(loop)
    guesses = estimate_delays(loop.freqresp(crossovers)[:, 0, 0], crossovers)
    return DelayedLoop(spec, K, 1e-3, 1), crossovers, guesses


def find_gain_crossovers(loop: SampledLti) -> np.ndarray:
    """|L| = 1 on a dense grid of the unit circle, by linear interpolation of log |L|."""
    w = np.geomspace(1e-1, np.pi / loop.sample_time * (1 - 1e-9), 200_000)
    g = np.log(np.abs(loop.freqresp(w)[:, 0, 0]))
    i = np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:]))
    return w[i] - g[i] * (w[i + 1] - w[i]) / (g[i + 1] - g[i])


def test_the_delay_scan_finds_the_margin_newton_misses(monkeypatch):
    """With every Newton branch dropped, or one dropped and another solved far beyond the
    first instability, the scan of the spectral radius finds the margin Newton's method
    does."""
    margin = sampled_design(3000).running.margins.delay_margin
    loop, crossovers, guesses = paper_loop()
    first = crossovers[0]
    for lost in (lambda loop, w, g: None,
                 lambda loop, w, g: None if w == first else (3 * margin, w)):  # fmt: skip
        monkeypatch.setattr(sampled_margins, "solve_delay", lost)
        extra, frequency = find_delay_margin(loop, crossovers, guesses)
        assert extra == pytest.approx(margin, rel=1e-6)
        samples = extra / 1e-3
        assert loop.radius(samples * (1 - 1e-6)) < 1.0 <= loop.radius(samples * (1 + 1e-6))
        assert 0 < frequency < np.pi / 1e-3


def test_a_delay_margin_nothing_finds_fails_the_design(monkeypatch):
    """No branch solved and no instability within the scan's reach: the margin is unknown,
    and the design fails with the reason (not with a figure)."""
    loop, crossovers, guesses = paper_loop()
    monkeypatch.setattr(sampled_margins, "solve_delay", lambda loop, w, g: None)
    monkeypatch.setattr(sampled_margins, "DELAY_SCAN_REACH", 1e-3)
    with pytest.raises(DesignError, match="could not be solved: Newton's method converged from"):
        find_delay_margin(loop, crossovers, guesses)


def test_newton_from_a_start_it_cannot_leave_drops_the_branch():
    """A negative delay: the residual is flat in it, the Jacobian singular: no branch (None),
    not numpy's LinAlgError."""
    spec = spec_with(300)
    K = build_baseline_controller(spec)
    loop = DelayedLoop(spec.with_sensors(BASELINE_SENSORS), K, 1e-3, 1)
    assert solve_delay(loop, 476.6, -2e-4) is None


def test_the_delayed_loop_at_whole_delays_is_the_loop_with_that_computation_delay():
    """The fractional-delay closed loop at 0, 1 and 2 extra samples has the eigenvalues of
    the loop built with that integer delay (sampled_loop_transfer, closed by hand)."""
    d = sampled_design(3000)
    K, spec = d.synthesis.controller, d.spec
    loop = DelayedLoop(spec, K, 1e-3, 1)
    for extra in (0, 1, 2):
        whole = sampled_loop_transfer(spec, K, 1e-3, 1 + extra)
        expected = np.sort_complex(np.linalg.eigvals(whole.A - whole.B @ whole.C))
        got = np.sort_complex(np.linalg.eigvals(loop.closed_loop(float(extra))))
        big = lambda e: e[np.abs(e) > 1e-6]  # noqa: E731  (the delay line's zeros differ in count)
        np.testing.assert_allclose(big(got), big(expected), atol=1e-9)
