"""The SEA and the generalized plant against the equations of motion written out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from sea_hinf.plant import build_generalized_plant, build_sea
from sea_hinf.spec import Spec
from tests.conftest import paper_spec, spec_with


def hand_positions(s: complex, spec, u: float, force: float) -> np.ndarray:
    """Solve the Laplace-domain equations of motion for [theta, q] by hand.

    With the spring's impedance z = k + b_s s (b_s: the damper parallel to it):
    (m_m s^2 + b_m s + z) theta - z q = u ;  -z theta + (m_L s^2 + b_L s + z) q = F_ext
    """
    a = spec.actuator
    z = a.spring_stiffness + a.spring_damping * s
    M = np.array(
        [
            [a.motor_mass * s**2 + a.motor_damping * s + z, -z],
            [-z, a.link_mass * s**2 + a.link_damping * s + z],
        ]
    )
    return np.linalg.solve(M, np.array([u, force], dtype=complex))


def response(system, s: complex) -> np.ndarray:
    return system.C @ np.linalg.solve(s * np.eye(system.order) - system.A, system.B) + system.D


@pytest.mark.parametrize("spring_damping", [0.0, 20.0])
@pytest.mark.parametrize("s", [1j, 30j, 200j, 5 + 1e3j])
def test_sea_matches_equations_of_motion(s, spring_damping):
    spec = spec_with(3000, actuator={"spring_damping": spring_damping})
    G = response(build_sea(spec.sea), s)  # columns: u, F_ext; rows: th, th', q, q'
    for column, (u, f) in enumerate([(1.0, 0.0), (0.0, 1.0)]):
        theta, q = hand_positions(s, spec, u, f)
        expected = np.array([theta, s * theta, q, s * q])
        np.testing.assert_allclose(G[:, column], expected, rtol=1e-9)


def test_sea_matrices_table_one():
    A = build_sea(paper_spec(300).actuator).A
    np.testing.assert_allclose(A[1], [-5500 / 0.45, -10 / 0.45, 5500 / 0.45, 0])
    np.testing.assert_allclose(A[3], [5500 / 0.2, 0, -5500 / 0.2, 0])


@pytest.mark.parametrize("s", [2j, 50j, 700j])
def test_generalized_plant_is_fig4(s):
    spec = paper_spec(4500)
    plant = build_generalized_plant(spec)
    k_des, eps = 4500.0, 1e-6
    G = response(plant.system, s)
    theta_f, q_f = hand_positions(s, spec, 0.0, 1.0)
    theta_u, q_u = hand_positions(s, spec, 1.0, 0.0)
    p_des = 1 / (0.2 * s**2 + 60 * s + 4500)
    w_err = 100 * k_des / (0.1 * s + 1)
    w_u = 1 / 22
    # inputs [w_ext, n_theta, n_q, u]; outputs [z_error, z_u, y_theta, y_q]
    expected = np.array(
        [
            [w_err * (q_f - p_des), 0, 0, w_err * q_u],
            [0, 0, 0, w_u],
            [theta_f, eps, 0, theta_u],
            [q_f, 0, eps, q_u],
        ]
    )
    np.testing.assert_allclose(G, expected, rtol=1e-8, atol=1e-14)


def test_paper_plant_has_order_seven():
    plant = build_generalized_plant(paper_spec(300))
    assert plant.system.order == 7
    assert (plant.n_exogenous, plant.n_performance, plant.n_measurements) == (3, 2, 2)


def test_general_target_and_sensor_names():
    """A third-order target (0.01 (s + 50)(s^2 + 2000), poles on the axis, had passed the
    loader by rounding; this one is stable) and named sensors."""
    spec = spec_with(
        target={"mass": None, "damping": None, "stiffness": None,
                "numerator": [1.0], "denominator": [0.01, 0.5, 20.0, 500.0]},
        weights={"sense": ["motor_position", "spring_deflection"]},
    )  # fmt: skip
    plant = build_generalized_plant(spec)
    assert plant.system.order == 4 + 3 + 1
    assert plant.sensors == ("motor_position", "spring_deflection")
    np.testing.assert_allclose(plant.system.C[-1, :4], [1, 0, -1, 0])


ROTARY = {
    "kind": "rotary", "spring_stiffness": 400.0, "link_inertia": 0.02, "motor_inertia": 3.3e-5,
    "gear_ratio": 100.0, "motor_damping": 1e-4, "link_damping": 0.01, "max_torque": 40.0,
    "spring_damping": 0.5,
}  # fmt: skip


def rotary_spec() -> Spec:
    """The paper's k300 target and weights on a rotary actuator (units aside)."""
    return Spec.model_validate({**paper_spec(300).model_dump(), "actuator": ROTARY})


@pytest.mark.parametrize("s", [1j, 80j, 2 + 600j])
def test_rotary_sea_reflects_the_motor_through_the_gear(s):
    """Motor side by hand: J_m phi'' = tau_m - b_m phi' - tau_spring / N, with theta = phi / N
    and u = N tau_m: multiplied by N^2 this is the linear SEA with m_m = J_m N^2."""
    spec = rotary_spec()
    N, Jm, bm = 100.0, 3.3e-5, 1e-4
    z = 400.0 + 0.5 * s
    M = np.array([[Jm * N**2 * s**2 + bm * N**2 * s + z, -z], [-z, 0.02 * s**2 + 0.01 * s + z]])
    theta, q = np.linalg.solve(M, np.array([1.0, 0.0], dtype=complex))
    G = response(build_sea(spec.sea), s)
    np.testing.assert_allclose(G[[0, 2], 0], [theta, q], rtol=1e-9)


@pytest.mark.parametrize("s", [0.5j, 20j, 400j])
def test_zero_stiffness_plant_matches_the_admittance(s):
    """k_des = 0: z_error = W_error (q' + r q - Y_des F_ext), W_error scaled by b_des."""
    spec = spec_with(
        target={"mass": 0.2, "damping": 15.0, "stiffness": 0.0, "drift_rate": 0.01},
        weights={"output": "link_velocity"},
    )
    G = response(build_generalized_plant(spec).system, s)
    _, q_f = hand_positions(s, spec, 0.0, 1.0)
    _, q_u = hand_positions(s, spec, 1.0, 0.0)
    w_err, y_des = 100 * 15.0 / (0.1 * s + 1), 1 / (0.2 * s + 15.0)
    np.testing.assert_allclose(G[0, 0], w_err * ((s + 0.01) * q_f - y_des), rtol=1e-8)
    np.testing.assert_allclose(G[0, -1], w_err * (s + 0.01) * q_u, rtol=1e-8)


def test_partitions_are_found_by_name():
    """D12 is W_u, D21 is the noise levels on their own sensors, D22 is zero (Fig. 4)."""
    plant = build_generalized_plant(paper_spec(3000))
    assert plant.exogenous == ("w_ext", "n_motor_position", "n_link_position")
    assert plant.block("z", "u")[:, 0] == pytest.approx([0.0, 1 / 22])
    np.testing.assert_array_equal(plant.block("y", "w")[:, 1:], np.diag([1e-6, 1e-6]))
    assert not np.any(plant.block("y", "u"))
    noisier = plant.with_noise(np.array([2e-6, 3e-6]))
    np.testing.assert_array_equal(noisier.block("y", "w")[:, 1:], np.diag([2e-6, 3e-6]))
    assert noisier.block("x", "x") is plant.block("x", "x")
