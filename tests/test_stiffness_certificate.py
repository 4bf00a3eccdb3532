"""The certificate for the stiffnesses between the grid points, against exact answers.

A family with an analytic spectrum first: a held rotation by ``k - 5`` rad (``X + k N``,
``N`` the rotation's generator), closed as ``M = a I + b R(k - 5)``. Its eigenvalues are
``a + b exp(+-j (k - 5))``, unstable exactly where ``cos(k - 5) >= (1 - a^2 - b^2) / 2ab``:
for ``a = 0.45``, ``b = 0.56`` a band 0.57 wide around ``k = 5``, which a grid at 0, 1 and
10 does not see. Then the paper's sampled design at 1 kHz, against loops closed by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import optimize

from sea_hinf.analysis import stiffness_certificate
from sea_hinf.analysis.coupled import EnvironmentClass
from sea_hinf.analysis.rate_coupling import assess_rate_coupling
from sea_hinf.analysis.stiffness_certificate import certify_intervals, cover_lines
from sea_hinf.outputs.coupled_report import rate_coupling_document, rate_coupling_markdown
from tests.test_rate_coupling import oracle_radius, sampled_design

GENERATOR = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
HELD = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])  # the "SEA": two states, no force


def rotation_family(a: float, b: float):
    """``certify(line, centre, half)`` of the family ``a I + b R(k - 5)``, and its band."""

    def loops(S: np.ndarray) -> np.ndarray:
        return a * np.eye(2) + b * S[..., :2]

    def certify(line: np.ndarray, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
        X = (centre - 5.0)[:, None, None] * GENERATOR
        N = np.repeat(GENERATOR[None], len(centre), axis=0)
        return certify_intervals(X, N, half, loops, HELD)

    cosine = (1 - a * a - b * b) / (2 * a * b)
    half_band = math.acos(cosine) if abs(cosine) <= 1 else 0.0
    return certify, (5.0 - half_band, 5.0 + half_band)


def one(certify, low: float, high: float) -> bool:
    return bool(
        certify(np.array([0]), np.array([(low + high) / 2]), np.array([(high - low) / 2]))[0]
    )


def test_a_narrow_unstable_band_between_grid_points_stops_the_proof_at_its_edge():
    certify, (edge, far) = rotation_family(0.45, 0.56)
    assert edge == pytest.approx(4.7167, abs=1e-4) and far - edge < 0.6
    end = cover_lines(certify, [np.array([0.0, 1.0, 10.0])])[0]
    assert edge * (1 - 1e-6) <= end <= edge  # up to the band, never into it
    for low, high in [(4.9, 5.1), (4.65, 4.75), (far - 0.01, far + 0.01), (0.0, 10.0)]:
        assert not one(certify, low, high)  # an interval that meets the band is never proven
    assert one(certify, 0.0, 1.0) and one(certify, 8.0, 9.0)


def test_a_family_stable_everywhere_is_proven_whole():
    certify, band = rotation_family(0.4, 0.5)  # |a + b exp(j phi)| <= 0.9
    assert band == (5.0, 5.0)
    assert cover_lines(certify, [np.array([0.0, 1.0, 10.0])])[0] == 10.0


def test_a_line_stops_where_its_tests_run_out(monkeypatch):
    certify, _ = rotation_family(0.4, 0.5)
    monkeypatch.setattr(stiffness_certificate, "MOST_TESTS", 2)

    def narrow_only(line: np.ndarray, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
        return half < 0.1

    assert cover_lines(narrow_only, [np.array([0.0, 10.0])])[0] == 0.0  # no test left for it
    assert cover_lines(certify, [np.array([0.0, 1.0, 10.0])])[0] < 10.0


def test_a_line_unprovable_from_zero_stops_there_without_using_up_its_tests():
    """Halving an interval that starts at 0 never makes it narrow relative to its own end:
    near 0 the floor is relative to the grid's first positive stiffness (30 halvings), not
    the 4,000 tests a line may use."""
    calls = []

    def never(line: np.ndarray, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
        calls.append(len(line))
        return np.zeros(len(line), dtype=bool)

    assert cover_lines(never, [np.array([0.0, 1.0, 10.0])])[0] == 0.0
    assert sum(calls) < 400  # 30 halvings of the 8 intervals a round tests (4,000 before)


SMALL = EnvironmentClass(mass=(0.0, 5.0), damping=(0.0, 10.0), mass_points=3, damping_points=2)


def test_the_paper_design_is_proven_up_to_just_below_each_wall():
    """The sampled k_des 3000 N/m design at 1 kHz, one sample late: every line is proven
    from 0 to within 1e-6 of its wall (never beyond it), or to the class's stiffest when it
    has none, and loops closed by hand at 60 stiffnesses below each proven end, a third of
    them in its last percent, are stable."""
    d = sampled_design(3000)
    K, T = d.synthesis.controller, d.synthesis.sample_time
    result = assess_rate_coupling(d.spec, K, T, 1, SMALL, certify=True)
    rng = np.random.default_rng(3)
    assert len(result.certified) == len(result.walls) == 6
    for (mass, damping, wall), end in zip(result.walls, result.certified, strict=True):
        if math.isinf(wall):  # no wall of the class: proven up to its stiffest
            assert math.isinf(end)
            end = SMALL.stiffness[1]
        else:
            assert wall * (1 - 1e-6) <= end <= wall
            assert oracle_radius(d.spec, K, T, mass, damping, wall * (1 + 1e-7)) >= 1.0
        last = end * (1 - rng.uniform(0, 0.01, 20))
        stiffnesses = [*np.exp(rng.uniform(0.0, np.log(end), 40)), *last]
        assert max(oracle_radius(d.spec, K, T, mass, damping, k) for k in stiffnesses) < 1.0
    assert sum(math.isinf(wall) for _, _, wall in result.walls) in range(1, 6)  # both kinds
    assert "Lyapunov" in result.method and result.walls == assess_rate_coupling(
        d.spec, K, T, 1, SMALL).walls  # fmt: skip


def test_a_class_met_on_the_grid_is_proven_or_in_doubt(monkeypatch):
    """Below the design's softest wall (3.03e4 N/m) the class is met on the grid: proven
    with the certificate; with its tests cut to one a line, in doubt, so not stable."""
    d = sampled_design(3000)
    K, T = d.synthesis.controller, d.synthesis.sample_time
    soft = EnvironmentClass(mass=(0.0, 1.0), damping=(0.0, 1.0), stiffness=(0.0, 2e4),
                            mass_points=2, damping_points=2)  # fmt: skip
    proven = assess_rate_coupling(d.spec, K, T, 1, soft, certify=True)
    assert proven.stable and all(math.isinf(end) for end in proven.certified)
    assert not proven.unproven
    monkeypatch.setattr(stiffness_certificate, "MOST_TESTS", 1)
    doubt = assess_rate_coupling(d.spec, K, T, 1, soft, certify=True)
    assert not doubt.stable and doubt.unstable == 0 and len(doubt.unproven) == 4
    doc = rate_coupling_document(doubt, d.spec.units)
    assert doc["stiffness_between_samples"] == "proven" and len(doc["unproven"]) == 4
    text = " ".join(rate_coupling_markdown(doc, d.spec.units, "The sampled design"))
    assert "**in doubt**" in text and "UNSTABLE" not in text


def test_the_terms_left_out_of_the_polynomial_cannot_hide_an_unstable_end():
    """A held growth ``0.8 exp(k - s)`` on ``[0, 2 s]``: its Taylor terms up to ``KEPT`` (the
    test's polynomial) stay below 1 on the whole interval, the loop itself exceeds 1 at its
    end (``s`` between ``ln 1.25`` and where the truncated series reaches 1.25)."""
    kept = stiffness_certificate.KEPT

    def truncated(s: float) -> float:
        return 0.8 * sum(s**j / math.factorial(j) for j in range(kept + 1))

    shift = (math.log(1.25) + optimize.brentq(lambda s: truncated(s) - 1.0, 0.2, 0.5)) / 2
    X0 = np.zeros((2, 2))
    N = np.zeros((2, 2))
    N[0, 0] = 1.0

    def loops(S: np.ndarray) -> np.ndarray:
        return 0.8 * math.exp(-shift) * S[..., :1]

    assert truncated(shift) < 1.0 < 0.8 * math.exp(shift)
    X = X0[None] + shift * N[None]
    ok = certify_intervals(X, N[None], np.array([shift]), loops, np.eye(2)[:, :1])
    assert not ok[0]


def test_the_tail_bound_holds_on_random_transitions():
    """The bound on the Taylor terms past ``ORDER`` (the Dyson series with the logarithmic
    norm, in the best of two scalings carried back) against the tail computed, on badly
    scaled transitions: ``expm(X + delta N)`` less the terms, from the block exponential
    checked against it at a small step first."""
    from scipy import linalg

    rng = np.random.default_rng(5)
    p = stiffness_certificate.ORDER
    for _ in range(40):
        s = int(rng.integers(2, 6))
        X, N = rng.normal(size=(s, s)), rng.normal(size=(s, s)) * 10.0 ** rng.uniform(-2, 0)
        units = 10.0 ** rng.uniform(-3, 3, s)  # badly scaled: its own balancing is far off
        X, N = X * units[None, :] / units[:, None], N * units[None, :] / units[:, None]
        big = np.kron(np.eye(p + 1), X) + np.kron(np.eye(p + 1, k=1), N)
        flow = linalg.expm(big)
        terms = [flow[:s, j * s : (j + 1) * s] for j in range(p + 1)]
        small = 1e-3
        series = sum(small**j * term for j, term in enumerate(terms))
        error = np.abs(linalg.expm(X + small * N) - series).max()
        assert error < max(1e-12, 1e3 * small ** (p + 1)) * np.abs(series).max()
        h = float(10.0 ** rng.uniform(-1, 0.5))
        bound = stiffness_certificate._remainder(X[None], N[None], np.array([h]), np.ones((1, s)),
                                                 np.eye(s))[0]  # fmt: skip
        for delta in (-h, -h / 3, h / 2, h):
            exact = linalg.expm(X + delta * N)
            tail = exact - sum(delta**j * t for j, t in enumerate(terms))
            rounding = 1e-12 * np.linalg.norm(exact, 2) * max(1.0, h) ** p
            assert np.linalg.norm(tail, 2) <= bound * (1 + 1e-9) + rounding


@pytest.mark.oracle
def test_proofs_agree_with_loops_closed_by_hand_on_random_designs():
    """The seeded family of sampled designs at random targets, rates and delays (24, those of
    ``make oracle``'s class test) against random classes: no line is proven beyond its wall,
    loops closed by hand at 30 random stiffnesses below each proven end are stable, and
    nine lines in ten or more are proven to within 1e-6 of their wall or up to the class's
    stiffest."""
    from tests.test_rate_coupling import random_class, random_sampled_designs

    rng = np.random.default_rng(11)
    close = total = 0
    for spec, K, T, delay in random_sampled_designs(100, 24):
        drawn = random_class(rng)
        environment = EnvironmentClass(drawn.mass, drawn.damping, drawn.stiffness, 3, 2)
        result = assess_rate_coupling(spec, K, T, delay, environment, certify=True)
        for (mass, damping, wall), end in zip(result.walls, result.certified, strict=True):
            total += 1
            if wall == 0.0:
                close += 1
                continue
            target = environment.stiffness[1] if math.isinf(wall) else wall
            proven = target if math.isinf(end) else end
            assert proven <= target
            close += proven >= target * (1 - 1e-6)
            low = max(proven * 1e-6, 1.0)
            stiffnesses = [0.0, *np.exp(rng.uniform(np.log(low), np.log(proven), 30))]
            radii = [oracle_radius(spec, K, T, mass, damping, k, delay=delay) for k in stiffnesses]
            assert max(radii) < 1.0
    assert close >= 0.9 * total


def test_coupled_stable_fails_on_a_verdict_in_doubt(monkeypatch):
    """``requirements.coupled_stable`` on the sampled design against that class with its
    stiffnesses to be proven: met when proven, missed (with the line named) when in doubt."""
    from sea_hinf.pipeline import design
    from tests.conftest import spec_with

    soft = {"mass": [0.0, 1.0], "damping": [0.0, 1.0], "stiffness": [0.0, 2e4],
            "mass_points": 2, "damping_points": 2, "certify_stiffness": True}  # fmt: skip
    implementation = {"control_rate_hz": 1000, "design": "sampled", "computation_delay": 1}
    spec = spec_with(3000, implementation=implementation, environment=soft,
                     requirements={"coupled_stable": True})  # fmt: skip

    def check(result):
        return next(c for c in result.checks if c.name == "coupled_stable")

    assert check(design(spec)).passed
    monkeypatch.setattr(stiffness_certificate, "MOST_TESTS", 1)
    doubt = check(design(spec))
    assert (
        not doubt.passed and "in doubt: not proven between the sampled stiffnesses" in doubt.detail
    )
    assert "first m = 0 kg, b = 0 N s/m, k = " in doubt.detail, doubt.detail
