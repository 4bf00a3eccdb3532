"""Coupled stability at the loop rate, against loops sampled and closed by hand."""

from __future__ import annotations

import re
from functools import cache

import numpy as np
import pytest
from scipy import linalg

from sea_hinf.analysis.coupled import EnvironmentClass
from sea_hinf.analysis.discretization import assess_sampling
from sea_hinf.analysis.rate_coupling import assess_rate_coupling
from sea_hinf.at_rate import build_baseline_controller, check_safe_at_rate, discretized_at
from sea_hinf.baseline import BASELINE_SENSORS
from sea_hinf.errors import DeploymentError
from sea_hinf.loading import load_spec
from sea_hinf.pipeline import design
from sea_hinf.sampled_plant import NEAR_CIRCLE, SampledLti
from sea_hinf.settings import EnvironmentRange
from sea_hinf.spec_fields import SIGNAL_ROWS
from tests.conftest import SPECS, spec_with

SAMPLED = {"control_rate_hz": 1000, "design": "sampled", "computation_delay": 1}


@cache
def sampled_design(k_des: int, rate: float = 1000.0):
    return design(spec_with(k_des, implementation={**SAMPLED, "control_rate_hz": rate}))


MOTOR_AND_LINK = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])


def oracle_radius(
    spec,
    controller,
    T: float,
    mass: float,
    damping: float,
    k: float,
    Cy=MOTOR_AND_LINK,
    delay: float = 1,
    gain: complex = 1.0,
) -> float:
    """The SEA with the environment written out, sampled with scipy's expm, the controller
    closed by hand: the spectral radius. ``Cy``: the sensor rows (default motor and link
    position). The force ``u[k]`` is applied ``delay`` samples late, a fraction of a sample
    included (the hold then switches inside the period: ``u[k-N-1]`` for the first ``f T``,
    ``u[k-N]`` after, ``N + f = delay``), and multiplied by ``gain`` (a complex one turns
    the loop's phase)."""
    a = spec.actuator
    ml, mm, ks = a.link_mass + mass, a.motor_mass, a.spring_stiffness
    A = np.array([[0, 1, 0, 0], [-ks / mm, -a.motor_damping / mm, ks / mm, 0], [0, 0, 0, 1],
                  [ks / ml, 0, -(ks + k) / ml, -(a.link_damping + damping) / ml]])  # fmt: skip
    B = np.array([0.0, 1 / mm, 0.0, 0.0])

    def flow(h: float) -> tuple[np.ndarray, np.ndarray]:
        block = np.zeros((5, 5))
        block[:4, :4], block[:4, 4] = A * h, B * h
        exact = linalg.expm(block)
        return exact[:4, :4], exact[:4, 4]

    whole, fraction = int(delay // 1), delay % 1
    Phi = flow(T)[0]
    rest, after = flow((1 - fraction) * T)
    older = rest @ flow(fraction * T)[1]  # u[k-N-1], held for the first f T
    K, n = controller, 5 + whole  # state [x, u[k-1] .. u[k-N-1], x_K]
    command = np.concatenate([(K.D @ Cy)[0], np.zeros(whole + 1), K.C[0]])  # u[k]
    M = np.zeros((n + K.order, n + K.order), dtype=complex)
    M[:4, :4] = Phi
    for force, lag in ((older, whole + 1), (after, whole)):
        if lag:
            M[:4, 3 + lag] += gain * force
        else:
            M[:4] += gain * np.outer(force, command)
    M[4] = command
    M[5:n, 4 : n - 1] = np.eye(whole)
    M[n:, :4], M[n:, n:] = K.B @ Cy, K.A
    return float(np.max(np.abs(np.linalg.eigvals(M))))


@pytest.mark.parametrize("k_des", [3000, 4500])
def test_the_sampled_designs_are_unsafe_against_a_stiff_light_wall(k_des):
    """Issue 29: at 1 kHz with one sample of delay, the sampled designs are unstable
    against a light undamped wall (the worst near 1.6e5 N/m, radius 1.083 and 1.109)."""
    d = sampled_design(k_des)
    K, T = d.synthesis.controller, d.synthesis.sample_time
    result = assess_rate_coupling(d.spec, K, T, 1, EnvironmentClass())
    assert not result.stable and result.unstable > 0
    worst = result.worst
    radius = oracle_radius(d.spec, K, T, worst.mass, worst.damping, worst.stiffness)
    assert radius == pytest.approx(result.radius, rel=1e-9) and radius > 1.05
    # the stiffest wall of the light undamped line: stable just below it, not just above
    mass, damping, wall = result.walls[0]
    assert (mass, damping) == (0.0, 0.0) and 0 < wall < 1e6
    assert oracle_radius(d.spec, K, T, 0.0, 0.0, wall) < 1.0  # the circle is crossed there
    assert oracle_radius(d.spec, K, T, 0.0, 0.0, (1 + 1e-7) * wall) >= 1.0


def test_the_verdict_agrees_with_a_grid_of_loops_closed_by_hand():
    """The issue's grid (6 masses, 4 dampings, 0 and 61 stiffnesses up to 1e6 N/m) against
    the verdict: every unstable grid environment lies in the class, so the verdict is
    'unstable' exactly when the hand-closed grid finds one (for the sampled k_des 300 N/m
    design, which at 1 kHz survives more than the stiffer ones)."""
    d = sampled_design(300)
    K, T = d.synthesis.controller, d.synthesis.sample_time
    result = assess_rate_coupling(d.spec, K, T, 1, EnvironmentClass())
    grid = [(m, b, k) for m in (0, 0.1, 0.5, 1, 5, 20) for b in (0, 1, 10, 100)
            for k in (0.0, *np.geomspace(1, 1e6, 61))]  # fmt: skip
    unstable = [env for env in grid if oracle_radius(d.spec, K, T, *env) >= 1.0]
    assert result.stable == (not unstable)
    if unstable:
        assert result.unstable > 0


def test_a_sampled_design_with_coupled_stable_misses_it_and_says_where():
    """coupled_stable was refused with design: sampled; now it is checked at the rate."""
    spec = spec_with(3000, implementation=SAMPLED, requirements={"coupled_stable": True})
    result = design(spec)
    (check,) = [c for c in result.checks if c.name == "coupled_stable"]
    assert not check.passed and "at 1 kHz, 1 sample(s) of delay" in check.detail
    assert re.search(r"worst m = [\d.e+-]+ kg, b = [\d.e+-]+ N s/m, k = [\d.e+-]+ N/m:",
                     check.detail), check.detail  # issue 32: the units said  # fmt: skip


def test_the_discretized_design_and_the_baseline_are_checked_at_the_rate():
    """Issue 29: the continuous design discretized (the controller.h that runs) and the
    baseline's static gains, at 5 kHz with one sample of delay: the H-infinity loop fails
    against light stiff walls, the baseline at k_des 3000 N/m is unstable alone (so against
    every environment); both agree with loops sampled and closed by hand."""
    d = design(spec_with(3000, implementation={"control_rate_hz": 5000, "computation_delay": 1}))
    ours, base = d.running.coupling, d.baseline_running.coupling
    assert (ours.rate_hz, ours.delay) == (5000, 1) and not ours.stable and ours.unstable > 0
    discrete = d.analysis.sampling.controller.as_lti()
    worst = ours.worst
    radius = oracle_radius(d.spec, discrete, 2e-4, worst.mass, worst.damping, worst.stiffness)
    assert radius == pytest.approx(ours.radius, rel=1e-9) and radius > 1.0
    assert base.unstable == base.environments
    rows = np.array([SIGNAL_ROWS[name] for name in BASELINE_SENSORS])
    gains = build_baseline_controller(d.spec)
    assert oracle_radius(d.spec, gains, 2e-4, 0.0, 0.0, 0.0, rows) > 1.0  # unstable alone


def test_a_safe_design_unstable_at_its_rate_fails_with_the_worst_wall(k300_passive_design):
    """The k300 passive design at its 50 kHz, one sample late, against the default class
    (undamped walls included): spectral radius 1.0000025 at 0 kg, 1.65e5 N/m, so the
    passive verdict is contradicted and the design fails (the shipped spec narrows the
    class to 0.1 N s/m and more, where it is stable)."""
    shipped = load_spec(SPECS / "k300-passive.yaml")
    spec = shipped.model_copy(update={"environment": EnvironmentRange()})  # the default class
    sampling = assess_sampling(spec, k300_passive_design.controller, 50000, "tustin", 1)
    K = sampling.controller.as_lti()
    result = assess_rate_coupling(spec, K, 2e-5, 1, EnvironmentClass())
    assert not result.stable and 1.0 < result.radius < 1.0001
    worst = result.worst
    assert oracle_radius(spec, K, 2e-5, worst.mass, worst.damping, worst.stiffness) >= 1.0
    again = discretized_at(k300_passive_design.controller, "tustin")
    with pytest.raises(DeploymentError, match=r"unstable against .* sampled environments") as e:
        check_safe_at_rate(spec, result, K, again)
    text = " ".join(str(e.value).split())  # what it is certified for (test_class_shortfall.py)
    assert "certified at 50 kHz for walls up to" in text
    floor = float(re.search(r"met from ([\d.e+-]+) N s/m of contact damping", text).group(1))
    assert floor <= 0.1  # consistent with the shipped spec's class, stable from 0.1 N s/m
    narrowed = assess_rate_coupling(spec, K, 2e-5, 1, EnvironmentClass(damping=(0.1, 100.0)))
    assert narrowed.stable
    check_safe_at_rate(shipped, narrowed, K, again)  # no error


@pytest.mark.parametrize(
    ("low", "proven", "hint"),
    [
        (0.0, (5e4, 2e4), "narrow environment.stiffness to [0, 2e+04], or set environment."
                          "certify_stiffness: false"),  # the least proven line's end
        (0.0, (0.0, 0.0), "set environment.certify_stiffness: false"),  # none: no narrowing
        (1e3, (1e3, 7e4), "set environment.certify_stiffness: false"),
    ],
)  # fmt: skip
def test_a_safe_design_in_doubt_is_told_what_every_line_is_proven_for(low, proven, hint):
    """A verdict in doubt names a stiffness range that every line is proven over (not the
    first line's), and none when some line is proven nowhere past the class's softest."""
    from sea_hinf.analysis.coupled import Environment
    from sea_hinf.analysis.rate_coupling import RateCoupling

    spec = spec_with(300, synthesis={"passive": "environment"}, implementation=SAMPLED,
                     environment={"stiffness": [low, 1e6]})  # fmt: skip
    coupling = RateCoupling(stable=False, rate_hz=1000.0, delay=1, environments=10, unstable=0,
                            worst=Environment(0.0, 0.0, 1e6), radius=0.99,
                            walls=((0.0, 0.0, np.inf), (1.0, 0.0, np.inf)),
                            certified=proven)  # fmt: skip
    with pytest.raises(DeploymentError, match="not proven between the sampled") as e:
        check_safe_at_rate(spec, coupling, None, None)
    assert e.value.hint == hint + " to accept the sampled verdict"


def test_a_loop_unstable_in_its_class_is_not_called_in_doubt(monkeypatch):
    """One line with a wall inside the class, another stable on the grid whose proof stops
    short: the verdict is unstable, not in doubt (the report said "in doubt: stable against
    all ... sampled environments"), and a safe design fails on the unstable environments."""
    from sea_hinf import at_rate
    from sea_hinf.analysis.coupled import Environment
    from sea_hinf.analysis.rate_coupling import RateCoupling
    from sea_hinf.outputs.coupled_report import rate_coupling_document, rate_coupling_markdown

    spec = spec_with(300, synthesis={"passive": "environment"}, implementation=SAMPLED)
    coupling = RateCoupling(stable=False, rate_hz=1000.0, delay=1, environments=10, unstable=3,
                            worst=Environment(0.0, 0.0, 2e5), radius=1.02,
                            walls=((0.0, 0.0, 1e5), (1.0, 0.0, np.inf)),
                            certified=(1e5 * (1 - 1e-8), 3e4))  # fmt: skip
    assert coupling.unproven == () and coupling.describe_doubt(spec.units) == ""
    doc = rate_coupling_document(coupling, spec.units)
    text = " ".join(rate_coupling_markdown(doc, spec.units, "The sampled design"))
    assert "**UNSTABLE** against 3 of the 10" in text and "**in doubt**" not in text

    class ShortfallCalledError(Exception):
        pass

    def shortfall(*args):
        raise ShortfallCalledError

    monkeypatch.setattr(at_rate, "assess_shortfall", shortfall)
    with pytest.raises(ShortfallCalledError):  # the unstable branch: what the loop is certified for
        check_safe_at_rate(spec, coupling, None, None)


def test_a_pole_on_the_circle_is_in_doubt_not_stable():
    """Poles exactly on the unit circle: the SEA without any damping, not controlled (each
    coupled pole is exp(+-j w T)), and the paper's SEA free of walls (its rigid-body pole is
    z = 1). Computed, some fall 1e-15 below 1 and were counted stable (100 of 525 and 13 of
    the 21 free environments); within their rounding bound, they are in doubt: unstable. A
    trace of damping (1e-3 N s/m at the motor) is stable, 1.5e-11 inside the circle."""
    none = np.zeros((1, 2))
    K = SampledLti(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), none,
                   ("y_motor_position", "y_link_position"), ("u",), sample_time=1e-3)  # fmt: skip
    walls = EnvironmentClass(mass=(0.0, 20.0), damping=(0.0, 0.0), stiffness=(0.0, 1e6))
    conservative = assess_rate_coupling(spec_with(3000, actuator={"motor_damping": 0.0}), K,
                                        1e-3, 0, walls)  # fmt: skip
    assert not conservative.stable and conservative.unstable == conservative.environments == 525
    free = assess_rate_coupling(spec_with(3000), K, 1e-3, 1, walls)
    assert free.unstable == 21 and {wall for _, _, wall in free.walls} == {0.0}
    touching = EnvironmentClass(mass=(0.0, 20.0), damping=(0.0, 0.0), stiffness=(1.0, 1e6))
    trace = spec_with(3000, actuator={"motor_damping": 1e-3})
    damped = assess_rate_coupling(trace, K, 1e-3, 1, touching)
    assert damped.stable and 1.0 - 1e-10 < damped.radius < 1.0


def test_the_rounding_bound_is_far_below_where_it_is_skipped(monkeypatch):
    """Radii farther than ``NEAR_CIRCLE`` from 1 are taken as certain: that holds while
    ``n ||A|| / rcond`` stays far below ``NEAR_CIRCLE / eps`` (4.5e10). On every loop of the
    class test of the paper's sampled k_des 3000 N/m design at 1 kHz with a radius within
    1e-2 of 1 (light undamped walls included), it is below 1 % of that for each eigenvalue
    that close to the circle (measured: 3.4e4)."""
    from sea_hinf.analysis import rate_coupling
    from sea_hinf.analysis.safety import environment_class

    largest = []
    bound = rate_coupling.bound_spectral_radii

    def spy(loops):
        radii = np.max(np.abs(np.linalg.eigvals(loops)), axis=1)
        for loop in loops[radii > 1.0 - 1e-2]:
            balanced = linalg.matrix_balance(loop, permute=True, separate=False)[0]
            values, left, right = linalg.eig(balanced, left=True, right=True)
            near = np.abs(values) > 1.0 - 1e-2
            rcond = np.abs(np.sum(left.conj() * right, axis=0))[near]
            largest.append(len(values) * np.linalg.norm(balanced, 1) / np.min(rcond))
        return bound(loops)

    d = sampled_design(3000)
    monkeypatch.setattr(rate_coupling, "bound_spectral_radii", spy)
    environment = environment_class(d.spec.environment)
    assess_rate_coupling(d.spec, d.synthesis.controller, 1e-3, 1, environment, walls=False)
    threshold = NEAR_CIRCLE / np.finfo(float).eps
    assert len(largest) > 900 and max(largest) < 1e-2 * threshold  # 975 loops near the circle


def test_the_verdict_without_walls_is_the_same():
    """``walls=False`` (schedule members: their walls are not shown) skips the search for
    each line's crossing only: the verdict, the count and the worst environment are the
    grid's."""
    from sea_hinf.analysis.safety import environment_class

    d = design(spec_with(3000, implementation=SAMPLED))
    arguments = (d.spec, d.controller, 1e-3, 1, environment_class(d.spec.environment))
    full, quick = assess_rate_coupling(*arguments), assess_rate_coupling(*arguments, walls=False)
    assert (quick.stable, quick.unstable, quick.environments, quick.worst, quick.radius) == (
        full.stable, full.unstable, full.environments, full.worst, full.radius)  # fmt: skip
    assert quick.walls == () and len(full.walls) == 105


def test_a_stable_verdict_holds_between_the_sampled_masses_and_dampings():
    """The class is sampled on its (mass, damping) grid (21 x 5); a stable verdict must not
    hide an unstable environment between those lines. The sampled k_des 300 N/m design at
    1 kHz against contacts of 1 N s/m or more, stable on the default grid, is stable on one
    four times finer on each axis (81 x 17 lines), and the largest radius moves by 1e-5."""
    from sea_hinf.analysis.safety import environment_class
    from sea_hinf.settings import EnvironmentRange

    d = sampled_design(300)
    K, T = d.synthesis.controller, d.synthesis.sample_time
    coarse = EnvironmentRange(damping=[1.0, 100.0])
    fine = EnvironmentRange(damping=[1.0, 100.0], mass_points=81, damping_points=17)
    a = assess_rate_coupling(d.spec, K, T, 1, environment_class(coarse), walls=False)
    b = assess_rate_coupling(d.spec, K, T, 1, environment_class(fine), walls=False)
    assert a.stable and b.stable and b.environments > 10 * a.environments
    assert b.radius == pytest.approx(a.radius, abs=1e-5)


@pytest.mark.oracle
def test_the_shipped_passive_spec_is_stable_between_its_sampled_lines(k300_passive_design):
    """``specs/k300-passive.yaml``'s discretized loop at 50 kHz against its class (0.1 N s/m
    and more): stable on the default grid and on one three times finer (61 x 13 lines)."""
    from sea_hinf.analysis.safety import environment_class

    spec = load_spec(SPECS / "k300-passive.yaml")
    K = discretized_at(k300_passive_design.controller, "tustin")(50000.0)
    fine = spec.environment.model_copy(update={"mass_points": 61, "damping_points": 13})
    result = assess_rate_coupling(spec, K, 2e-5, 1, environment_class(fine), walls=False)
    assert result.stable and result.environments == 61 * 13 * 25


@cache
def random_sampled_designs(seed: int, count: int) -> tuple[tuple, ...]:
    """``design: sampled`` at random targets (300 to 4500 N/m, 20 to 60 N s/m), rates (1, 2
    or 5 kHz) and delays (1 or 2 samples): ``(spec, controller, sample time, delay)``."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(count):
        rate, delay = float(rng.choice([1000.0, 2000.0, 5000.0])), int(rng.integers(1, 3))
        target = {"mass": 0.2, "damping": rng.uniform(20, 60), "stiffness": rng.uniform(300, 4500)}
        implementation = {"control_rate_hz": rate, "design": "sampled", "computation_delay": delay}
        d = design(spec_with(3000, target=target, implementation=implementation))
        cases.append((d.spec, d.synthesis.controller, 1.0 / rate, delay))
    return tuple(cases)


def random_class(rng: np.random.Generator) -> EnvironmentClass:
    """A class with a random heaviest load, softest contact and stiffest wall."""
    return EnvironmentClass(
        mass=(0.0, float(rng.choice([0.5, 5.0, 20.0]))),
        damping=(float(rng.choice([0.0, 0.3, 3.0, 30.0])), 100.0),
        stiffness=(0.0, float(rng.choice([1e4, 1e5, 1e6]))),
    )


def check_class_against_oracle(case: tuple, rng: np.random.Generator, count: int) -> bool:
    """The verdict, its worst environment and its walls against loops closed by hand, on
    ``count`` random environments of the class (none on its grid), on a stiffness grid
    below each wall 2.5 times finer than the verdict's and just above the wall, where the
    circle is crossed; True when stable."""
    spec, K, T, delay = case
    environment = random_class(rng)
    result = assess_rate_coupling(spec, K, T, delay, environment)

    def radius(mass: float, damping: float, stiffness: float) -> float:
        return oracle_radius(spec, K, T, mass, damping, stiffness, delay=delay)

    worst = result.worst
    assert radius(worst.mass, worst.damping, worst.stiffness) == pytest.approx(result.radius,
                                                                             rel=1e-9)  # fmt: skip
    (m_low, m_high), (b_low, b_high) = environment.mass, environment.damping
    masses = np.where(rng.random(count) < 0.3, m_low, rng.uniform(m_low, m_high, count))
    dampings = np.where(rng.random(count) < 0.3, b_low, rng.uniform(b_low, b_high, count))
    stiffnesses = np.exp(rng.uniform(0.0, np.log(environment.stiffness[1]), count))
    radii = [radius(*env) for env in zip(masses, dampings, stiffnesses, strict=True)]
    if result.stable:
        assert max(radii) < 1.0 and result.radius < 1.0
    else:  # the worst environment, closed by hand, is unstable
        assert radius(worst.mass, worst.damping, worst.stiffness) >= 1.0
    for mass, damping, wall in result.walls[::5]:
        if wall == 0.0:
            assert radius(mass, damping, 0.0) >= 1.0
            continue
        below = np.geomspace(1.0, min(wall, environment.stiffness[1]), 60)
        assert max(radius(mass, damping, k) for k in (0.0, *below)) < 1.0
        if np.isfinite(wall):  # a pole crosses the unit circle there
            assert radius(mass, damping, wall * (1 + 1e-7)) >= 1.0
    return result.stable


def test_verdicts_agree_with_loops_closed_by_hand_on_seeded_random_designs():
    """Issue 29: the verdict at the rate, its worst environment and its walls, on sampled
    designs at random targets, rates and delays against random classes, agree with loops
    closed by hand between the verdict's sampled masses, dampings and stiffnesses."""
    rng = np.random.default_rng(7)
    outcomes = [check_class_against_oracle(case, rng, 150) for case in random_sampled_designs(0, 6)]
    assert any(outcomes) and not all(outcomes)  # both verdicts occur


@pytest.mark.oracle
def test_verdicts_agree_with_loops_closed_by_hand_on_a_large_family():
    rng = np.random.default_rng(8)
    outcomes = [check_class_against_oracle(case, rng, 600)
                for case in random_sampled_designs(100, 24)]  # fmt: skip
    assert any(outcomes) and not all(outcomes)
