"""The passivity-based impedance controller of the paper's reference [17], one joint.

The paper benchmarks its H-infinity controllers against the controller of
Albu-Schaeffer, Ott and Hirzinger (Section I-B, Fig. 2, Figs. 5 to 8). In single-joint
form, with the SEA of Fig. 1 (``m_m theta'' = u - b_m theta' - tau``,
``tau = k (theta - q)`` the spring force):

- torque feedback ``u = (m_m/B_theta) u_bar + (1 - m_m/B_theta) tau`` turns the motor
  into ``B_theta theta'' = u_bar - tau - (B_theta/m_m) b_m theta'``: an apparent inertia
  ``B_theta`` instead of ``m_m`` (the subscript-tau masses of Fig. 2);
- a motor-side PD ``u_bar = -K_theta theta - D_theta theta'`` (set point at the origin:
  a pure impedance, the force step of the paper's simulations).

The link then feels the spring ``k`` in series with ``K_theta + D_theta s`` (plus the
light motor), so its static stiffness is ``k K_theta / (k + K_theta)`` and rendering
``k_des`` needs ``K_theta = k_des k / (k - k_des)``: only targets softer than the spring
are reachable, and ``K_theta`` grows without bound as ``k_des`` approaches ``k``, which is
where the baseline degrades (the paper's Figs. 6 and 7). The controller is static state
feedback over motor position, motor velocity and spring deflection (a joint torque
sensor); unlike the paper's H-infinity design, it needs the motor velocity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sea_hinf.errors import BaselineUnavailableError
from sea_hinf.lti import Lti
from sea_hinf.spec import Spec

BASELINE_SENSORS = ("motor_position", "motor_velocity", "spring_deflection")
"""The baseline's measurements, in the order of its gain row."""


@dataclass(frozen=True)
class BaselineGains:
    """Gains of the passivity-based controller, in SI units.

    Attributes
    ----------
    inertia
        ``B_theta``, the apparent motor mass left by the torque feedback, kg.
    torque_gain
        ``m_m / B_theta``, the factor on ``u_bar``; ``1 - torque_gain`` multiplies tau, 1.
    stiffness
        ``K_theta``, the motor-side PD's proportional gain, N/m.
    damping
        ``D_theta``, the motor-side PD's derivative gain, N/(m/s).
    damping_rule
        ``"match_low_frequency"`` or ``"given"`` (``baseline.damping_gain`` in the spec).
    """

    inertia: float
    torque_gain: float
    stiffness: float
    damping: float
    damping_rule: str


def compute_gains(spec: Spec) -> BaselineGains:
    """Return the gains that render the spec's mass-spring-damper target.

    ``K_theta`` follows from the series-stiffness identity ``k K_theta/(k + K_theta) =
    k_des``. By default ``D_theta`` makes the rendered impedance's low-frequency damping
    (the ``s`` coefficient of ``F_ext/q``) equal to ``b_des``: the link sees
    ``b_L + (D_theta + (B_theta/m_m) b_m) (k/(k + K_theta))^2``, so
    ``D_theta = (b_des - b_L) ((k + K_theta)/k)^2 - (B_theta/m_m) b_m``.

    Raises
    ------
    BaselineUnavailableError
        The target is not a mass-spring-damper, is at least as stiff as the spring, or
        asks for less damping than the actuator's passive damping provides.
    """
    actuator, target, settings = spec.actuator, spec.target, spec.baseline
    if not target.is_mass_spring_damper:
        raise BaselineUnavailableError(
            "the passivity-based baseline renders only mass-spring-damper targets "
            f"(Eq. 3); this target is {target.label()}",
            "give target mass/damping/stiffness to compare against it",
        )
    k, k_des = actuator.spring_stiffness, target.stiffness
    if k_des >= k:
        raise BaselineUnavailableError(
            f"the passivity-based baseline cannot render k_des = {k_des:g} N/m: its "
            f"motor-side PD acts in series with the {k:g} N/m spring, so it only reaches "
            "stiffnesses below the spring's",
            "only the H-infinity design can render this target",
        )
    inertia = settings.inertia_ratio * actuator.motor_mass
    torque_gain = actuator.motor_mass / inertia
    stiffness = k_des * k / (k - k_des)
    if settings.damping_gain is not None:
        return BaselineGains(inertia, torque_gain, stiffness, settings.damping_gain, "given")
    damping = (target.damping - actuator.link_damping) * ((k + stiffness) / k) ** 2
    damping -= actuator.motor_damping / torque_gain
    if damping < 0:
        raise BaselineUnavailableError(
            f"the target damping {target.damping:g} N/(m/s) is below what the actuator's "
            "passive damping already gives the baseline",
            "raise the target damping or set baseline.damping_gain",
        )
    return BaselineGains(inertia, torque_gain, stiffness, float(damping), "match_low_frequency")


def build_baseline(gains: BaselineGains, spring_stiffness: float) -> Lti:
    """Return the baseline as a static controller ``u = D y``, y = :data:`BASELINE_SENSORS`.

    ``u = r (-K_theta theta - D_theta theta') + (1 - r) k (theta - q)`` with
    ``r = m_m/B_theta``: order 0, so it closes the loop through the same
    :func:`~sea_hinf.pipeline.evaluate_controller` as the H-infinity controller.
    """
    r = gains.torque_gain
    D = np.array([[-r * gains.stiffness, -r * gains.damping, (1.0 - r) * spring_stiffness]])
    inputs = tuple(f"y_{name}" for name in BASELINE_SENSORS)
    return Lti(np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((1, 0)), D, inputs, ("u",))
