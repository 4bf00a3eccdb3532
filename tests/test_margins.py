"""Margins of the loop broken at the motor force, against closed forms, python-control and the
closed loop itself (gain scaled across each margin, a Pade delay across the delay margin)."""

from __future__ import annotations

from pathlib import Path

import control
import numpy as np
import pytest

from sea_hinf.analysis.margins import assess_margins, loop_transfer
from sea_hinf.baseline import BASELINE_SENSORS
from sea_hinf.lti import Lti, lower_lft, tf_to_lti
from sea_hinf.pipeline import design_baseline
from sea_hinf.plant import build_physical_loop_plant
from tests.conftest import PAPER_STIFFNESS, paper_design, paper_spec


def siso_plant(num: list[float], den: list[float]) -> Lti:
    p = tf_to_lti(np.asarray(num, float), np.asarray(den, float))
    return Lti(p.A, p.B, p.C, p.D, ("u",), ("y_x",))


def static_gain(gain: float) -> Lti:
    D = np.array([[gain]])
    return Lti(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), D, ("y_x",), ("u",))


def scaled(controller: Lti, factor: float) -> Lti:
    return Lti(controller.A, controller.B, factor * controller.C, factor * controller.D,
               controller.inputs, controller.outputs)  # fmt: skip


def closed_loop_stable(plant: Lti, controller: Lti) -> bool:
    """The SEA's own closed loop (lower LFT), independent of the margins' loop transfer."""
    return lower_lft(plant, controller).is_stable()


@pytest.fixture(scope="module")
def paper_loops() -> dict[str, tuple[Lti, Lti]]:
    """(plant, controller) of each paper design and baseline."""
    loops = {}
    for k_des in PAPER_STIFFNESS:
        spec = paper_spec(k_des)
        loops[f"hinf{k_des}"] = (
            build_physical_loop_plant(spec),
            paper_design(k_des).controller,
        )
        loops[f"base{k_des}"] = (
            build_physical_loop_plant(spec, BASELINE_SENSORS),
            design_baseline(spec).controller,
        )
    return loops


def test_third_order_lag_matches_closed_forms():
    # L = 2/(s+1)^3: phase crossover at sqrt(3) with |L| = 1/4; |L| = 1 at (1+w^2)^1.5 = 2.
    result = assess_margins(siso_plant([1.0], [1, 3, 3, 1]), static_gain(-2.0))
    w_c = np.sqrt(2 ** (2 / 3) - 1)
    pm = 180 - 3 * np.degrees(np.arctan(w_c))
    assert result.closed_loop_stable
    assert result.gain_margin == pytest.approx(4.0, rel=1e-9)
    assert result.gain_margin_db == pytest.approx(20 * np.log10(4.0), rel=1e-9)
    assert result.gain_margin_frequency == pytest.approx(np.sqrt(3), rel=1e-9)
    assert result.phase_margin == pytest.approx(pm, rel=1e-9)
    assert result.delay_margin == pytest.approx(np.radians(pm) / w_c, rel=1e-9)
    assert result.lower_gain_margin == 0.0 and result.lower_gain_margin_db == -np.inf


def test_conditionally_stable_loop_has_both_gain_margins():
    # Three lags at 0.1 rad/s, two leads at 1, two lags at 100: the phase dips below -180 deg
    # and comes back, so the loop is stable only between two gains.
    den = np.polymul(np.polymul([10, 1], [10, 1]), np.polymul([10, 1], [1e-4, 0.02, 1]))
    plant, gain = siso_plant([1, 2, 1], den), -300.0
    result = assess_margins(plant, static_gain(gain))
    assert result.closed_loop_stable
    assert 0 < result.lower_gain_margin < 1 < result.gain_margin < np.inf
    for margin in (result.lower_gain_margin, result.gain_margin):
        inside = margin * (1.01 if margin < 1 else 0.99)
        outside = margin * (0.99 if margin < 1 else 1.01)
        assert closed_loop_stable(plant, static_gain(gain * inside))
        assert not closed_loop_stable(plant, static_gain(gain * outside))


def test_missing_signals_are_reported():
    plant = siso_plant([1.0], [1, 1])
    other = Lti(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1)), ("y_q",))
    with pytest.raises(ValueError, match="the plant has no signal y_q"):
        assess_margins(plant, other)


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning")  # python-control's polynomials
@pytest.mark.parametrize("name", [f"{c}{k}" for k in PAPER_STIFFNESS for c in ("hinf", "base")])
def test_paper_loops_agree_with_python_control(paper_loops, name):
    plant, controller = paper_loops[name]
    result = assess_margins(plant, controller)
    assert result.closed_loop_stable == closed_loop_stable(plant, controller)
    gm, pm, _, w_pc, w_gc, _ = control.stability_margins(
        loop_transfer(plant, controller).to_control(), returnall=True
    )
    at_frequency = w_pc > 1e-6  # python-control also lists w = 0, where |L| is infinite
    assert result.gain_factors == pytest.approx(np.sort(gm[at_frequency]))
    assert result.gain_crossovers == pytest.approx(np.sort(w_gc), rel=1e-6)
    pm = pm[np.argsort(w_gc)]
    assert result.phase_margin == pytest.approx(pm[np.argmin(np.abs(pm))], rel=1e-6)
    upper = gm[at_frequency & (gm > 1)]
    assert result.gain_margin == pytest.approx(upper.min() if upper.size else np.inf)


@pytest.mark.parametrize("k_des", PAPER_STIFFNESS)
def test_gain_margin_bounds_the_stable_gains(paper_loops, k_des):
    plant, controller = paper_loops[f"hinf{k_des}"]
    margin = assess_margins(plant, controller).gain_margin
    assert np.isfinite(margin)
    assert closed_loop_stable(plant, scaled(controller, 0.999 * margin))
    assert not closed_loop_stable(plant, scaled(controller, 1.001 * margin))


@pytest.mark.parametrize("k_des", PAPER_STIFFNESS)
def test_delay_margin_puts_a_pole_on_the_axis(paper_loops, k_des):
    plant, controller = paper_loops[f"hinf{k_des}"]
    result = assess_margins(plant, controller)
    tau, w = result.delay_margin, result.delay_margin_frequency
    loop = loop_transfer(plant, controller)
    value = loop.freqresp(np.array([w]))[0, 0, 0] * np.exp(-1j * w * tau)
    assert value == pytest.approx(-1.0, abs=1e-9)  # 1 + L e^{-s tau} = 0 at s = jw
    for factor, stable in ((0.98, True), (1.02, False)):  # a Pade delay ahead of the motor
        num, den = control.pade(factor * tau, 8)
        delay = tf_to_lti(np.asarray(num), np.asarray(den))
        delayed = control.feedback(control.series(delay.to_control(), loop.to_control()), 1)
        assert bool(np.all(delayed.poles().real < 0)) == stable


def test_a_narrow_dip_below_one_gives_two_more_crossovers():
    """Issue 27: paper k4500 designed on OpenBLAS's Haswell kernels; |L| dips to 0.9918
    between 118.78 and 125.53 rad/s, which the Hamiltonian's eigenvalues alone missed (they
    came out off the axis) on every machine whose design has the dip."""
    data = np.load(Path(__file__).parent / "data" / "narrow_dip_loop.npz")
    loop = Lti(data["A"], data["B"], data["C"], data["D"], ("u",), ("u",))
    plant = Lti(loop.A, loop.B, -loop.C, loop.D, ("u",), ("y_x",))  # L = -K P with K = 1
    result = assess_margins(plant, static_gain(1.0))
    *_, w_gc, _ = control.stability_margins(loop.to_control(), returnall=True)
    assert result.gain_crossovers == pytest.approx(np.sort(w_gc), rel=1e-6)
    assert len(result.gain_crossovers) == 3
    magnitude = np.abs(loop.freqresp(np.array([120.0]))[0, 0, 0])
    assert magnitude == pytest.approx(0.9918, abs=1e-3)


def random_loop(rng: np.random.Generator) -> tuple[list[float], list[float]]:
    """A random L(s) = num/den of order 3 to 6 with lightly damped resonances and notches,
    scaled so that |L| crosses 1 near them (the narrow dips a margin analysis misses)."""
    order = int(rng.integers(3, 7))
    den = [1.0]
    for _ in range(order // 2):
        w, z = 10 ** rng.uniform(0, 3), 10 ** rng.uniform(-3, -0.5)
        den = np.polymul(den, [1.0, 2 * z * w, w * w])
    if order % 2:
        den = np.polymul(den, [1.0, 10 ** rng.uniform(-1, 2)])
    num = [1.0]
    for _ in range(int(rng.integers(0, order // 2))):
        w, z = 10 ** rng.uniform(0, 3), 10 ** rng.uniform(-3, -0.5)
        num = np.polymul(num, [1.0, 2 * z * w, w * w])
    omega = np.geomspace(1e-2, 1e5, 4001)
    s = 1j * omega
    magnitude = np.abs(np.polyval(num, s) / np.polyval(den, s))
    gain = 1.0 / np.exp(rng.uniform(np.log(magnitude.min()), np.log(magnitude.max())))
    return list(gain * np.asarray(num)), list(den)


def check_crossovers_against_a_dense_grid(seed: int) -> None:
    """Every sign change of |L(jw)| - 1 on 500,000 points from 1e-3 to 1e8 rad/s (the transfer
    function's polynomials, not the state space) is a crossover found, and every one found is
    one (seed 197 has one at 1.4e7 rad/s, beyond the 1e6 of an earlier grid)."""
    num, den = random_loop(np.random.default_rng(seed))
    result = assess_margins(siso_plant(num, den), static_gain(-1.0))  # L = P
    omega = np.geomspace(1e-3, 1e8, 500_001)
    s = 1j * omega
    above = np.abs(np.polyval(num, s) / np.polyval(den, s)) > 1.0
    grid = omega[np.flatnonzero(above[:-1] != above[1:])]
    found = np.array(result.gain_crossovers)
    for w in grid:
        assert found.size and np.min(np.abs(found / w - 1)) < 1e-4, (seed, w, found)
    for w in found:
        assert np.min(np.abs(grid / w - 1)) < 1e-4 if grid.size else False, (seed, w, grid)


@pytest.mark.parametrize("seed", range(200))  # issue 26: at least 200 margin loops
def test_crossovers_agree_with_a_dense_grid(seed):
    check_crossovers_against_a_dense_grid(seed)


@pytest.mark.oracle
@pytest.mark.parametrize("seed", range(1000, 3000))
def test_crossovers_agree_with_a_dense_grid_oracle(seed):
    check_crossovers_against_a_dense_grid(seed)
