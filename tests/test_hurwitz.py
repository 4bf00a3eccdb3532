"""The exact Hurwitz and Schur tests: Routh's array on hand-derived polynomials, matrices
whose spectrum is known exactly (no eigenvalue solver in the oracle), and the tests' own
rational Schur oracle."""

import numpy as np
import pytest
from scipy import linalg

from sea_hinf.hurwitz import _routh_positive, is_exactly_hurwitz, is_exactly_schur
from tests.conftest import coupled_circle_pair, in_unimodular_coordinates, rational_charpoly
from tests.conftest import is_exactly_schur as schur_oracle


@pytest.mark.parametrize(
    ("coefficients", "hurwitz"),
    [
        ([1, 1], True),  # s + 1
        ([1, -1], False),  # s - 1
        ([1, 0], False),  # s: a root at 0
        ([1, 3, 3, 1], True),  # (s + 1)^3
        ([1, 1, 1, 1], False),  # (s + 1)(s^2 + 1): +-j on the axis, a zero in the array
        ([1, 0, 1], False),  # s^2 + 1
        ([1, -1, 1], False),  # s^2 - s + 1: a pair in the right half-plane
        ([1, 1, 2, 8], False),  # coefficients positive, yet Routh's column 1, 1, -6, 8
        ([1, 2, 3, 2, 1], True),  # (s^2 + s + 1)^2: a double pair
        ([1, 4, 6, 4, 1], True),  # (s + 1)^4
        ([1, 2, 2, 2, 1], False),  # (s + 1)^2 (s^2 + 1)
        ([1, 15, 85, 225, 274, 120], True),  # (s + 1)(s + 2)(s + 3)(s + 4)(s + 5)
    ],
)
def test_routh_decides_hand_derived_polynomials(coefficients, hurwitz):
    assert _routh_positive(coefficients) is hurwitz


def exact_spectrum(rng: np.random.Generator, shift: float) -> np.ndarray:
    """Rotations ``s +- j w`` (integer ``w``), a Jordan block at ``s`` and dyadic stable
    values, coupled by small integers above the diagonal, in unimodular integer coordinates:
    the floating-point matrix has exactly this spectrum."""
    blocks = [shift * np.eye(2) + w * np.array([[0.0, 1.0], [-1.0, 0.0]])
              for w in rng.integers(1, 9, int(rng.integers(1, 3)))]  # fmt: skip
    blocks += [np.array([[shift, 1.0], [0.0, shift]]), [[-0.25]], [[-3.0]]]
    owner = np.repeat(np.arange(len(blocks)), [len(b) for b in blocks])
    A = linalg.block_diag(*blocks)
    above = owner[:, None] < owner[None, :]  # block upper triangular: the spectrum stays
    A[above] = rng.integers(-2, 3, int(np.sum(above)))
    return in_unimodular_coordinates(rng, A, 8, 1)


def test_exact_spectra_on_and_off_the_axis():
    """On 100 matrices with poles exactly on the axis (and a Jordan block at 0) none is
    Hurwitz; the same with those poles at -2^-6 all are."""
    for seed in range(100):
        assert not is_exactly_hurwitz(exact_spectrum(np.random.default_rng(seed), 0.0))
        assert is_exactly_hurwitz(exact_spectrum(np.random.default_rng(seed), -(2.0**-6)))


@pytest.mark.parametrize(
    ("matrix", "hurwitz"),
    [
        (np.diag([-1e-300, -1e300]), True),  # entries 2000 decades apart: exact all the same
        (np.array([[0.0, 1.0], [-1.0, 0.0]]) * 1e-300, False),  # a tiny rotation, on the axis
        (np.array([[-5e-324, 1.0], [0.0, -1.0]]), True),  # a subnormal entry, still exact
        (np.zeros((2, 2)), False),
        (np.zeros((0, 0)), True),  # no eigenvalue
        (np.array([[-1.0, np.nan], [0.0, -1.0]]), False),
        (np.array([[-1.0, 0.0], [0.0, np.inf]]), False),
    ],
)
def test_edge_matrices(matrix, hurwitz):
    assert is_exactly_hurwitz(matrix) is hurwitz


def test_the_paper_designs_loops_are_exactly_hurwitz(paper_case):
    """The verified closed loop (the generalized plant's) and the SEA's physical loop of each
    paper case, called stable by the rounding-resolved growth rate, pass the exact test."""
    assert paper_case.synthesis.closed_loop.is_stable()
    assert is_exactly_hurwitz(paper_case.synthesis.closed_loop.A)
    assert is_exactly_hurwitz(paper_case.evaluation.loop.A)


def test_the_root_enclosures_agree_with_routh_alone():
    """The certified root enclosures only make the test fast: on 300 seeded random matrices
    (half of them with poles exactly on the axis, the rest near it or far) the answer is
    Routh's array's on the exact rational characteristic polynomial, computed here without
    the power-of-two scaling."""
    rng = np.random.default_rng(11)
    answers = set()
    for seed in range(300):
        shift = [0.0, -(2.0**-30), -(2.0**-6), 2.0**-30][seed % 4]
        A = exact_spectrum(np.random.default_rng(seed), shift) * 2.0 ** int(rng.integers(-20, 21))
        p = rational_charpoly(A)
        expected = _routh_positive([p[k] for k in range(p.degree(), -1, -1)])
        assert is_exactly_hurwitz(A) is expected
        answers.add(expected)
    assert answers == {True, False}


@pytest.mark.parametrize(
    ("matrix", "schur"),
    [
        (np.zeros((3, 3)), True),  # every eigenvalue at 0
        (np.array([[0.0, 1e6], [0.0, 0.0]]), True),  # nilpotent, however large its entry
        (np.zeros((0, 0)), True),
        (-np.eye(1), False),  # z = -1: the mapped polynomial loses its degree
        (np.eye(2), False),
        (np.array([[0.0, 1.0], [-1.0, 0.0]]), False),  # +-j
        (np.diag([0.0, -0.5, 1.0 - 2.0**-52]), True),
        (np.diag([0.0, -0.5, 1.0 + 2.0**-52]), False),
        (np.diag([1e-300, 0.5]), True),  # entries 300 decades apart
        (np.array([[0.5, np.nan], [0.0, 0.5]]), False),
    ],
)
def test_schur_edge_matrices(matrix, schur):
    assert is_exactly_schur(matrix) is schur


def test_the_schur_test_agrees_with_the_rational_oracle():
    """On the coupled circle pairs (exactly on the circle, and 2^-20 inside it, coupled by
    2^8 and 2^14) and on 300 random matrices of up to 11 states, near and across the circle,
    the answer is the tests' oracle's (exact rationals and Routh's array alone)."""
    rng = np.random.default_rng(2)
    answers = set()
    for seed in range(100):
        for radius in (1.0, 1.0 - 2.0**-20):
            for coupling in (2.0**8, 2.0**14):
                A = coupled_circle_pair(np.random.default_rng(seed), radius, coupling)
                assert is_exactly_schur(A) is schur_oracle(A) is (radius < 1.0)
    for _ in range(300):
        n = int(rng.integers(1, 12))
        A = rng.normal(size=(n, n)) / np.sqrt(n) * rng.choice([0.5, 1.0, 1.5])
        answers.add(expected := schur_oracle(A))
        assert is_exactly_schur(A) is expected
        assert expected is bool(np.max(np.abs(np.linalg.eigvals(A))) < 1.0)  # none that close
    assert answers == {True, False}
