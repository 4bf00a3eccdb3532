"""Balanced truncation: exact at full order, within its error bound, unstable parts kept,
Hankel singular values as accurate as a 60-digit oracle whatever the state scaling, and a
verdict on the loop the selected controller closes."""

from __future__ import annotations

import json
import warnings
from functools import cache

import numpy as np
import pytest
from scipy import linalg

from sea_hinf.analysis.reduction import (
    assess_reduction,
    check_reduction,
    deployment_failure,
    hankel_singular_values,
    reduce_controller,
)
from sea_hinf.at_rate import synthesize_at
from sea_hinf.errors import DeploymentError
from sea_hinf.loading import spec_from_data
from sea_hinf.loop import close_physical_loop
from sea_hinf.lti import Lti
from sea_hinf.outputs.controller_files import read_controller
from sea_hinf.pipeline import design, write_design
from sea_hinf.plant import build_generalized_plant
from sea_hinf.sampled_plant import SampledLti, as_sampled, sample_sea, sampled_loop_matrices
from sea_hinf.synthesis import hinf_norm
from tests.conftest import paper_design, spec_with

GUARD_SEEDS = range(8)
"""Seeds checked in make test (all but seed 3 broke the old full-Gramian route)."""
ORACLE_SEEDS = range(8, 60)


def difference(a: Lti, b: Lti) -> Lti:
    """Return a - b as one state-space system."""
    return Lti(
        linalg.block_diag(a.A, b.A), np.vstack([a.B, b.B]), np.hstack([a.C, -b.C]), a.D - b.D
    )


def assess(k_des: int, **options):
    design = paper_design(k_des)
    return assess_reduction(design.spec, design.plant, design.controller, **options)


def scaled_family(seed: int) -> tuple[Lti, Lti]:
    """Return a well-conditioned stable system and the same one with states in odd units.

    The second is ``diag(t)^-1`` similar to the first (t spans 1e-4 to 1e4, as metres beside
    gains of 1e7 N/m do): same transfer function, same Hankel singular values.
    """
    rng = np.random.default_rng(seed)
    n, m, p = int(rng.integers(3, 8)), int(rng.integers(1, 3)), int(rng.integers(1, 3))
    Q = linalg.qr(rng.normal(size=(n, n)))[0]
    poles = np.diag(-np.logspace(0, 4, n) * rng.uniform(0.5, 2, n))
    A = Q @ (poles + np.triu(rng.normal(size=(n, n)), 1)) @ Q.T
    good = Lti(A, rng.normal(size=(n, m)), rng.normal(size=(p, n)), rng.normal(size=(p, m)))
    t = 10 ** rng.uniform(-4, 4, n)
    bad = Lti(A / t[:, None] * t, good.B / t[:, None], good.C * t, good.D)
    return good, bad


def textbook_truncation(system: Lti, order: int) -> Lti:
    """Balanced truncation from full Gramians (fine on a well-conditioned realization)."""
    P = linalg.solve_continuous_lyapunov(system.A, -system.B @ system.B.T)
    Q = linalg.solve_continuous_lyapunov(system.A.T, -system.C.T @ system.C)
    Lc, Lo = linalg.cholesky(P, lower=True), linalg.cholesky(Q, lower=True)
    U, s, Vt = linalg.svd(Lo.T @ Lc)
    scale = 1 / np.sqrt(s[:order])
    T, Ti = Lc @ Vt[:order].T * scale, (U[:, :order] * scale).T @ Lo.T
    return Lti(Ti @ system.A @ T, Ti @ system.B, system.C @ T, system.D)


def response(system: Lti, omega: np.ndarray) -> np.ndarray:
    """Return the frequency response, shape (len(omega), p, m), in one batched solve."""
    resolvent = 1j * omega[:, None, None] * np.eye(system.order) - system.A
    return system.C @ np.linalg.solve(resolvent, system.B.astype(complex)) + system.D


def check_scaled_system(seed: int) -> None:
    good, bad = scaled_family(seed)
    assert good.is_stable()
    sigma = hankel_singular_values(bad)
    assert sigma == pytest.approx(hankel_singular_values(good), rel=1e-9)
    omega = np.logspace(-1, 6, 60)
    for r in range(1, bad.order):
        reduced = reduce_controller(bad, r)
        assert reduced.order == r
        # The true error, on the well-conditioned realization: at most the bound.
        assert hinf_norm(difference(good, reduced)) <= 2 * np.sum(sigma[r:]) * (1 + 1e-6)
        expected = response(textbook_truncation(good, r), omega)
        scale = np.max(np.abs(response(good, omega)))
        assert np.max(np.abs(response(reduced, omega) - expected)) <= 1e-8 * scale


def test_reduction_to_full_order_changes_nothing():
    design = paper_design(3000)
    result = assess(3000, order=design.controller.order)
    selected = result.selected
    assert selected.order == design.controller.order
    assert selected.controller is design.controller
    assert selected.norm == pytest.approx(design.synthesis.norm, rel=1e-9)
    assert selected.metrics == design.evaluation.metrics
    assert selected.error_bound == 0.0


@pytest.mark.parametrize("k_des", [300, 4500])
def test_truncation_error_within_twice_the_discarded_hankel_values(k_des):
    controller = paper_design(k_des).controller
    for row in assess(k_des, order=1).orders[:-1]:
        actual = hinf_norm(difference(controller, row.controller))
        assert actual <= row.error_bound * (1 + 1e-6)
        assert row.controller.order == row.order


@pytest.mark.parametrize("seed", GUARD_SEEDS)
def test_badly_scaled_states_change_neither_hankel_values_nor_reduction(seed):
    check_scaled_system(seed)


@pytest.mark.oracle
@pytest.mark.parametrize("seed", ORACLE_SEEDS)
def test_badly_scaled_family_oracle(seed):
    check_scaled_system(seed)


def oracle_hankel_values(system: Lti, digits: int = 60) -> np.ndarray:
    """Hankel singular values from Gramians solved (Kronecker form) with ``digits`` digits."""
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = digits
    n = system.order
    A = mp.matrix(system.A.tolist())

    def gramian(M, W):  # M X + X M^T = -W, row-major vec(X)
        K = mp.zeros(n * n, n * n)
        for i in range(n):
            for j in range(n):
                for k in range(n):
                    K[i * n + j, k * n + j] += M[i, k]
                    K[i * n + j, i * n + k] += M[j, k]
        x = mp.lu_solve(K, mp.matrix([-W[i, j] for i in range(n) for j in range(n)]))
        return mp.matrix([[x[i * n + j] for j in range(n)] for i in range(n)])

    B, C = mp.matrix(system.B.tolist()), mp.matrix(system.C.tolist())
    P, Q = gramian(A, B * B.T), gramian(A.T, C.T * C)
    L = mp.cholesky((P + P.T) / 2)
    values = mp.eigsy((L.T * Q * L + (L.T * Q * L).T) / 2)[0]
    return np.sort([float(mp.sqrt(v)) for v in values])[::-1]


def test_hankel_values_match_extended_precision():
    for seed in (1, 6):  # fifth-order systems, the oracle's Kronecker form is 25 x 25
        system = scaled_family(seed)[1]
        expected = oracle_hankel_values(system)
        assert hankel_singular_values(system) == pytest.approx(expected, rel=1e-9)


@pytest.mark.oracle
@pytest.mark.parametrize("seed", [*ORACLE_SEEDS, "k3000"])
def test_hankel_values_oracle(seed):
    system = paper_design(3000).controller if seed == "k3000" else scaled_family(seed)[1]
    assert hankel_singular_values(system) == pytest.approx(oracle_hankel_values(system), 1e-9)


def test_tolerance_selects_the_smallest_order_within_it():
    result = assess(300, tolerance=10.0)
    assert result.selected.norm_ratio <= 10.0
    for row in result.orders:
        if row.order < result.selected.order:
            assert row.norm_ratio is None or row.norm_ratio > 10.0
    assert all(row.stable == (row.metrics is not None) for row in result.orders)


def test_verdict_is_the_physical_loop_and_an_unstable_order_is_never_selected():
    design = paper_design(3000)
    result = assess(3000, tolerance=1e6)
    for row in result.orders:
        physical = close_physical_loop(design.spec, row.controller)
        assert row.stable == physical.is_stable()
        assert row.growth_rate >= np.max(physical.poles().real) - 1e-9
    assert result.selected.stable and deployment_failure(result) is None
    assert min(row.order for row in result.orders if row.stable) == result.selected.order


@pytest.mark.parametrize(
    ("order", "message"),
    [
        (1, "order 1 destabilizes the closed loop (pole with real part +554.8 1/s)"),
        (3, "order 3 destabilizes"),
        (4, None),
        (7, None),
    ],
)
def test_deployment_failure_names_an_unstable_selected_order(order, message):
    failure = deployment_failure(assess(3000, order=order))
    if message is None:
        assert failure is None
    else:
        assert message in failure and "stable orders: 4, 5, 6, 7" in failure


def test_unstable_part_is_kept_whole():
    stable = paper_design(300).controller
    # Add an antistable first-order term 50/(s - 20) from the first measurement.
    A = linalg.block_diag(stable.A, [[20.0]])
    B = np.vstack([stable.B, [[1.0, 0.0]]])
    C = np.hstack([stable.C, [[50.0]]])
    controller = Lti(A, B, C, stable.D, stable.inputs, stable.outputs)
    sigma = hankel_singular_values(controller)
    assert sigma == pytest.approx(hankel_singular_values(stable), rel=1e-9)
    reduced = reduce_controller(controller, 4)
    assert reduced.order == 4
    assert np.min(np.abs(reduced.poles() - 20.0)) < 1e-8
    # The kept part is exact: K - K_r is the stable part's truncation error alone.
    antistable = Lti(np.array([[20.0]]), B[-1:], C[:, -1:], 0 * stable.D)
    omega = np.logspace(0, 5, 50)
    error = response(controller, omega) - response(reduced, omega)
    truncated = response(stable, omega) + response(antistable, omega) - response(reduced, omega)
    assert np.allclose(error, truncated, rtol=1e-8, atol=0)
    assert np.max(np.linalg.norm(error, 2, axis=(1, 2))) <= 2 * np.sum(sigma[3:])
    with pytest.raises(ValueError, match="unstable poles"):
        reduce_controller(controller, 0)


def test_an_order_below_the_unstable_poles_is_a_typed_refusal():
    """reduce_to below a controller's unstable poles: the design fails with the reason and
    the smallest reachable order (it was a ValueError, exit 3, found by random specs)."""
    stable = paper_design(300).controller
    A = linalg.block_diag(stable.A, [[20.0]], [[30.0]])  # two antistable first-order terms
    B = np.vstack([stable.B, [[1.0, 0.0]], [[0.0, 1.0]]])
    C = np.hstack([stable.C, [[50.0, 40.0]]])
    controller = Lti(A, B, C, stable.D, stable.inputs, stable.outputs)
    spec = paper_design(300).spec
    plant = build_generalized_plant(spec)
    with pytest.raises(DeploymentError, match=r"cannot be reduced to order 1: it has 2 unstable"
                       r" poles.*smallest order is 2") as refusal:  # fmt: skip
        assess_reduction(spec, plant, controller, order=1)
    assert "reduce_to to 2 or more" in refusal.value.hint


@cache
def sampled_reduction(order: int | None = None, tolerance: float | None = None):
    """The paper's k_des 3000 N/m design made at 1 kHz, one sample late, and its reduction."""
    spec = spec_with(3000, implementation={"control_rate_hz": 1000, "computation_delay": 1})
    plant, result, _ = synthesize_at(spec, 1000.0)
    return spec, plant, result, assess_reduction(spec, plant, result.controller, order,
                                                 tolerance, delay=1)  # fmt: skip


def test_a_discrete_controllers_hankel_values_are_its_discrete_gramians():
    """Discrete time: sqrt(eig(P Q)) of the Stein equations A P A^T - P + B B^T = 0 (and Q),
    not the continuous Lyapunov ones; the reduced controller stays discrete."""
    _, _, result, reduction = sampled_reduction(tolerance=1.05)
    K = result.controller
    P = linalg.solve_discrete_lyapunov(K.A, K.B @ K.B.T)
    Q = linalg.solve_discrete_lyapunov(K.A.T, K.C.T @ K.C)
    hsv = np.sort(np.sqrt(np.abs(np.linalg.eigvals(P @ Q))))[::-1]
    found = np.array(reduction.hankel_singular_values)
    # formed directly, the Gramians lose digits on the small values (80.3910 for 80.3923)
    assert np.allclose(found[:7], hsv[:7], rtol=5e-5)
    selected = reduction.selected.controller
    assert isinstance(selected, SampledLti) and selected.sample_time == 1e-3


@pytest.mark.parametrize("order", [4, 6])
def test_a_sampled_reduction_is_verified_in_the_loop_that_runs(order):
    """Each order's verdict, norm and step against the loop closed by hand: the sampled
    SEA's spectral radius with the delay, the largest singular value of the sampled
    generalized loop on 20,000 points of the unit circle, and the commanded force at the
    samples (held between them, so its peak is the step's)."""
    spec, plant, _, reduction = sampled_reduction(order=order)
    row = reduction.selected
    assert row.order == order and row.stable
    A, B, C = sampled_loop_matrices(sample_sea(spec, row.controller.inputs, 1e-3, 1),
                                    row.controller)  # fmt: skip
    assert np.max(np.abs(np.linalg.eigvals(A))) < 1
    loop = as_sampled(plant.close(row.controller), 1e-3)
    omega = np.linspace(0, np.pi / 1e-3, 20_000)
    grid = max(np.linalg.norm(g, 2) for g in loop.freqresp(omega))
    assert grid <= row.norm * (1 + 1e-6) and grid >= 0.99 * row.norm
    force, x = [], np.zeros(A.shape[0])
    for _ in range(int(spec.simulation.duration / 1e-3)):
        force.append(float(C[1] @ x))
        x = A @ x + B[:, 0] * spec.simulation.step
    assert row.metrics.peak_force == pytest.approx(max(map(abs, force)), rel=1e-9)


def test_an_unstable_sampled_order_is_refused_with_the_stable_ones():
    with pytest.raises(DeploymentError, match=r"order 3 destabilizes .*stable orders: 4, 5, 6"):
        check_reduction(sampled_reduction(order=3)[3])


DIVERGING_ORDER = {
    "name": "diverging-order",
    "actuator": {"spring_stiffness": 2886.18, "link_damping": 0.0, "motor_damping": 1.60931,
                 "link_mass": 1.68716, "motor_mass": 0.290953, "max_force": 123.057},
    "target": {"mass": 3.22645, "damping": 59.9068, "stiffness": 3680.06},
    "weights": {"sense": ["motor_position"]},
    "implementation": {"control_rate_hz": 20000.0, "computation_delay": 2, "design": "sampled",
                       "discretization": "zoh", "reduce_to": 2},
}  # fmt: skip
"""Found by random specs: its order-2 controller's loop grows at 3.5e3 1/s, and the step of
that loop (before it was refused) overflowed with numpy's warnings on the terminal."""


def test_an_unstable_order_is_refused_without_numpy_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning would raise here instead
        with pytest.raises(DeploymentError, match=r"order 2 destabilizes .*stable orders"):
            design(spec_from_data(DIVERGING_ORDER))


def test_synth_runs_the_reduced_sampled_controller(tmp_path):
    """design: sampled with reduction_tolerance (it was refused): every analysis at the rate
    is of the controller that runs, written as reduced_controller.json and controller.h."""
    from sea_hinf.analysis.rate_coupling import assess_rate_coupling
    from sea_hinf.analysis.safety import environment_class

    impl = {"control_rate_hz": 1000, "computation_delay": 1, "design": "sampled",
            "reduce_to": 6, "c_header": True}  # fmt: skip
    d = design(spec_with(3000, implementation=impl))
    K = d.rate_reduction.selected.controller
    assert K.order == 6 and d.synthesis.controller.order == 8
    again = assess_rate_coupling(d.spec, K, 1e-3, 1, environment_class(d.spec.environment))
    assert (
        again.radius == d.running.coupling.radius and again.unstable == d.running.coupling.unstable
    )
    folder = write_design(d, tmp_path, plots=False)
    written = read_controller(folder / "reduced_controller.json")
    assert written.order == 6 and written.sample_time == 1e-3
    assert "#define SEAHINF_N 6" in (folder / "controller.h").read_text()
    report = json.loads((folder / "report.json").read_text())
    assert report["reduction_at_rate"]["selected_order"] == 6
    assert report["reduction_at_rate"]["orders"][-1]["required_loop_rate"] is None
    assert "reduced_controller.json" in report["controller"]["files"]
    from sea_hinf.cli.design import summary_line

    row = d.rate_reduction.selected  # the CLI's line gives the loop that runs as well
    assert f"as it runs, reduced to order 6: max tracking error " \
           f"{row.metrics.max_tracking_error * 100:.2f} %" in summary_line(d)  # fmt: skip
