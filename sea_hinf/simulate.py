"""Step responses in F_ext (the paper's Figs. 5 to 8) and the metrics read from them.

A step input is constant, so the zero-order-hold discretization ``x[k+1] = Phi x[k] +
Gamma u`` is exact at the sample times whatever the step size: fast controller poles
(1e4 rad/s and more) are integrated without error or stiffness problems.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from sea_hinf.lti import Lti
from sea_hinf.spec import Simulation


@dataclass(frozen=True)
class StepResponse:
    """Outputs of a system under a step of ``amplitude`` in its first input.

    ``outputs[k, i]`` is output ``names[i]`` at ``time[k]``.
    """

    time: np.ndarray
    outputs: np.ndarray
    names: tuple[str, ...]
    amplitude: float

    def signal(self, name: str) -> np.ndarray:
        """Return one output's trajectory."""
        return self.outputs[:, self.names.index(name)]


@dataclass(frozen=True)
class StepMetrics:
    """How well the link position follows the desired model under a force step.

    Attributes
    ----------
    desired_deflection
        Static deflection of the desired model, ``amplitude * P_des(0)``, m.
    steady_state_error
        ``(q_final - q_des_final) / q_des_final`` from the exact DC gains, 1.
    max_tracking_error
        ``max |q - q_des|`` over the run divided by the desired deflection, 1.
    overshoot
        Peak above the final value, relative to the final value, 1 (0 if none).
    settling_time
        Time after which q stays within the settling band of its final value, s;
        None when it does not settle within the simulated time.
    peak_force
        ``max |u|``, N.
    force_ratio
        ``peak_force / max_force``, 1.
    """

    desired_deflection: float
    steady_state_error: float
    max_tracking_error: float
    overshoot: float
    settling_time: float | None
    peak_force: float
    force_ratio: float


def simulate_step(system: Lti, settings: Simulation) -> StepResponse:
    """Simulate a step of ``settings.step`` in the first input from rest (exact ZOH)."""
    time = np.linspace(0.0, settings.duration, settings.samples)
    dt = time[1] - time[0]
    n = system.order
    b = system.B[:, 0] * settings.step
    d = system.D[:, 0] * settings.step
    if n == 0:
        return StepResponse(time, np.tile(d, (len(time), 1)), system.outputs, settings.step)
    block = np.zeros((n + 1, n + 1))
    block[:n, :n] = system.A * dt
    block[:n, n] = b * dt
    exp = linalg.expm(block)
    phi, gamma = exp[:n, :n], exp[:n, n]
    states = np.empty((len(time), n))
    x = np.zeros(n)
    for k in range(len(time)):
        states[k] = x
        x = phi @ x + gamma
    outputs = states @ system.C.T + d
    return StepResponse(time, outputs, system.outputs, settings.step)


def measure_step(
    loop: Lti,
    desired: Lti,
    response: StepResponse,
    desired_response: StepResponse,
    max_force: float,
    band: float,
) -> StepMetrics:
    """Compute :class:`StepMetrics` of a closed loop against the desired model.

    ``loop`` must have outputs ``link_position`` and ``u`` with F_ext as first input;
    ``desired`` is P_des. Final values come from exact DC gains, not the simulation's end.
    """
    amplitude = response.amplitude
    q = response.signal("link_position")
    q_des = desired_response.outputs[:, 0]
    u = response.signal("u")
    q_des_final = amplitude * float(desired.dc_gain()[0, 0])
    q_final = amplitude * float(loop.select(["link_position"]).dc_gain()[0, 0])
    overshoot = max(0.0, (np.max(q * np.sign(q_final)) - abs(q_final)) / abs(q_final))
    outside = np.nonzero(np.abs(q - q_final) > band * abs(q_final))[0]
    if outside.size == 0:
        settling: float | None = 0.0
    elif outside[-1] == len(q) - 1:
        settling = None
    else:
        settling = float(response.time[outside[-1] + 1])
    peak = float(np.max(np.abs(u)))
    return StepMetrics(
        desired_deflection=q_des_final,
        steady_state_error=(q_final - q_des_final) / q_des_final,
        max_tracking_error=float(np.max(np.abs(q - q_des)) / abs(q_des_final)),
        overshoot=float(overshoot),
        settling_time=settling,
        peak_force=peak,
        force_ratio=peak / max_force,
    )
