"""The sampled generalized plant against the ZOH equations and the delay derived by hand."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import linalg

from sea_hinf.lti import Lti
from sea_hinf.plant import build_generalized_plant
from sea_hinf.sampled_plant import (
    NEAR_CIRCLE,
    as_sampled,
    bound_spectral_radii,
    bound_spectral_radius,
    build_sampled_plant,
)
from sea_hinf.synthesis.norms import is_schur_stable
from tests.conftest import (
    coupled_circle_pair,
    in_unimodular_coordinates,
    is_exactly_schur,
    paper_spec,
)

RATE = 1000.0


def simulate(system, inputs: np.ndarray) -> np.ndarray:
    """Outputs of ``x[k+1] = A x + B w``, ``y = C x + D w`` from rest (rows: samples)."""
    x = np.zeros(system.order)
    out = []
    for w in inputs:
        out.append(system.C @ x + system.D @ w)
        x = system.A @ x + system.B @ w
    return np.array(out)


def hand_sampled(k_des: int, delay: int, inputs: np.ndarray) -> np.ndarray:
    """The same loop by hand: ``expm([[A, B], [0, 0]] T)``, u applied ``delay`` samples late.

    z_u reads the commanded force, everything else the applied one.
    """
    P = build_generalized_plant(paper_spec(k_des)).system
    n, m = P.A.shape[0], P.B.shape[1]
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = P.A / RATE, P.B / RATE
    E = linalg.expm(block)
    Phi, Gamma = E[:n, :n], E[:n, n:]
    u_col, zu_row = P.inputs.index("u"), P.outputs.index("z_u")
    x = np.zeros(n)
    out = []
    for k, w in enumerate(inputs):
        applied = w.copy()
        applied[u_col] = inputs[k - delay, u_col] if k >= delay else 0.0
        y = P.C @ x + P.D @ applied
        y[zu_row] = P.D[zu_row] @ w  # the control weight sees the commanded force
        out.append(y)
        x = Phi @ x + Gamma @ applied
    return np.array(out)


@pytest.mark.parametrize(("k_des", "delay"), [(3000, 0), (3000, 1), (4500, 3)])
def test_sampled_plant_matches_hand_derived_zoh(k_des, delay):
    plant = build_sampled_plant(paper_spec(k_des), RATE, delay)
    inputs = np.random.default_rng(k_des + delay).normal(size=(60, len(plant.system.inputs)))
    expected = hand_sampled(k_des, delay, inputs)
    got = simulate(plant.system, inputs)
    assert np.allclose(got, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    assert plant.system.order == 7 + delay


def test_one_sample_delay_shifts_the_applied_force_by_one_sample():
    """u_applied[k+1] = u[k]: with the delay, the motor force's effect is one sample late."""
    spec = paper_spec(300)
    direct, delayed = (build_sampled_plant(spec, RATE, d).system for d in (0, 1))
    inputs = np.zeros((40, len(direct.inputs)))
    inputs[:, direct.inputs.index("u")] = np.random.default_rng(1).normal(size=40)
    y0, y1 = simulate(direct, inputs), simulate(delayed, inputs)
    zu = direct.outputs.index("z_u")
    others = [i for i in range(len(direct.outputs)) if i != zu]
    assert np.allclose(y1[1:, others], y0[:-1, others], rtol=1e-12, atol=1e-300)
    assert np.all(y1[0, others] == 0.0)
    assert np.array_equal(y1[:, zu], y0[:, zu])
    assert np.abs(y0[:, others]).max() > 0


def exact_spectrum(rng: np.random.Generator, scale: float) -> tuple[np.ndarray, float]:
    """A matrix whose eigenvalues are known exactly in floating point, and its radius.

    A cyclic permutation times ``scale`` (roots of unity: on the circle for ``scale = 1``)
    and a diagonal of dyadic values inside it, coupled by small integers, in coordinates of
    a random unimodular integer matrix. Every product is exact (dyadic ``scale``, integers
    below 2^20), so the floating-point matrix has exactly this spectrum: an oracle that
    owes nothing to an eigenvalue solver.
    """
    n = int(rng.integers(4, 10))
    p = int(rng.integers(2, n - 1))
    A = np.zeros((n, n))
    A[:p, :p] = scale * np.roll(np.eye(p), 1, axis=0)
    A[p:, p:] = np.diag(rng.choice([0.0, 0.5, -0.25, 0.75], n - p))
    A[:p, p:] = rng.integers(-3, 4, (p, n - p))
    return in_unimodular_coordinates(rng, A, 12, 2), max(scale, 0.75)


def test_a_radius_exactly_one_is_never_stable_on_seeded_exact_spectra():
    """Every discrete verdict reads :func:`bound_spectral_radii`. On 200 matrices whose
    spectral radius is exactly 1 (the oracle: :func:`exact_spectrum`), none is stable; the
    radius computed plainly fell below 1 on 35 of them, each a verdict
    resting on rounding. The same matrices with the circle scaled by 1 - 2^-10 are stable,
    their radius within 1e-9 of the exact one."""
    fooled = 0
    for seed in range(200):
        on_circle, _ = exact_spectrum(np.random.default_rng(seed), 1.0)
        fooled += int(np.max(np.abs(np.linalg.eigvals(on_circle))) < 1.0)
        system = as_sampled(Lti(on_circle, np.zeros((len(on_circle), 0)),
                                np.zeros((0, len(on_circle))), np.zeros((0, 0))), 1e-3)  # fmt: skip
        assert bound_spectral_radii(on_circle) >= 1.0
        assert not system.is_stable() and not is_schur_stable(system)
        inside, radius = exact_spectrum(np.random.default_rng(seed), 1.0 - 2.0**-10)
        assert abs(float(bound_spectral_radii(inside)) - radius) < 1e-9
    assert fooled > 20  # the family does reach the case the bound is for


@pytest.mark.parametrize("coupling", [2.0**14, 2.0**16])
def test_a_pole_on_the_circle_computed_far_inside_it_is_never_stable(coupling):
    """Coupled harder, a pair on the circle is computed more than ``NEAR_CIRCLE`` inside it
    (12 to 24 of these 200 on six BLAS kernels), where the batch rule takes radii as certain
    and called them stable. A verdict on one loop (:func:`bound_spectral_radius`) bounds
    every eigenvalue and asks the exact Schur test: none is stable. With the pair at the
    twin's radius, every one computed farther than ``NEAR_CIRCLE`` inside is stable at its
    computed radius (the exact test confirms it; nearer, the batch rule's first-order doubt
    stands)."""
    far = confirmed = 0
    for seed in range(200):
        on_circle = coupled_circle_pair(np.random.default_rng(seed), 1.0, coupling)
        radius = np.max(np.abs(np.linalg.eigvals(on_circle)))
        far += int(radius < 1.0 - NEAR_CIRCLE)
        system = as_sampled(Lti(on_circle, np.zeros((len(on_circle), 0)),
                                np.zeros((0, len(on_circle))), np.zeros((0, 0))), 1e-3)  # fmt: skip
        assert bound_spectral_radius(on_circle) >= 1.0
        assert not system.is_stable() and not is_schur_stable(system)
        inside = coupled_circle_pair(np.random.default_rng(seed), 1.0 - 2.0**-10, coupling)
        computed = np.max(np.abs(np.linalg.eigvals(inside)))
        if computed < 1.0 - NEAR_CIRCLE:
            confirmed += 1
            assert bound_spectral_radius(inside) == computed
    assert far > 5 and confirmed > 120  # past the gate (12 to 24 and 153 to 186 measured)


def test_the_exact_schur_oracle_on_exact_spectra():
    """The tests' exact discrete oracle (:func:`tests.conftest.is_exactly_schur`): none of
    the 200 matrices with radius exactly 1 passes it, all of them scaled by 1 - 2^-10 do, as
    do z = -1 alone (no: on the circle) and an empty matrix (yes)."""
    for seed in range(200):
        assert not is_exactly_schur(exact_spectrum(np.random.default_rng(seed), 1.0)[0])
        assert is_exactly_schur(exact_spectrum(np.random.default_rng(seed), 1.0 - 2.0**-10)[0])
    assert not is_exactly_schur(-np.eye(1)) and is_exactly_schur(np.zeros((0, 0)))
    assert is_exactly_schur(np.diag([0.0, -0.5, 1.0 - 2.0**-52]))
    assert not is_exactly_schur(np.array([[0.0, 1.0], [-1.0, 0.0]]))  # +-j


def test_a_jordan_block_on_the_circle_is_in_doubt_and_stacks_keep_their_shape():
    """A defective eigenvalue at z = 1 (a double integrator) is unstable however its
    coordinates round it. A stack of matrices gives one radius each, those far from the
    circle as computed; a system without states has radius 0."""
    rng = np.random.default_rng(3)
    T = rng.standard_normal((2, 2))
    jordan = T @ np.array([[1.0, 1.0], [0.0, 1.0]]) @ np.linalg.inv(T)
    stack = np.stack([jordan, 0.5 * np.eye(2), np.diag([0.999, -0.2])])
    radii = bound_spectral_radii(stack)
    assert radii.shape == (3,) and radii[0] >= 1.0
    np.testing.assert_allclose(radii[1:], [0.5, 0.999], rtol=1e-14)
    assert bound_spectral_radii(np.zeros((0, 0))) == 0.0


def test_the_growth_rate_knows_its_time_domain():
    """A loop's growth rate is its slowest mode's, 1/s, in either time domain: the largest
    real part of a continuous loop's poles, ``log(radius) / T`` of a sampled one (the
    reduction table reads both alike); a delay line (radius 0) never grows."""

    def states_only(A: np.ndarray) -> Lti:
        return Lti(A, np.zeros((len(A), 0)), np.zeros((0, len(A))), np.zeros((0, 0)))

    continuous = states_only(np.diag([-3.0, -0.5]))
    sampled = as_sampled(states_only(np.diag([0.5, -0.25])), 1e-3)
    assert continuous.growth_rate() == -0.5
    assert sampled.growth_rate() == pytest.approx(np.log(0.5) / 1e-3, rel=1e-14)
    delay_line = as_sampled(states_only(np.eye(2, k=1)), 1e-3)
    assert delay_line.growth_rate() == -np.inf and delay_line.is_stable()
