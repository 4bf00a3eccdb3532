"""The Youla parametrization: stabilizing by construction, affine maps equal to the loops."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from sea_hinf.baseline import BASELINE_SENSORS, build_baseline, compute_gains
from sea_hinf.loop import close_physical_loop
from sea_hinf.plant import build_physical_loop_plant
from sea_hinf.youla import (
    build_affine_maps,
    build_basis,
    build_observer,
    realize_controller,
    youla_parameter,
)
from tests.conftest import ROOT, paper_spec, spec_with

OMEGA = np.geomspace(1e-1, 1e5, 40)


@pytest.mark.parametrize("k_des", [300, 3000])
def test_observer_and_feedback_are_stabilizing(k_des):
    observer = build_observer(paper_spec(k_des))
    for matrix in (
        observer.A - observer.B2 @ observer.feedback,
        observer.A - observer.gain @ observer.C2,
    ):
        assert np.max(np.linalg.eigvals(matrix).real) < 0


@pytest.mark.parametrize("seed", range(3))
def test_affine_maps_equal_the_realized_loop(seed):
    """T_0 + sum q_i T_i is the loop of the realized controller, which is stable."""
    spec = paper_spec(3000)
    observer = build_observer(spec)
    basis = build_basis(observer, np.geomspace(1.0, 1e4, 5))
    coefficients = np.random.default_rng(seed).normal(size=len(basis)) * 1e3
    maps = build_affine_maps(build_physical_loop_plant(spec), observer, basis)
    offset, terms = maps.freqresp(OMEGA, ["link_velocity", "u"], ["F_ext"])
    affine = offset + np.tensordot(coefficients, terms, axes=1)
    loop = close_physical_loop(spec, realize_controller(observer, basis, coefficients))
    assert loop.is_stable()
    exact = loop.select(["link_velocity", "u"], ["F_ext"]).freqresp(OMEGA)
    np.testing.assert_allclose(affine, exact, rtol=1e-6, atol=1e-9 * np.abs(exact).max())


def test_youla_parameter_of_the_baseline_gives_the_baseline_back():
    spec = paper_spec(3000)
    observer = build_observer(spec, BASELINE_SENSORS)
    baseline = build_baseline(compute_gains(spec), spec.sea.spring_stiffness)
    parameter = youla_parameter(observer, baseline)
    assert parameter.is_stable()
    controller = realize_controller(observer, [parameter], np.ones(1))
    loops = [close_physical_loop(spec, k, BASELINE_SENSORS) for k in (baseline, controller)]
    expected, got = (loop.select(["link_velocity"]).freqresp(OMEGA) for loop in loops)
    np.testing.assert_allclose(got, expected, rtol=1e-7)


def test_an_ordinary_synth_does_not_load_the_solver():
    code = "import sys, sea_hinf.pipeline; print('cvxpy' in sys.modules, 'clarabel' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert out.stdout.split() == ["False", "False"], out.stderr


@pytest.mark.parametrize("spring_damping", [10.0, 20.0])
def test_the_observer_of_a_damped_spring_is_the_kalman_filter(spring_damping):
    """Issue 28: with a damper parallel to the spring, the schedule's observer failed
    ("Reordering of (A, B) failed", exit 3). Its gain is checked against the filter for the
    noise covariance diag(noise^2): the fixed point of its own error covariance."""
    from scipy import linalg

    from sea_hinf.plant import build_sea
    from sea_hinf.schedule import REGULATOR_SPEEDUP
    from sea_hinf.youla import OBSERVER_DISTURBANCE

    spec = spec_with(3000, actuator={"spring_damping": spring_damping})
    resonance = np.sqrt(spec.sea.spring_stiffness / spec.sea.motor_mass)
    observer = build_observer(spec, regulator_bandwidth=REGULATOR_SPEEDUP * resonance)
    A, C, L = observer.A, observer.C2, observer.gain
    assert np.max(np.linalg.eigvals(A - L @ C).real) < 0
    # Oracle: a Kalman gain is the fixed point L = P C' R^-1 of the error covariance P of its
    # own filter, P solving the (well-posed, A - LC stable) Lyapunov equation below.
    noise = spec.synthesis.noise_levels(C.shape[0])
    G = build_sea(spec.sea).B * OBSERVER_DISTURBANCE * spec.sea.max_force
    closed = A - L @ C
    P = linalg.solve_continuous_lyapunov(closed, -(G @ G.T + L @ np.diag(noise**2) @ L.T))
    assert np.abs(L - P @ C.T / noise**2).max() <= 1e-6 * np.abs(L).max()
