"""The state balancing behind every verified norm: the scalings of the plain sweep, exactly,
a balanced result, and the exponent rule at its ties."""

from __future__ import annotations

import numpy as np
import pytest

from sea_hinf.lti import Lti
from sea_hinf.plant import build_generalized_plant
from sea_hinf.synthesis import balance_states, synthesize
from sea_hinf.synthesis.norms import _quarter_log2
from tests.conftest import paper_spec


def plain_sweep(system: Lti, sweeps: int = 50) -> np.ndarray:
    """The balancing sweep written plainly: every state, every sweep, ``np.log2``."""
    A2 = system.A**2
    np.fill_diagonal(A2, 0.0)
    b2, c2 = np.sum(system.B**2, axis=1), np.sum(system.C**2, axis=0)
    s = np.ones(system.order)
    for _ in range(sweeps):
        changed = False
        for i in range(system.order):
            col = s[i] ** 2 * (A2[:, i] @ s**-2.0 + c2[i])
            row = (A2[i] @ s**2 + b2[i]) / s[i] ** 2
            if col == 0 or row == 0:
                continue
            exponent = round(0.25 * float(np.log2(row / col)))
            if exponent:
                s[i] *= 2.0**exponent
                changed = True
        if not changed:
            break
    return s


def random_system(seed: int) -> Lti:
    """A sparse system with entries spread over 12 decades, as badly scaled as they come."""
    rng = np.random.default_rng(seed)
    n, m, p = (int(k) for k in rng.integers(1, [16, 4, 4]))
    spread = 10.0 ** rng.integers(-6, 7, (n, n))
    A = rng.normal(size=(n, n)) * spread * (rng.random((n, n)) < 0.4)
    B = rng.normal(size=(n, m)) * (rng.random((n, m)) < 0.5)
    C = rng.normal(size=(p, n)) * (rng.random((p, n)) < 0.5)
    return Lti(A, B, C, np.zeros((p, m)))


@pytest.fixture(scope="module")
def paper_systems() -> list[Lti]:
    """The paper's k_des 3000 generalized plant and its closed loop (14 states)."""
    plant = build_generalized_plant(paper_spec(3000))
    result = synthesize(plant, paper_spec(3000).synthesis)
    return [plant.system, result.closed_loop]


@pytest.mark.parametrize("seed", range(40))
def test_balancing_equals_the_plain_sweep(seed):
    np.testing.assert_array_equal(
        balance_states(random_system(seed)), plain_sweep(random_system(seed))
    )


def test_balancing_of_the_paper_systems_equals_the_plain_sweep(paper_systems):
    for system in paper_systems:
        np.testing.assert_array_equal(balance_states(system), plain_sweep(system))


def test_balanced_states_have_row_and_column_norms_within_two(paper_systems):
    """At the fixed point no state's scaling moves: each squared row / column within 4x."""
    for system in paper_systems:
        s = balance_states(system)
        balanced = system.similar(np.diag(s))
        A2 = balanced.A**2
        np.fill_diagonal(A2, 0.0)
        rows = A2.sum(axis=1) + np.sum(balanced.B**2, axis=1)
        cols = A2.sum(axis=0) + np.sum(balanced.C**2, axis=0)
        ratio = rows / cols
        assert np.all((ratio >= 0.25 * (1 - 1e-12)) & (ratio <= 4.0 * (1 + 1e-12))), ratio


@pytest.mark.parametrize(
    ("ratio", "exponent"),
    [
        (1.0, 0), (3.99, 0), (4.0, 0), (4.01, 1), (16.0, 1), (63.9, 1), (64.0, 2),
        (2.0**10, 2), (2.0**14, 4), (0.25, 0), (0.2499, -1), (2.0**-6, -2), (2.0**-10, -2),
        (2.0**-14, -4), (1e300, 249), (1e-300, -249), (5e-324, -268), (float("inf"), 0),
        (0.0, 0), (float("nan"), 0),
    ],
)  # fmt: skip
def test_quarter_log2_rounds_half_to_even(ratio, exponent):
    """Ties (a ratio of exactly 2^(4q+2)) go to the even neighbour, as ``round`` does."""
    assert _quarter_log2(ratio) == exponent


def test_quarter_log2_agrees_with_the_logarithm():
    rng = np.random.default_rng(0)
    ratios = 2.0 ** rng.uniform(-200, 200, 20000)
    assert [_quarter_log2(r) for r in ratios] == [round(0.25 * float(np.log2(r))) for r in ratios]
