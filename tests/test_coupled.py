"""Coupled stability against passive environments, checked against an independent oracle: the
environment's mass and damping added to the actuator's link in the spec, the loop closed again,
and the wall's spring fed back, with eigenvalues on a dense stiffness grid."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sea_hinf.analysis.coupled import (
    ISSUE_DAMPINGS,
    ISSUE_MASSES,
    ISSUE_STIFFNESSES,
    STIFFNESS_CAP,
    EnvironmentClass,
    assess_coupled_stability,
)
from sea_hinf.analysis.coupling import Coupling, probe_between
from sea_hinf.baseline import BASELINE_SENSORS
from sea_hinf.loop import close_physical_loop
from sea_hinf.lti import Lti
from sea_hinf.pipeline import design_baseline
from tests.conftest import PAPER_STIFFNESS, paper_design, paper_spec

SMALL = EnvironmentClass(mass_points=3, damping_points=2)
"""Masses 0, 0.02, 20 kg and dampings 0, 100 N s/m: the class's corners, fast."""
UNSTABLE_ON_ISSUE_GRID = {300: 3, 3000: 8, 4500: 8}  # docs/design-note.md, "Known limits"


@pytest.fixture(scope="module")
def cases() -> dict[str, tuple]:
    """(spec, controller, sensors, loop) of each paper design and of its baseline."""
    found = {}
    for k_des in PAPER_STIFFNESS:
        spec = paper_spec(k_des)
        hinf = paper_design(k_des)  # cached for the session
        found[f"hinf{k_des}"] = (spec, hinf.controller, None, hinf.evaluation.loop)
        base = design_baseline(spec)
        found[f"base{k_des}"] = (spec, base.controller, BASELINE_SENSORS, base.evaluation.loop)
    return found


@pytest.fixture(scope="module")
def results(cases) -> dict[str, object]:
    return {name: assess_coupled_stability(case[3], SMALL) for name, case in cases.items()}


def oracle_abscissa(case: tuple, mass: float, damping: float, stiffness: np.ndarray) -> np.ndarray:
    """Largest real part of the coupled poles: a heavier, damped link, then the wall's spring."""
    spec, controller, sensors, _ = case
    actuator = spec.actuator.model_copy(
        update={
            "link_mass": spec.actuator.link_mass + mass,
            "link_damping": spec.actuator.link_damping + damping,
        }
    )
    loop = close_physical_loop(spec.model_copy(update={"actuator": actuator}), controller, sensors)
    b = loop.B[:, 0]
    c_q = loop.C[loop.outputs.index("link_position")]
    stack = loop.A[None] - stiffness[:, None, None] * np.outer(b, c_q)[None]
    return np.max(np.linalg.eigvals(stack).real, axis=1)


@pytest.mark.parametrize("k_des", PAPER_STIFFNESS)
def test_paper_designs_fail_on_stiff_light_walls_and_the_baseline_does_not(results, k_des):
    hinf, base = results[f"hinf{k_des}"], results[f"base{k_des}"]
    assert (hinf.grid_unstable, hinf.grid_size) == (UNSTABLE_ON_ISSUE_GRID[k_des], 144)
    assert not hinf.stable and hinf.growth_rate > 0
    assert hinf.worst.mass == 0.0 and hinf.worst.damping == 0.0  # light, undamped contact
    assert base.stable and base.grid_unstable == 0 and base.growth_rate < 0
    assert np.all(base.limits() == np.inf)


def test_issue_grid_count_agrees_with_the_oracle(cases, results):
    case, result = cases["hinf3000"], results["hinf3000"]
    count = sum(
        int(np.sum(oracle_abscissa(case, m, b, np.array(ISSUE_STIFFNESSES)) >= 0))
        for m in ISSUE_MASSES
        for b in ISSUE_DAMPINGS
    )
    assert count == result.grid_unstable


def check_boundary(case: tuple, result, mass: float, damping: float) -> None:
    """The exact stable set agrees with 2000 log-spaced stiffnesses up to 1e8 N/m."""
    line = next(x for x in result.lines if (x.mass, x.damping) == (mass, damping))
    stiffness = np.geomspace(1e2, 1e8, 2000)
    stable = oracle_abscissa(case, mass, damping, stiffness) < 0
    exact = np.array([any(lo < k < hi for lo, hi in line.stable_intervals) for k in stiffness])
    assert np.array_equal(stable, exact)
    if np.isfinite(line.limit) and line.limit < stiffness[-1]:
        first = int(np.argmin(stable))  # first unstable grid point
        assert stiffness[first - 1] < line.limit <= stiffness[first]


@pytest.mark.parametrize(("name", "mass"), [("hinf3000", 0.0), ("hinf3000", 20.0)])
def test_boundary_agrees_with_a_brute_force_grid(cases, results, name, mass):
    check_boundary(cases[name], results[name], mass, 0.0)


@pytest.mark.oracle
@pytest.mark.parametrize("name", [f"{c}{k}" for k in PAPER_STIFFNESS for c in ("hinf", "base")])
def test_boundary_agrees_with_a_brute_force_grid_everywhere(cases, name):
    result = assess_coupled_stability(cases[name][3], EnvironmentClass(mass_points=5))
    for line in result.lines:
        check_boundary(cases[name], result, line.mass, line.damping)


@pytest.mark.parametrize("k_des", PAPER_STIFFNESS)
def test_undamped_limit_grows_with_the_mass_times_the_crossing_frequency_squared(results, k_des):
    # Without damping a pole crosses where the loop's impedance is real, at a frequency w0
    # that the environment's mass cannot move; the wall then balances k - m w0^2.
    result = results[f"hinf{k_des}"]
    undamped = [line for line in result.lines if line.damping == 0.0]
    w0 = undamped[0].frequency
    for line in undamped:
        assert line.frequency == pytest.approx(w0, rel=1e-6)
        assert line.limit == pytest.approx(undamped[0].limit + line.mass * w0**2, rel=1e-6)


@pytest.mark.parametrize("name", ["hinf300", "hinf4500", "base3000"])
def test_growth_rate_is_that_of_the_worst_environment(cases, results, name):
    result = results[name]
    worst = result.worst
    rate = oracle_abscissa(cases[name], worst.mass, worst.damping, np.array([worst.stiffness]))
    assert result.growth_rate == pytest.approx(rate[0], rel=1e-6, abs=1e-9)
    grid = oracle_abscissa(cases[name], 0.0, 0.0, np.geomspace(1e3, 1e6, 200))
    assert result.growth_rate >= grid.max() - 1e-6 * abs(grid.max())


def test_one_pencil_per_damping_agrees_with_one_per_line(cases, results):
    """In other coordinates (a random similarity) the velocity row is no longer bitwise the
    position row's derivative: every line then gets its own pencil, as before the shortcut."""
    loop = cases["hinf3000"][3]
    T = np.eye(loop.order) + 0.1 * np.random.default_rng(0).normal(size=(loop.order,) * 2)
    other = assess_coupled_stability(loop.similar(T), SMALL)
    assert Coupling.of(loop).mass_free and not Coupling.of(loop.similar(T)).mass_free
    for mine, theirs in zip(results["hinf3000"].lines, other.lines, strict=True):
        assert mine.limit == pytest.approx(theirs.limit, rel=1e-8)
        assert len(mine.stable_intervals) == len(theirs.stable_intervals)


@pytest.mark.parametrize("name", ["hinf300", "hinf4500"])
def test_all_lines_at_once_equal_one_line_at_a_time(cases, name):
    """The batched lines (one solve, whole-array crossings and probes) are line by line's bits.

    A damping's candidate crossings come from its first line (the mass moves only the real
    part, see ``Coupling.mass_free``): each line alone is computed after that first line.
    """
    pairs = [(m, b) for m in (0.0, 0.3, 20.0) for b in (0.0, 7.0, 100.0)]
    together = Coupling.of(cases[name][3]).stiffness_lines(pairs, cap=1e8)
    first = {b: (m, b) for m, b in reversed(pairs)}
    alone = [
        Coupling.of(cases[name][3]).stiffness_lines([first[b], (m, b)], cap=1e8)[-1]
        for m, b in pairs
    ]
    assert repr(together) == repr(alone)  # repr: exact floats, and nan (no limit) equal to nan
    assert any(len(line.stable_intervals) > 1 for line in together)


@pytest.mark.parametrize(
    ("low", "high", "probe"),
    [(0.0, math.inf, 1.0), (0.0, 5.0, 2.5), (3.0, math.inf, 6.0), (2.0, 8.0, 4.0), (0.0, 0.0, 0.0)],
)
def test_probe_between_is_inside_the_interval(low, high, probe):
    assert probe_between(low, high) == probe
    many = probe_between(np.array([low, 2.0]), np.array([high, 8.0]))  # elementwise, the same
    assert many.tolist() == [probe, 4.0]


@pytest.mark.parametrize(
    ("low", "high", "points", "expected"),
    [
        (0.0, 20.0, 2, [0.0, 20.0]),  # the two ends (was 0 and 0.02: the heavy end untested)
        (0.0, 100.0, 3, [0.0, 0.1, 100.0]),
        (0.0, 100.0, 5, [0.0, 0.1, 1.0, 10.0, 100.0]),
        (1.0, 100.0, 2, [1.0, 100.0]),
        (1.0, 100.0, 3, [1.0, 10.0, 100.0]),
        (5.0, 5.0, 4, [5.0]),
    ],
)
def test_an_axis_holds_both_ends_of_its_range(low, high, points, expected):
    axis = EnvironmentClass(mass=(low, high), damping=(low, high), mass_points=points,
                            damping_points=points)  # fmt: skip
    assert axis.masses() == pytest.approx(expected, rel=1e-12)
    assert axis.dampings() == pytest.approx(expected, rel=1e-12)


def test_a_softer_class_is_survived(cases):
    # k3000's stiffest undamped wall is 1.36e5 N/m (no added mass): 1e5 N/m walls are fine.
    loop = cases["hinf3000"][3]
    assert assess_coupled_stability(loop, replace(SMALL, stiffness=(0.0, 1e5))).stable
    assert not assess_coupled_stability(loop, replace(SMALL, stiffness=(0.0, 2e5))).stable


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"mass": (-1.0, 2.0)}, "environment mass: need 0 <= low <= high < inf"),
        ({"damping": (5.0, 1.0)}, "environment damping: need 0 <= low <= high < inf"),
        ({"stiffness": (0.0, np.inf)}, "environment stiffness: need 0 <= low <= high < inf"),
        ({"mass_points": 1}, "environment grids need at least 2 points"),
    ],
)
def test_bad_environment_classes(fields, message):
    with pytest.raises(ValueError, match=message):
        EnvironmentClass(**fields)


@pytest.mark.parametrize(
    ("outputs", "message"),
    [
        (("link_position", "x"), "the loop has no link_velocity output"),
        (("link_velocity", "link_position"), r"F_ext does not accelerate the link"),
    ],
)
def test_bad_loops(outputs, message):
    # A unit mass, x = [q, q']: q' = v, v' = F; the second case swaps the rows' names.
    loop = Lti(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.eye(2),
               np.zeros((2, 1)), ("F_ext",), outputs)  # fmt: skip
    with pytest.raises(ValueError, match=message):
        assess_coupled_stability(loop, SMALL)


def stored_loop(name: str) -> Lti:
    """A closed loop kept in ``tests/data/`` (F_ext -> link position, velocity, u)."""
    data = np.load(Path(__file__).parent / "data" / name)
    outputs = ("link_position", "link_velocity", "u")
    return Lti(data["A"], data["B"], data["C"], data["D"], ("F_ext",), outputs)


def coupled_abscissa(loop: Lti, mass: float, damping: float, stiffness: float) -> float:
    """Oracle: the loop with F_ext = -(m q'' + b q' + k q) closed by hand, its largest real part."""
    b, c_q, c_v = loop.B[:, 0], loop.C[0], loop.C[1]
    g = b / (1.0 + mass * (c_v @ b))
    feedback = mass * c_v @ loop.A + damping * c_v + stiffness * c_q
    return float(np.max(np.linalg.eigvals(loop.A - np.outer(g, feedback)).real))


def test_an_environment_between_the_sampled_masses_is_found():
    """Issue 26: paper k3000 with ``passive: environment`` was called stable against the
    default class (growth rate +0.072 1/s beside the verdict); it is unstable at 20 kg with
    356 to 710 N/m undamped and at 0 kg with 4.63e5 to 5.20e5 N/m."""
    loop = stored_loop("false_class_stable_loop.npz")
    result = assess_coupled_stability(loop)
    assert not result.stable and result.growth_rate > 0
    assert coupled_abscissa(loop, 20.0, 0.0, 500.0) > 0  # the oracle agrees it is unsafe
    crossing = result.crossing
    assert crossing is not None and result.environment.contains(
        crossing.mass, crossing.damping, crossing.stiffness
    )
    # the sweep's environment has a pole on the axis at the frequency it names
    g = loop.B[:, 0] / (1.0 + crossing.mass * (loop.C[1] @ loop.B[:, 0]))
    feedback = crossing.mass * loop.C[1] @ loop.A + crossing.damping * loop.C[1]
    poles = np.linalg.eigvals(loop.A - np.outer(g, feedback + crossing.stiffness * loop.C[0]))
    nearest = poles[np.argmin(np.abs(poles - 1j * result.crossing_frequency))]
    assert abs(nearest - 1j * result.crossing_frequency) < 1e-4 * result.crossing_frequency


def random_loop(rng: np.random.Generator) -> Lti | None:
    """A random SEA (4 states) under a random stable 2-state controller on theta and q."""
    k, mm, ml = rng.uniform(1e3, 2e4), rng.uniform(0.2, 2.0), rng.uniform(0.05, 1.0)
    bm, bl = rng.uniform(0.0, 20.0), rng.uniform(0.0, 2.0)
    A = np.array([[0, 1, 0, 0], [-k / mm, -bm / mm, k / mm, 0], [0, 0, 0, 1],
                  [k / ml, 0, -k / ml, -bl / ml]])  # fmt: skip
    bu, bf = np.array([0, 1 / mm, 0, 0]), np.array([0, 0, 0, 1 / ml])
    Cy = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    Ak = -np.diag(rng.uniform(50, 5e3, 2))
    Bk, Ck = rng.normal(size=(2, 2)) * 1e3, rng.normal(size=(1, 2)) * 10
    Dk = -np.array([[rng.uniform(0, 5) * k, rng.uniform(-0.5, 1) * k]])
    top = np.hstack([A + np.outer(bu, Dk @ Cy), np.outer(bu, Ck)])
    Acl = np.vstack([top, np.hstack([Bk @ Cy, Ak])])
    if np.max(np.linalg.eigvals(Acl).real) >= -1e-6:
        return None
    C = np.zeros((3, 6))
    C[0, 2] = C[1, 3] = 1.0
    B = np.concatenate([bf, [0, 0]])[:, None]
    return Lti(Acl, B, C, np.zeros((3, 1)), ("F_ext",), ("link_position", "link_velocity", "u"))


def random_loops(rng: np.random.Generator, count: int):
    """``count`` stable loops of :func:`random_loop` (the unstable draws skipped)."""
    found = 0
    while found < count:
        loop = random_loop(rng)
        if loop is not None:
            found += 1
            yield loop


def check_class_verdicts(seed: int, count: int) -> None:
    """No loop called stable in the class has an unstable environment on a dense 3-D grid."""
    rng = np.random.default_rng(seed)
    environment = EnvironmentClass(mass=(0.0, 5.0), damping=(0.0, 10.0), stiffness=(0.0, 1e5))
    grid = [(m, b, k) for m in np.linspace(0.0, 5.0, 11) for b in (0.0, 0.5, 2.0, 10.0)
            for k in np.concatenate([[0.0], np.geomspace(1.0, 1e5, 26)])]  # fmt: skip
    for checked, loop in enumerate(random_loops(rng, count), 1):
        verdict = assess_coupled_stability(loop, environment).stable
        unstable = [env for env in grid if coupled_abscissa(loop, *env) > 1e-9]
        assert not (verdict and unstable), (seed, checked, unstable[:3])


def test_class_verdicts_agree_with_a_dense_grid_of_environments():
    check_class_verdicts(0, 20)  # issue 26: at least 20 environment loops


@pytest.mark.oracle
@pytest.mark.parametrize("seed", range(1, 21))
def test_class_verdicts_agree_with_a_dense_grid_of_environments_oracle(seed):
    check_class_verdicts(seed, 20)


def line_abscissas(loop: Lti, mass: float, damping: float, stiffness: np.ndarray) -> np.ndarray:
    """:func:`coupled_abscissa` for many stiffnesses at once (one batched eigenvalue call)."""
    b, c_q, c_v = loop.B[:, 0], loop.C[0], loop.C[1]
    g = b / (1.0 + mass * (c_v @ b))
    base = loop.A - np.outer(g, mass * c_v @ loop.A + damping * c_v)
    stack = base[None] - stiffness[:, None, None] * np.outer(g, c_q)[None]
    return np.max(np.linalg.eigvals(stack).real, axis=1)


def check_line_limits(seed: int, count: int) -> None:
    """Issue 26 item 7: a line's stiffest wall is never "none" (inf) while a wall below the
    search cap destabilizes it, and every stable interval's limit sits where a brute-force
    stiffness grid turns unstable; the growth rate is never below the grid's worst."""
    rng = np.random.default_rng(seed)
    environment = EnvironmentClass(mass=(0.0, 10.0), damping=(0.0, 5.0), stiffness=(0.0, 8e3))
    stiffness = np.geomspace(1.0, STIFFNESS_CAP * 8e3, 600)
    for checked, loop in enumerate(random_loops(rng, count), 1):
        result = assess_coupled_stability(loop, environment)
        for line in result.lines:
            rates = line_abscissas(loop, line.mass, line.damping, stiffness)
            unstable = np.flatnonzero(rates > 1e-9)
            if unstable.size:  # the first unstable grid wall bounds the line's limit
                assert line.limit <= stiffness[unstable[0]], (seed, checked, line)
            if np.isfinite(line.limit) and line.limit > stiffness[0]:
                below = stiffness[stiffness < line.limit * (1 - 1e-6)]
                assert np.all(rates[: len(below)] < 1e-9), (seed, checked, line)
        inside = max(line_abscissas(loop, m, b, np.geomspace(1.0, 8e3, 30)).max()
                     for m in (0.0, 5.0, 10.0) for b in (0.0, 5.0))  # fmt: skip
        assert result.growth_rate >= inside - 1e-9 * max(1.0, abs(inside))


def test_line_limits_agree_with_a_brute_force_stiffness_grid():
    check_line_limits(7, 6)


@pytest.mark.oracle
@pytest.mark.parametrize("seed", range(100, 110))
def test_line_limits_agree_with_a_brute_force_stiffness_grid_oracle(seed):
    check_line_limits(seed, 10)
