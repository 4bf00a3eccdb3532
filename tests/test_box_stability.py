"""Stability over the actuator box: the half-plane rows, and the delivered passive design."""

from __future__ import annotations

import itertools

import numpy as np
from scipy import optimize

from sea_hinf.analysis.uncertainty import SAFETY_BOX
from sea_hinf.box_stability import BAND, ROBUST_MARGIN, BoxRows, _injection_loop, box_factors
from sea_hinf.loading import load_spec
from sea_hinf.pipeline import design_safe
from sea_hinf.youla import build_basis, build_observer, realize_controller
from tests.conftest import SPECS, paper_spec
from tests.test_uncertainty import hand_loop


def test_the_box_is_every_three_level_point_but_the_nominal_one():
    factors = box_factors({"motor_mass": 0.1, "link_mass": 0.2})
    assert len(factors) == 8
    assert {"motor_mass": 0.9, "link_mass": 1.2} in factors
    assert {"motor_mass": 1.0, "link_mass": 1.0} not in factors


def test_the_rows_are_the_loop_gain_of_the_realized_controller():
    """Row times coefficients equals ``Re(M dP)`` of the controller realized from them.

    Independent of the affine maps: ``M`` from the realized controller closed around the
    nominal SEA, ``dP`` from two SEA models; seeded random coefficients on a small basis.
    """
    spec = paper_spec(3000)
    observer = build_observer(spec, disturbance=0.022)
    basis = build_basis(observer, np.geomspace(10.0, 1e4, 4))
    box = BoxRows.build(spec, observer, basis, dict(SAFETY_BOX))
    omega = np.geomspace(1.0, 1e4, 7)
    box.active = {0: omega, 13: omega}
    scale = np.ones(len(basis))
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = rng.normal(size=len(basis)) * 10.0
        rows, bounds = box.rows(scale)
        gains = 1.0 - ROBUST_MARGIN - bounds + rows @ q  # Re(M dP) by the rows
        controller = realize_controller(observer, basis, q)
        M = _injection_loop(spec, controller).freqresp(omega)[:, 0, :]
        expected = [
            np.sum(M * (box.perturbed[i].freqresp(omega) - box.nominal.freqresp(omega))[:, :, 0],
                   axis=1).real
            for i in (0, 13)
        ]  # fmt: skip
        np.testing.assert_allclose(gains, np.concatenate(expected), rtol=1e-6, atol=1e-9)


def oracle_actuators(nominal: dict) -> list[dict]:
    """45 actuators within +-10 % of motor mass, spring and link mass: the 27 points of
    {-10, 0, +10} %, the 8 corners at +-5 % and 10 seeded draws inside the box."""
    names = ("motor_mass", "spring_stiffness", "link_mass")
    levels = [*itertools.product((-0.1, 0.0, 0.1), repeat=3),
              *itertools.product((-0.05, 0.05), repeat=3)]  # fmt: skip
    levels += [tuple(d) for d in np.random.default_rng(26).uniform(-0.1, 0.1, (10, 3))]
    return [{**nominal, **{n: nominal[n] * (1 + d) for n, d in zip(names, draw, strict=True)}}
            for draw in levels]  # fmt: skip


def test_the_shipped_passive_design_is_stable_on_45_actuators_of_the_box():
    """Issue 26: ``specs/k3000-passive.yaml`` delivered stable within +-10 % of motor mass,
    spring stiffness and link mass (was: unstable on 20 of 45), each loop closed by hand."""
    spec = load_spec(SPECS / "k3000-passive.yaml")
    design = design_safe(spec)
    actuators = oracle_actuators(spec.actuator.model_dump())
    growth = [np.linalg.eigvals(hand_loop(a, design.controller)[0]).real.max() for a in actuators]
    assert len(actuators) == 45 and max(growth) < 0.0
    assert design.box.stable == design.box.cases == 27  # the report's count agrees
    assert design.passivity.passive


def test_a_crossing_already_in_the_rows_is_cut_again_between_the_scan_points():
    """The rotary harmonic-drive passive designs failed over the box in every mode: an
    unstable actuator's crossing found again at scan points already in its rows gave no new
    row, and the cuts stopped. Cut twice with the same controller: the second cut now adds a
    band around the crossing interpolated on the wide scan, and the true crossing of
    ``Im(M dP)`` (found by bisection on the LU frequency response) lies inside it."""
    spec = paper_spec(3000)
    observer = build_observer(spec, disturbance=0.022)
    basis = build_basis(observer, np.geomspace(10.0, 1e4, 4))
    rng = np.random.default_rng(5)
    while True:  # the first seeded controller unstable on an actuator of the box
        box = BoxRows.build(spec, observer, basis, dict(SAFETY_BOX))
        controller = realize_controller(observer, basis, rng.normal(size=len(basis)) * 1e4)
        if unstable := box.unstable(controller):
            break
    i = unstable[0]
    assert box.cut(controller, [i])
    first = box.active[i].copy()
    assert box.cut(controller, [i])  # before: False, nothing new at the same scan points
    added = np.setdiff1d(box.active[i], first)
    assert added.size and added.size % len(BAND) == 0
    M = _injection_loop(spec, controller)

    def imag(w: float) -> float:
        delta = box.perturbed[i].freqresp([w]) - box.nominal.freqresp([w])
        return float(np.sum(M.freqresp([w])[0, 0, :] * delta[0, :, 0]).imag)

    for centre in added.reshape(-1, len(BAND))[:, len(BAND) // 2]:
        low, high = centre * 0.99, centre * 1.01
        assert np.sign(imag(low)) != np.sign(imag(high))
        root = optimize.brentq(imag, low, high, xtol=1e-12 * centre)
        assert BAND[0] * centre <= root <= BAND[-1] * centre
