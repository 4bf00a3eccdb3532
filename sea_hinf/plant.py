"""The SEA model (paper Fig. 1, Eq. 2) and the model-matching generalized plant (Fig. 4).

Equations of motion (SI units, forces in N, positions in m)::

    m_m theta'' = u     - b_m theta' - k (theta - q)
    m_L q''     = F_ext - b_L q'     + k (theta - q)

State ``x = [theta, theta', q, q']``. The generalized plant's signals are

- exogenous ``w = [w_ext, n_1 .. n_p]``: the (unweighted) external force input, with
  ``F_ext = W_ext w_ext``, and one unit sensor-noise input per measurement;
- control ``u``: the motor force, N;
- performance ``z = [z_error, z_u]``: ``W_error (W_out x - P_des F_ext)`` and ``W_u u``;
- measurements ``y = W_sense x + diag(noise) n``.

The noise inputs are the regularization of numerics.md, section 1: without them D21 has
more rows than columns and H-infinity synthesis by Riccati equations is impossible.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy import linalg

from sea_hinf.lti import Lti, tf_to_lti
from sea_hinf.spec import SIGNAL_ROWS, STATE_NAMES, Actuator, Spec, TransferFunction


@dataclass(frozen=True)
class GeneralizedPlant:
    """The augmented plant P of Fig. 4 and the blocks it was built from.

    Attributes
    ----------
    system
        Inputs ``[w_ext, n_1.., u]``, outputs ``[z_error, z_u, y_1..]``.
    n_exogenous, n_performance, n_control, n_measurements
        Partition sizes, as SLICOT's SB10FD needs them.
    noise
        Sensor-noise amplitude per measurement (physical units of that sensor).
    sensors
        Name of each measurement.
    """

    system: Lti
    n_exogenous: int
    n_performance: int
    n_control: int
    n_measurements: int
    noise: np.ndarray
    sensors: tuple[str, ...]

    def with_noise(self, noise: np.ndarray) -> GeneralizedPlant:
        """Return the same plant with other sensor-noise amplitudes (D21's noise block)."""
        D = self.system.D.copy()
        p = self.n_measurements
        D[self.n_performance :, 1 : 1 + p] = np.diag(noise)
        return replace(self, system=replace(self.system, D=D), noise=np.asarray(noise))

    def noise_free(self) -> Lti:
        """Return the channel from the external force alone to z, the paper's own problem."""
        return self.system.select(
            outputs=list(self.system.outputs[: self.n_performance]), inputs=["w_ext"]
        )


def build_sea(actuator: Actuator) -> Lti:
    """Return the SEA of Fig. 1: inputs ``[u, F_ext]``, outputs the four states (C = I)."""
    k, mm, ml = actuator.spring_stiffness, actuator.motor_mass, actuator.link_mass
    bm, bl = actuator.motor_damping, actuator.link_damping
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-k / mm, -bm / mm, k / mm, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [k / ml, 0.0, -k / ml, -bl / ml],
        ]
    )
    B = np.array([[0.0, 0.0], [1.0 / mm, 0.0], [0.0, 0.0], [0.0, 1.0 / ml]])
    return Lti(A, B, np.eye(4), np.zeros((4, 2)), ("u", "F_ext"), STATE_NAMES, STATE_NAMES)


def build_desired(spec: Spec) -> Lti:
    """Return P_des (Eq. 3 or the general target) realized as F_ext -> q_des."""
    num, den = spec.target.transfer_function().coefficients()
    return _named(tf_to_lti(num, den, "des"), "F_ext", "q_des")


def build_error_weight(spec: Spec) -> Lti:
    """Return W_error realized as e -> z_error (Section III-A's low-pass by default)."""
    tf = spec.weights.error.transfer_function(spec.target.static_stiffness())
    num, den = tf.coefficients()
    return _named(tf_to_lti(num, den, "werr"), "e", "z_error")


def build_external_weight(spec: Spec) -> Lti:
    """Return W_ext realized as w_ext -> F_ext (a static gain by default)."""
    weight = spec.weights.external
    tf = (
        weight
        if isinstance(weight, TransferFunction)
        else TransferFunction(numerator=[weight], denominator=[1.0])
    )
    num, den = tf.coefficients()
    return _named(tf_to_lti(num, den, "wext"), "w_ext", "F_ext")


def build_generalized_plant(spec: Spec) -> GeneralizedPlant:
    """Assemble the augmented plant P of Fig. 4 from a spec.

    The state is ``[x_sea (4), x_ext, x_des, x_err]``; its order is the full controller's
    order (7 for the paper's problem: 4 + 2 + 1).
    """
    sea = build_sea(spec.actuator)
    ext, des, err = build_external_weight(spec), build_desired(spec), build_error_weight(spec)
    w_out = spec.weights.output_row()
    w_sense = spec.weights.sense_matrix()
    sensors = tuple(spec.weights.sense_names())
    noise = spec.synthesis.noise_levels(len(sensors))
    w_u = spec.weights.control
    p = len(sensors)

    Bu, Bf = sea.B[:, :1], sea.B[:, 1:]
    # F_ext = Ce x_ext + De w ; e = W_out x - (Cd x_des + Dd F_ext)
    Ce, De = ext.C, ext.D
    n4, ne, nd, nr = 4, ext.order, des.order, err.order
    A = linalg.block_diag(sea.A, ext.A, des.A, err.A)
    A[:n4, n4 : n4 + ne] = Bf @ Ce
    A[n4 + ne : n4 + ne + nd, n4 : n4 + ne] = des.B @ Ce
    # e = W_out x_sea - Cd x_des - Dd Ce x_ext - Dd De w
    e_x = np.hstack([w_out, -des.D @ Ce, -des.C, np.zeros((1, nr))])
    e_w = -des.D @ De
    A[n4 + ne + nd :, :] += err.B @ e_x

    n = A.shape[0]
    B = np.zeros((n, 1 + p + 1))
    B[:n4, :1] = Bf @ De
    B[n4 : n4 + ne, :1] = ext.B
    B[n4 + ne : n4 + ne + nd, :1] = des.B @ De
    B[n4 + ne + nd :, :1] = err.B @ e_w
    B[:n4, -1:] = Bu

    C = np.zeros((2 + p, n))
    D = np.zeros((2 + p, 1 + p + 1))
    C[0, :] = err.D @ e_x
    C[0, n4 + ne + nd :] += err.C[0]
    D[0, :1] = err.D @ e_w
    D[1, -1] = w_u
    C[2:, :n4] = w_sense
    D[2:, 1 : 1 + p] = np.diag(noise)

    inputs = ("w_ext", *(f"n_{s}" for s in sensors), "u")
    outputs = ("z_error", "z_u", *(f"y_{s}" for s in sensors))
    states = STATE_NAMES + ext.states + des.states + err.states
    system = Lti(A, B, C, D, inputs, outputs, states)
    return GeneralizedPlant(system, 1 + p, 2, 1, p, noise, sensors)


def build_physical_loop_plant(spec: Spec, sense: Sequence[str] | None = None) -> Lti:
    """Return the SEA with its noise-free sensors, for closing the loop in simulation.

    Inputs ``[F_ext, u]``; outputs ``[theta, theta', q, q', u, y_1..]``, the last ``p``
    being the measurements, so that :func:`~sea_hinf.lti.lower_lft` can close ``u = K y``
    and the states and motor force remain visible. ``sense`` names the measured signals
    (keys of :data:`~sea_hinf.spec.SIGNAL_ROWS`) for a controller that does not use the
    spec's W_sense, such as the passivity-based baseline; by default the spec's sensors.
    """
    sea = build_sea(spec.actuator)
    if sense is None:
        w_sense = spec.weights.sense_matrix()
        sensors = spec.weights.sense_names()
    else:
        w_sense = np.array([SIGNAL_ROWS[name] for name in sense])
        sensors = list(sense)
    B = sea.B[:, ::-1]  # [F_ext, u]
    C = np.vstack([np.eye(4), np.zeros((1, 4)), w_sense])
    D = np.zeros((C.shape[0], 2))
    D[4, 1] = 1.0
    outputs = (*STATE_NAMES, "u", *(f"y_{s}" for s in sensors))
    return Lti(sea.A, B, C, D, ("F_ext", "u"), outputs, sea.states)


def _named(system: Lti, input_name: str, output_name: str) -> Lti:
    return Lti(system.A, system.B, system.C, system.D, (input_name,), (output_name,), system.states)
