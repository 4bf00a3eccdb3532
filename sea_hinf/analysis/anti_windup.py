"""Anti-windup: the controller's observer form, its state driven by the applied force.

A linear controller ``x' = A x + B y``, ``u = C x + D y`` whose force is clipped at
``max_force`` keeps integrating as if its command had been applied (windup), and the loop
pays for it after the force leaves saturation. Its observer form

    x' = (A - L C) x + (B - L D) y + L u_applied

is the same controller while ``u_applied = u`` and, while clipped, a stable observer
(``A - L C`` Hurwitz) of the applied force's effect instead of an integrator of the
commanded one: K. J. Astrom, L. Rundqwist, "Integrator windup and how to avoid it",
Proceedings of the American Control Conference, 1989, pp. 1693-1698; M. V. Kothare,
P. J. Campo, M. Morari, C. N. Nett, "A unified framework for the study of anti-windup
designs", Automatica 30(12):1869-1883, 1994.

The gain L is the dual LQ (Kalman) gain of ``(A, C)`` on the state-balanced controller
with unit weights: it exists whenever ``(C, A)`` is detectable and makes ``A - L C``
Hurwitz. Measured on the paper's k_des 4500 design under a 5 N step (22 N limit): max
tracking error 20.5 % clipped without anti-windup, 16.5 % with it (9.6 % unclipped), for
an LQ control weight from 1e-6 to 1; weighting the state by ``B B^T`` instead made the
clipped loop diverge (1200 %): the gain is a design choice, verified by the clipped
simulation (:func:`sea_hinf.analysis.saturation.assess_saturation`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy import linalg

from sea_hinf.analysis.discretization import DiscreteController, discretize_controller
from sea_hinf.lti import Lti
from sea_hinf.synthesis import balance_states

APPLIED_INPUT = "u_applied"
"""The observer form's input of the force actually applied (after the clip), N."""


def anti_windup_gain(controller: Lti) -> np.ndarray:
    """Return L (order x 1) with ``A - L C`` Hurwitz, the observer form's gain.

    Raises
    ------
    ValueError
        ``(C, A)`` is not detectable (a controller mode its output does not see).
    """
    scale = balance_states(controller)
    balanced = controller.rescaled(scale)
    try:
        P = linalg.solve_continuous_are(
            balanced.A.T, balanced.C.T, np.eye(controller.order), np.eye(balanced.C.shape[0])
        )
    except (linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"no anti-windup gain: (C, A) is not detectable ({exc})") from exc
    return scale[:, None] * (P @ balanced.C.T)


def build_anti_windup(controller: Lti, gain: np.ndarray | None = None) -> Lti:
    """Return the observer form: inputs ``(*controller.inputs, "u_applied")``, output ``u``.

    ``x' = (A - L C) x + (B - L D) y + L u_applied``, ``u = C x + D y``; ``gain``: L
    (default :func:`anti_windup_gain`). Closed by ``u_applied = u`` it is ``controller``.
    """
    L = anti_windup_gain(controller) if gain is None else gain
    A, B, C, D = controller.A, controller.B, controller.C, controller.D
    return Lti(
        A - L @ C,
        np.hstack([B - L @ D, L]),
        C,
        np.hstack([D, np.zeros((1, 1))]),
        (*controller.inputs, APPLIED_INPUT),
        ("u",),
        controller.states,
    )


def discretize_anti_windup(realization: Lti, rate_hz: float) -> DiscreteController:
    """Return the observer form discretized by Tustin, its command free of ``u_applied``.

    Tustin (:func:`~sea_hinf.analysis.discretization.discretize_controller`) gives the
    observer form's output a feedthrough ``d_a = C M L T/2`` from ``u_applied``. Solved for
    ``u_applied = u`` (unclipped), the command is ``u = (C_d x + D_y y) / (1 - d_a)``: exactly
    the Tustin-discretized plain controller's force, since the bilinear map commutes with
    closing ``u_applied = u``. The returned ``C`` and ``D`` are divided by ``1 - d_a`` (``D``'s
    ``u_applied`` column is 0), so that ``u`` comes from ``x`` and ``y`` alone and
    ``x <- A x + B [y; u_applied]`` follows the clip. Not offered for zoh: a held
    ``u_applied`` is not the held plain controller (measured: a 98 % different force on the
    k_des 4500 design at 20 kHz), so the unclipped loop would not be the verified one.
    """
    discrete = discretize_controller(realization, rate_hz, "tustin")
    scale = 1.0 - discrete.D[0, -1]
    D = np.append(discrete.D[0, :-1], 0.0)[None] / scale
    return replace(discrete, C=discrete.C / scale, D=D)


def run_anti_windup(
    controller: DiscreteController, measurements: np.ndarray, limit: float
) -> np.ndarray:
    """Return the commands ``u[k]`` with ``u_applied[k] = clip(u[k])``, from ``x[0] = 0``.

    The reference for the C header's anti-windup ``seahinf_step``: same order of operations.
    """
    x = np.zeros(controller.order)
    forces = np.empty(len(measurements))
    for k, y in enumerate(measurements):
        forces[k] = controller.C[0] @ x + controller.D[0, :-1] @ y
        applied = np.clip(forces[k], -limit, limit)
        x = controller.A @ x + controller.B @ np.append(y, applied)
    return forces
