"""Positive-real test of the link admittance: exact verdicts against hand-made and paper loops."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import mpmath
import numpy as np
import pytest

from sea_hinf.analysis.passivity import (
    SIGN_TOLERANCE,
    assess_passivity,
    driving_point_admittance,
    golden_minimum,
)
from sea_hinf.loop import evaluate_controller
from sea_hinf.lti import Lti
from sea_hinf.pipeline import design_baseline
from tests.conftest import paper_design, paper_spec


def admittance(num: list[float], den: list[float]) -> Lti:
    """A SISO F_ext -> link_velocity system in controllable canonical form."""
    den = np.asarray(den, float) / den[0]
    num = np.concatenate([np.zeros(len(den) - len(num)), num]) / 1.0
    n = len(den) - 1
    A = np.zeros((n, n))
    A[0] = -den[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.eye(n)[:, :1]
    d = num[0]
    C = (num[1:] - d * den[1:])[None, :]
    return Lti(A, B, C, np.array([[d]]), ("F_ext",), ("link_velocity",))


def test_first_order_lag_is_passive():
    result = assess_passivity(admittance([1.0], [1.0, 1.0]))  # Re = 1/(1 + w^2) > 0
    assert result.passive and result.stable
    assert result.crossings == ()
    assert result.min_real >= 0


def test_right_half_plane_zero_crossing_is_found_exactly():
    # Y = (1 - s/4)/(s + 1): Re Y(jw) = (1 - w^2/4)/(1 + w^2), negative beyond w = 2 rad/s.
    result = assess_passivity(admittance([-0.25, 1.0], [1.0, 1.0]))
    assert not result.passive and result.stable
    assert result.crossings == pytest.approx((2.0,), rel=1e-9)
    low, high = result.negative_bands[0]
    assert low == pytest.approx(2.0, rel=1e-9) and high > result.omega[-1]  # to infinity
    assert result.min_real == pytest.approx(-0.25, rel=1e-2)  # approached as w -> inf


def test_unstable_loop_is_not_passive():
    result = assess_passivity(admittance([1.0], [1.0, -1.0]))
    assert not result.stable and not result.passive


def test_motor_position_spring_renders_a_passive_network():
    # u = -K theta on the SEA: springs, masses and dampers only, hence passive.
    spec = paper_spec(300)
    gain = np.array([[-2000.0, 0.0]])
    sensors = ("y_motor_position", "y_link_position")
    controller = Lti(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), gain, sensors, ("u",))
    loop = evaluate_controller(spec, controller).loop
    assert loop.is_stable()
    result = assess_passivity(loop)
    assert result.passive
    assert result.min_real == 0.0 and result.at_frequency == 0.0  # no velocity at DC


@pytest.mark.parametrize("k_des", [300, 3000, 4500])
def test_baseline_below_spring_stiffness_is_passive(k_des):
    result = assess_passivity(design_baseline(paper_spec(k_des)).evaluation.loop)
    assert result.passive
    assert result.negative_bands == ()


@pytest.mark.parametrize("k_des", [300, 3000, 4500])
def test_hinf_verdict_agrees_with_a_dense_grid(k_des):
    loop = paper_design(k_des).evaluation.loop
    result = assess_passivity(loop)
    omega = np.logspace(-1, 6, 20000)
    real = driving_point_admittance(loop).freqresp(omega)[:, 0, 0].real
    scale = np.max(np.abs(real))
    negative = omega[real < -1e-9 * scale]
    assert result.passive == (negative.size == 0)
    for w in negative:  # every negative grid point lies in a reported band
        assert any(lo <= w <= hi for lo, hi in result.negative_bands)
    assert result.min_real <= real.min() + 1e-9 * scale
    for w in result.crossings:  # the crossings are zeros of Re Y
        value = driving_point_admittance(loop).freqresp(np.array([w]))[0, 0, 0].real
        assert abs(value) < 1e-6 * scale


def test_design_analysis_carries_both_verdicts():
    design = paper_design(3000)
    direct = assess_passivity(design.evaluation.loop)
    assert design.analysis.safety.passivity.passive == direct.passive
    assert design.analysis.safety.passivity.min_real == pytest.approx(direct.min_real, rel=1e-9)
    assert design.analysis.baseline_safety is not None
    assert design.analysis.baseline_safety.passivity.passive


# --- Exact verdicts against a dense-grid oracle with exact rational evaluation -------------

QUOTED = (
    [1.0, 936.4361296673999],
    [1.0, 8040.65486200152, 9760524.353629895, 2499664066.5421658, 5181686999.690233],
)


def even_odd(coefficients: list[Fraction]) -> tuple[list[Fraction], list[Fraction]]:
    """Real and imaginary parts of p(jw) as ascending polynomials in w (exact)."""
    ascending = coefficients[::-1]
    real = [c * (-1) ** (k // 2) if k % 2 == 0 else Fraction(0) for k, c in enumerate(ascending)]
    imag = [c * (-1) ** (k // 2) if k % 2 else Fraction(0) for k, c in enumerate(ascending)]
    return real, imag


def multiply(p: list[Fraction], q: list[Fraction]) -> list[Fraction]:
    out = [Fraction(0)] * (len(p) + len(q) - 1)
    for i, a in enumerate(p):
        for j, b in enumerate(q):
            out[i + j] += a * b
    return out


def popov_polynomial(num: list[float], den: list[float]) -> list[Fraction]:
    """``Re N(jw) conj(D(jw))`` exactly, ascending in w: the sign of Re Y(jw)."""
    (nr, ni), (dr, di) = (even_odd([Fraction(c) for c in p]) for p in (num, den))
    a, b = multiply(nr, dr), multiply(ni, di)
    size = max(len(a), len(b))
    return [(a + [0] * size)[k] + (b + [0] * size)[k] for k in range(size)]


def oracle_passive(num: list[float], den: list[float]) -> bool:
    """Re Y >= 0 on a dense log grid (exact where marginal) and at w -> infinity."""
    poles = np.abs(np.roots(den))
    omega = np.logspace(np.log10(poles.min()) - 4, np.log10(poles.max()) + 4, 200_000)
    value = np.polyval(num, 1j * omega) * np.conj(np.polyval(den, 1j * omega))
    relative = value.real / np.abs(value)
    if np.any(relative < -1e-6):
        return False
    exact = popov_polynomial(num, den)
    for w in omega[np.abs(relative) <= 1e-6]:
        x = Fraction(float(w))
        if sum(c * x**k for k, c in enumerate(exact)) < 0:
            return False
    leading = next((c for c in reversed(exact) if c != 0), Fraction(0))
    return leading >= 0


def random_admittance(rng: np.random.Generator) -> tuple[list[float], list[float]]:
    """A stable SISO Y: poles 1 to 1e4 rad/s, relative degree 0 to 3, zeros either side."""
    n = int(rng.integers(1, 6))
    poles = []
    while len(poles) < n:
        wn = 10 ** rng.uniform(0, 4)
        if n - len(poles) >= 2 and rng.random() < 0.5:
            zeta = rng.uniform(0.02, 0.9)
            poles += [
                wn * (-zeta + 1j * np.sqrt(1 - zeta**2)),
                wn * (-zeta - 1j * np.sqrt(1 - zeta**2)),
            ]
        else:
            poles.append(-wn)
    degree = max(0, n - int(rng.choice([0, 1, 1, 2, 3])))
    zeros = -(10 ** rng.uniform(0, 4, degree)) * rng.choice([1, 1, 1, -1], degree)
    den = np.real(np.poly(poles)).tolist()
    num = (np.atleast_1d(np.real(np.poly(zeros))) * 10 ** rng.uniform(-2, 2)).tolist()
    return num, den


def check_verdict(num: list[float], den: list[float]) -> None:
    result = assess_passivity(admittance(num, den))
    assert result.passive == oracle_passive(num, den), (num, den, result.crossings)
    if not result.passive:
        assert result.negative_bands or result.crossings == () or not result.stable


def test_quoted_relative_degree_three_admittance_is_not_passive():
    """Re Y < 0 from 27 rad/s up; was passive=True with a spurious crossing at 2.34e10."""
    result = assess_passivity(admittance(*QUOTED))
    assert not oracle_passive(*QUOTED)
    assert not result.passive and result.stable
    assert result.crossings == pytest.approx((27.0213203,), rel=1e-6)
    assert result.negative_bands[0][0] == pytest.approx(27.0213203, rel=1e-6)
    assert result.min_real < 0


@pytest.mark.parametrize("seed", range(30))
def test_verdict_agrees_with_a_dense_exact_oracle(seed):
    check_verdict(*random_admittance(np.random.default_rng(seed)))


@pytest.mark.oracle
@pytest.mark.parametrize("seed", range(1000, 1300))
def test_verdict_agrees_with_a_dense_exact_oracle_oracle(seed):
    check_verdict(*random_admittance(np.random.default_rng(seed)))


@pytest.mark.parametrize(
    ("function", "low", "high"),
    [(lambda w: (np.log(w) - 2.0) ** 2, 1.0, 100.0), (lambda w: -w / (1 + w**2), 1e-2, 1e3),
     (lambda w: np.cos(np.log(w)), 1.0, 50.0)],
)  # fmt: skip
def test_golden_search_matches_scipy_bounded_minimizer(function, low, high):
    from scipy.optimize import minimize_scalar

    w, value = golden_minimum(function, low, high)
    ref = minimize_scalar(lambda x: function(np.exp(x)), bounds=(np.log(low), np.log(high)),
                          method="bounded", options={"xatol": 1e-12})  # fmt: skip
    assert np.log(w) == pytest.approx(ref.x, abs=1e-6)
    assert value == pytest.approx(ref.fun, abs=1e-12)


@pytest.mark.parametrize("n", [3, 15, 29])  # 29: the pencil of a 14-state loop
def test_ggev_workspace_depends_on_the_order_alone(n):
    """The cached xGGEV workspace is what scipy's query gives for any pencil of that order."""
    from scipy.linalg import lapack

    from sea_hinf.analysis.passivity import _ggev_workspace

    rng = np.random.default_rng(n)
    for _ in range(3):
        a = rng.normal(size=(n, n)) * 10.0 ** rng.uniform(-6, 6)
        b = np.diag((rng.random(n) > 0.3).astype(float))
        assert _ggev_workspace(n) == int(lapack.dggev(a, b, lwork=-1)[-2][0].real)


def narrow_dip(depth: float, damping: float) -> Lti:
    """``1/(s + 1) + k s/(s^2 + 2 z w0 s + w0^2)``, w0 = 100 rad/s, with ``k`` chosen so that
    ``Re Y(j w0) = -depth / (1 + w0^2)``: a negative band about ``w0 z sqrt(depth)`` wide."""
    w0 = 100.0
    k = -2 * damping * w0 * (1 + depth) / (1 + w0**2)
    resonance = [1.0, 2 * damping * w0, w0**2]
    num = np.polyadd(resonance, np.polymul([k, 0.0], [1.0, 1.0]))
    return admittance(list(num), list(np.polymul([1.0, 1.0], resonance)))


def load_admittance(name: str) -> Lti:
    """An admittance F_ext -> link velocity kept in ``tests/data/`` (A, B, C, D arrays)."""
    data = np.load(Path(__file__).parent / "data" / name)
    return Lti(data["A"], data["B"], data["C"], data["D"], ("F_ext",), ("link_velocity",))


def test_close_crossings_are_kept_apart():
    """Two crossings 6e-7 apart (relative) were merged as one touching zero."""
    Y = narrow_dip(1e-5, 1e-4)
    result = assess_passivity(Y)
    # Oracle: a dense grid over the band (1 urad/s steps).
    response = Y.freqresp(np.linspace(99.99, 100.01, 20001))[:, 0, 0]
    assert np.min(response.real / np.abs(response)) < -1e-8  # the grid sees a violation
    assert not result.passive and result.negative_bands


def test_a_badly_scaled_admittance_is_judged_on_accurate_values():
    """The admittance of a 56-state passive design (A's entries from 1 to 5e9), evaluated
    without balancing, had Re Y down to -3.1e-7 |Y| in 580.7-583.4 and 970-981 rad/s and was
    called not passive. Its 30-digit values (tests/test_lti.py) are positive there; its least,
    -8.5e-10 |Y| at 1821 rad/s, is within the test's tolerance."""
    Y = load_admittance("badly_scaled_admittance.npz")
    result = assess_passivity(Y)
    assert result.passive and not result.negative_bands
    omega = np.linspace(1800.0, 1845.0, 451)
    response = Y.freqresp(omega)[:, 0, 0]
    ratio = response.real / np.abs(response)
    assert -SIGN_TOLERANCE < ratio.min() < 0.0  # the dip at 1821 rad/s, within tolerance
    assert omega[np.argmin(ratio)] == pytest.approx(1821.0, abs=0.5)


def test_a_close_pair_the_pencil_moves_off_the_axis_is_found():
    """Issue 26: a 56-state ``passive: true`` design called positive real. Its band 241.05
    to 241.50 rad/s (Re Y down to -1.6e-3 |Y|) came out of the pencil as the quartet
    +-3.7 +- 241.3j, beyond any on-axis tolerance; sampling around every zero finds it."""
    Y = load_admittance("false_passive_admittance.npz")
    result = assess_passivity(Y)
    assert not result.passive and result.stable
    (low, high), *_ = result.negative_bands
    assert 241.0 < low < 241.27 < high < 241.6
    # Oracle: 30-digit arithmetic at the reported minimum (the modal form is too
    # ill-conditioned here: eigenvectors of condition 3e8, 1 % off).
    with mpmath.workdps(30):
        shifted = mpmath.matrix((1j * result.at_frequency * np.eye(Y.order) - Y.A).tolist())
        exact = (
            mpmath.matrix(Y.C.tolist()) * mpmath.lu_solve(shifted, mpmath.matrix(Y.B.tolist()))
        )[0]
    assert float(mpmath.re(exact)) == pytest.approx(result.min_real, rel=1e-4)
    assert float(mpmath.re(exact)) < -1e-3 * float(abs(exact))
