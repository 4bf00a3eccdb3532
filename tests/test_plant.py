"""The SEA and the generalized plant against the equations of motion written out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from sea_hinf.plant import build_generalized_plant, build_sea
from tests.conftest import paper_spec, spec_with


def hand_positions(s: complex, spec, u: float, force: float) -> np.ndarray:
    """Solve the Laplace-domain equations of motion for [theta, q] by hand.

    (m_m s^2 + b_m s + k) theta - k q = u ;  -k theta + (m_L s^2 + b_L s + k) q = F_ext
    """
    a = spec.actuator
    k = a.spring_stiffness
    M = np.array(
        [
            [a.motor_mass * s**2 + a.motor_damping * s + k, -k],
            [-k, a.link_mass * s**2 + a.link_damping * s + k],
        ]
    )
    return np.linalg.solve(M, np.array([u, force], dtype=complex))


def response(system, s: complex) -> np.ndarray:
    return system.C @ np.linalg.solve(s * np.eye(system.order) - system.A, system.B) + system.D


@pytest.mark.parametrize("s", [1j, 30j, 200j, 5 + 1e3j])
def test_sea_matches_equations_of_motion(s):
    spec = paper_spec(3000)
    G = response(build_sea(spec.actuator), s)  # columns: u, F_ext; rows: th, th', q, q'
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
    spec = spec_with(
        target={"mass": None, "damping": None, "stiffness": None,
                "numerator": [1.0], "denominator": [0.01, 0.5, 20.0, 1000.0]},
        weights={"sense": ["motor_position", "spring_deflection"]},
    )  # fmt: skip
    plant = build_generalized_plant(spec)
    assert plant.system.order == 4 + 3 + 1
    assert plant.sensors == ("motor_position", "spring_deflection")
    np.testing.assert_allclose(plant.system.C[-1, :4], [1, 0, -1, 0])
