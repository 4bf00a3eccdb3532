"""The fixed controller over the actuator's tolerance box."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from sea_hinf.analysis.uncertainty import (
    assess_box_safety,
    assess_uncertainty,
    perturbation_factors,
)
from sea_hinf.loading import load_spec
from sea_hinf.settings import Uncertainty
from tests.conftest import SPECS, paper_design


def test_zero_tolerance_reproduces_the_nominal_design():
    design = paper_design(3000)
    result = assess_uncertainty(design.spec, design.controller, Uncertainty())
    assert len(result.cases) == 1 and result.cases[0].factors == {}
    assert result.all_stable
    assert result.worst_norm == pytest.approx(design.synthesis.norm, rel=1e-9)
    assert result.worst_tracking_error == pytest.approx(
        design.evaluation.metrics.max_tracking_error, rel=1e-12
    )


def test_corners_then_seeded_draws_inside_the_box():
    box = Uncertainty(spring_stiffness=0.2, link_mass=0.1, samples=7, seed=3)
    cases = perturbation_factors(box)
    assert len(cases) == 4 + 7
    corners = [factors for factors, corner in cases if corner]
    assert sorted(f["spring_stiffness"] for f in corners) == pytest.approx([0.8, 0.8, 1.2, 1.2])
    for factors, _ in cases:
        assert set(factors) == {"spring_stiffness", "link_mass"}
        assert 0.8 <= factors["spring_stiffness"] <= 1.2
        assert 0.9 <= factors["link_mass"] <= 1.1
    assert perturbation_factors(box) == cases  # seeded: reproducible


def test_worst_case_over_the_box():
    design = paper_design(3000)
    box = Uncertainty(spring_stiffness=0.1, motor_mass=0.1, samples=4)
    result = assess_uncertainty(design.spec, design.controller, box)
    assert len(result.cases) == 8
    assert result.all_stable
    stable = [c for c in result.cases if c.stable]
    assert result.worst_norm == max(c.norm for c in stable)
    assert result.worst_tracking_error == max(c.metrics.max_tracking_error for c in stable)
    assert result.worst_norm_case.norm == result.worst_norm
    # A mismatched actuator matches the target worse than the one designed for.
    assert result.worst_norm > design.synthesis.norm


def hand_loop(actuator: dict, controller) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Oracle: the SEA of Fig. 1 written out, closed by ``u = K y`` on theta and q by hand;
    returns (A, b_F, c_velocity)."""
    k, m_m, m_l = actuator["spring_stiffness"], actuator["motor_mass"], actuator["link_mass"]
    b_m, b_l = actuator["motor_damping"], actuator["link_damping"]
    A = np.array([[0, 1, 0, 0], [-k / m_m, -b_m / m_m, k / m_m, 0], [0, 0, 0, 1],
                  [k / m_l, 0, -k / m_l, -b_l / m_l]])  # fmt: skip
    bu, bf = np.array([0, 1 / m_m, 0, 0]), np.array([0, 0, 0, 1 / m_l])
    Cy = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    K = controller
    top = np.hstack([A + np.outer(bu, K.D @ Cy), np.outer(bu, K.C)])
    Acl = np.vstack([top, np.hstack([K.B @ Cy, K.A])])
    c = np.zeros(Acl.shape[0])
    c[3] = 1.0
    return Acl, np.concatenate([bf, np.zeros(K.order)]), c


def oracle_box(spec, controller) -> tuple[int, int]:
    """(stable, passive) over the 27 actuators of +-10 %, each closed by hand: poles, and
    Re Y / |Y| on a dense grid in the modal form."""
    nominal = spec.actuator.model_dump()
    stable = passive = 0
    omega = np.geomspace(1e-1, 1e6, 20001)
    for signs in itertools.product((-1, 0, 1), repeat=3):
        actuator = dict(nominal)
        for name, sign in zip(("motor_mass", "spring_stiffness", "link_mass"), signs,
                              strict=True):  # fmt: skip
            actuator[name] *= 1 + 0.1 * sign
        A, b, c = hand_loop(actuator, controller)
        poles, vectors = np.linalg.eig(A)
        if np.max(poles.real) >= 0:
            continue
        stable += 1
        residues = (c @ vectors) * np.linalg.solve(vectors, b)
        Y = (residues[None] / (1j * omega[:, None] - poles[None])).sum(axis=1)
        passive += bool(np.min(Y.real / np.abs(Y)) >= -1e-6)
    return stable, passive


def test_the_safety_box_agrees_with_loops_closed_by_hand():
    """Issue 26: the same controller over +-10 % of motor mass, spring and link mass."""
    design = paper_design(3000)
    box = assess_box_safety(design.spec, design.controller)
    oracle = oracle_box(design.spec, design.controller)
    assert box.cases == 27 and (box.stable, box.passive) == oracle
    assert box.passive == 0  # the paper's designs are not passive (README)


def test_the_passive_designs_box_agrees_with_loops_closed_by_hand(k300_passive_design):
    design = k300_passive_design
    spec = load_spec(SPECS / "k300-passive.yaml")
    assert design.box is not None and design.box.cases == 27
    assert (design.box.stable, design.box.passive) == oracle_box(spec, design.controller)
