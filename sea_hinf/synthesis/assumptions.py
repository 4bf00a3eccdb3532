"""The synthesis assumptions, checked before any numerics, each failure named with its fix.

Finite matrices, D12 full column rank, D21 full row rank, (A, B2) stabilizable and (C2, A)
detectable (eigenvector, PBH, tests on the state-balanced plant, so that they do not depend
on the units). The standard assumptions of Riccati-based H-infinity synthesis: K. Glover,
J. C. Doyle, "State-space formulae for all stabilizing controllers that satisfy an
H-infinity norm bound and relations to risk sensitivity", Systems & Control Letters
11:167-172, 1988.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

from sea_hinf.errors import AssumptionError
from sea_hinf.lti import Lti
from sea_hinf.plant import GeneralizedPlant
from sea_hinf.spec_fields import STATE_NAMES
from sea_hinf.synthesis.norms import balance_states

PBH_TOLERANCE = 1e-7
"""A marginal or unstable mode counts as reachable (observable) when the input (sensor)
matrix acts on its unit eigenvector with at least this share of its norm. Measured on the
balanced plant: sensor sets that truly cannot see the position gave 1e-10 or less; the
paper's actuator, and the same with both masses scaled down to 1e-11 kg, 3e-5 or more."""


_UNITS_HINT = (
    "check the spec's units (SI: kg, N/m, N/(m/s), rad/s); a mass or stiffness many "
    "orders of magnitude from the others is usually a unit slip"
)


def check_assumptions(plant: GeneralizedPlant) -> None:
    """Raise :class:`AssumptionError` naming the first violated synthesis assumption.

    Checked: finite matrices (also once balanced), D12 full column rank (the control
    effort is penalized), D21 full row rank (every sensor is noisy), (A, B2) stabilizable
    (the motor force can act on every unstable or marginal mode) and (C2, A) detectable
    (the sensors see every such mode). The last two are eigenvector (PBH) tests on the
    state-balanced plant, so that they do not depend on the units: a rank test on the
    raw matrices called a 10 mg actuator uncontrollable.
    """
    sys = plant.system
    n_w, n_u, n_z = plant.n_exogenous, plant.n_control, plant.n_performance
    _check_finite(sys)
    D12, D21 = sys.D[:n_z, n_w:], sys.D[n_z:, :n_w]
    if np.linalg.matrix_rank(D12) < n_u:
        raise AssumptionError(
            "the control effort is not penalized (D12 has no full column rank)",
            "give weights.control (W_u) a positive value",
        )
    if np.linalg.matrix_rank(D21) < plant.n_measurements:
        raise AssumptionError(
            "some measurement carries no noise (D21 has no full row rank)",
            "give every sensor a positive synthesis.sensor_noise",
        )
    with np.errstate(all="ignore"):  # overflow is checked right below
        scales = balance_states(sys)
        balanced = sys.rescaled(scales)
    _check_finite(balanced)
    poles, left, right = linalg.eig(balanced.A, left=True, right=True)
    zero = max(RIGID_BODY, np.sqrt(np.finfo(float).eps) * np.linalg.norm(balanced.A, 1))
    B2, C2 = balanced.B[:, n_w:], balanced.C[n_z:]
    for i, pole in enumerate(poles):
        if pole.real < -1e-9 * max(1.0, abs(pole)):
            continue
        vector = scales * right[:, i]
        mode = _mode_label(sys.states, vector)
        dominant = sys.states[int(np.argmax(np.abs(vector)))]
        if (
            dominant not in STATE_NAMES
            and min(_coupling(left[:, i], B2), _coupling(right[:, i], C2.T)) < PBH_TOLERANCE
        ):
            raise AssumptionError(
                f"the mode at s = {_fmt(pole, zero, actuator=False)}, {mode}, belongs to a "
                "weight or the target, not to the actuator, and is not stable: control cannot "
                "act on it",
                "give the target and the weights poles clearly in the left half-plane "
                "(e.g. weights.error.cutoff of at least 1e-3 rad/s)",
            )
        if _coupling(left[:, i], B2) < PBH_TOLERANCE:
            raise AssumptionError(
                f"the motor force cannot stabilize the mode at s = {_fmt(pole, zero)}, {mode}",
                "a mode the motor force cannot reach must be stable by itself: add damping "
                "(actuator.link_damping, actuator.motor_damping), or " + _UNITS_HINT,
            )
        if _coupling(right[:, i], C2.T) < PBH_TOLERANCE:
            raise AssumptionError(
                f"the sensors cannot see the mode at s = {_fmt(pole, zero)}, {mode}; "
                "no controller can stabilize it from these measurements",
                "measure a position (motor_position, link_position or both) in "
                "weights.sense; velocities and spring deflection alone do not fix the "
                "actuator's position",
            )


def _coupling(vector: np.ndarray, matrix: np.ndarray) -> float:
    """Return how strongly ``matrix``'s columns act on a mode, relative to their size."""
    size = np.linalg.norm(vector) * np.linalg.norm(matrix)
    return float(np.linalg.norm(vector.conj() @ matrix) / size) if size else 0.0


def _check_finite(system: Lti) -> None:
    if not all(np.all(np.isfinite(m)) for m in (system.A, system.B, system.C, system.D)):
        raise AssumptionError(
            "the plant's matrices overflow: a parameter is too small or too large for the "
            "others (a mass near zero?)",
            _UNITS_HINT,
        )


def _mode_label(states: tuple[str, ...], vector: np.ndarray) -> str:
    weights = np.abs(vector) / max(float(np.max(np.abs(vector))), 1e-300)
    return "a motion of mostly " + " and ".join(
        states[i] for i in np.argsort(weights)[::-1][:2] if weights[i] > 1e-6
    )


RIGID_BODY = 1e-9
"""A mode this close to s = 0 (rad/s) is the rigid-body mode, whatever its rounding; with
no damping its double pole is defective and splits by up to ``sqrt(eps) ||A_bal||_1``
(8.9e-7 j for the paper's SEA without damping), which counts as 0 too."""


def _fmt(value: complex, zero: float, actuator: bool = True) -> str:
    if abs(value) < zero:  # a weight's or the target's pole is no rigid-body mode
        return "0 (the rigid-body mode: the whole actuator moving as one)" if actuator else "0"
    if abs(value.imag) < 1e-9:
        return f"{value.real:.3g}"
    return f"{value.real:.3g}{value.imag:+.3g}j"
