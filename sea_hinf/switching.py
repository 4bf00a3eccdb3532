"""The SEA loop switched among controllers at every sample: exact between samples.

Continuous controllers (:func:`simulate_switching`) or discrete ones in the sampled loop
with its computation delay (:func:`simulate_sampled`). Each controller closes the noise-free
SEA; the controller's state is carried over unchanged
at a switch (so all controllers need the same order, and their states the same meaning for
the result to be a fair test: true for a :class:`sea_hinf.schedule.Schedule` or a
:class:`sea_hinf.sampled_schedule.SampledSchedule`, not for a
table of independently designed controllers). Between two samples the loop is linear and
time-invariant, so each sample step is the exact zero-order-hold transition
``x <- Phi_i x + Gamma_i F_ext`` of the member ``i`` in force, with ``F_ext`` held.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sea_hinf.analysis.discretization import zoh_matrices
from sea_hinf.lti import Lti
from sea_hinf.plant import CONTROL, build_physical_loop_plant
from sea_hinf.sampled_plant import SampledSea, sample_sea, sampled_loop_matrices
from sea_hinf.sampled_schedule import (
    SampledSchedule,
    interpolate_output_map,
    interpolation_coordinate,
)
from sea_hinf.spec import Spec
from sea_hinf.spec_fields import STATE_NAMES


@dataclass(frozen=True)
class SwitchedRun:
    """A switched simulation: one row per sample (from ``t = 0``, state 0).

    Attributes
    ----------
    time
        Sample instants, s.
    link_position, force
        The link position (m) and motor force ``u`` (N) at each sample.
    state_norm
        Euclidean norm of the loop's state (plant and controller), for boundedness.
    """

    time: np.ndarray
    link_position: np.ndarray
    force: np.ndarray
    state_norm: np.ndarray


def close_loop_matrices(spec: Spec, controller: Lti) -> tuple[np.ndarray, ...]:
    """Return ``(A, B, C)`` of the loop ``F_ext -> [q, u]``, state ``[x_SEA, x_K]`` in order.

    Written out rather than by name-matching so that the controller's states keep their
    place at the end of the state vector, the part carried over at a switch.
    """
    plant = build_physical_loop_plant(spec)
    f, u = plant.inputs.index("F_ext"), plant.inputs.index(CONTROL)
    rows = [plant.outputs.index(name) for name in controller.inputs]
    Cy = plant.C[rows]
    Ak, Bk, Ck, Dk = controller.A, controller.B, controller.C, controller.D
    Bu, Bf = plant.B[:, u : u + 1], plant.B[:, f : f + 1]
    A = np.block([[plant.A + Bu @ Dk @ Cy, Bu @ Ck], [Bk @ Cy, Ak]])
    B = np.vstack([Bf, np.zeros((Ak.shape[0], 1))])
    q = np.zeros((1, plant.order))
    q[0, STATE_NAMES.index("link_position")] = 1.0
    C = np.vstack([np.hstack([q, np.zeros((1, Ak.shape[0]))]), np.hstack([Dk @ Cy, Ck])])
    return A, B, C


def simulate_switching(
    spec: Spec,
    controllers: Sequence[Lti],
    indices: Sequence[int],
    sample_time: float,
    force: float,
) -> SwitchedRun:
    """Simulate the loop with controller ``indices[k]`` in force over sample ``k``.

    ``force`` is the external force step (N) acting from ``t = 0``.

    Raises
    ------
    ValueError
        The controllers' orders differ (no state to carry over).
    """
    _check_one_order(controllers)
    loops = [close_loop_matrices(spec, k) for k in controllers]
    steps = [zoh_matrices(A, B, sample_time) for A, B, _ in loops]
    x = np.zeros(loops[0][0].shape[0])
    outputs = np.empty((len(indices), 2))
    norms = np.empty(len(indices))
    for k, i in enumerate(indices):
        outputs[k] = loops[i][2] @ x
        norms[k] = np.linalg.norm(x)
        phi, gamma = steps[i]
        x = phi @ x + gamma[:, 0] * force
    time = np.arange(len(indices)) * sample_time
    return SwitchedRun(time, outputs[:, 0], outputs[:, 1], norms)


def nearest_members(values: Sequence[float], trajectory: np.ndarray) -> np.ndarray:
    """Return, per sample, the index of the member whose value is nearest the trajectory's."""
    values = np.asarray(values, dtype=float)
    return np.argmin(np.abs(np.asarray(trajectory)[:, None] - values[None, :]), axis=1)


def simulate_sampled(sea: SampledSea, controllers: Sequence[Lti], force: float) -> SwitchedRun:
    """Simulate the sampled loop with discrete controller ``controllers[k]`` over sample ``k``.

    ``force`` is held from ``t = 0``; the controllers share one state, carried over.

    Raises
    ------
    ValueError
        The controllers' orders differ (no state to carry over).
    """
    _check_one_order(controllers)
    x = np.zeros(sea.Phi.shape[0] + sea.delay + controllers[0].order)
    outputs, norms = np.empty((len(controllers), 2)), np.empty(len(controllers))
    closed = None
    for k, controller in enumerate(controllers):
        # A member in force for many samples is closed once; only the loop in force is
        # kept (keeping every one cost an n x n matrix per sample of a ramp: 0.56 GB/s).
        if closed is None or closed[0] is not controller:
            closed = (controller, *sampled_loop_matrices(sea, controller))
        _, A, B, C = closed
        outputs[k], norms[k] = C @ x, np.linalg.norm(x)
        x = A @ x + B[:, 0] * force
    time = np.arange(len(controllers)) * sea.sample_time
    return SwitchedRun(time, outputs[:, 0], outputs[:, 1], norms)


def member_controllers(schedule: SampledSchedule, indices: Sequence[int]) -> list[Lti]:
    """Return, per sample, member ``indices[k]`` as ``u = K y`` in the shared coordinates."""
    members = [schedule.controller(m.C, m.D) for m in schedule.members]
    return [members[i] for i in indices]


def interpolated_controllers(schedule: SampledSchedule, trajectory: Sequence[float]) -> list[Lti]:
    """Return, per sample, the controller interpolated at the parameter value ``trajectory[k]``.

    :func:`sea_hinf.sampled_schedule.interpolate_output_map` on the shared realization:
    stable for any trajectory within the grid's range, like switching.
    """
    made: dict[float, Lti] = {}  # one controller per value: a held value is one object
    for value in trajectory:
        if value not in made:
            made[value] = schedule.controller(*interpolate_output_map(schedule, value))
    return [made[value] for value in trajectory]


def run_schedule(
    schedule: SampledSchedule, values: Sequence[float], measurements: np.ndarray
) -> np.ndarray:
    """Return ``u[k]`` at parameter ``values[k]`` and measurements ``y[k]``, from ``x[0] = 0``.

    The reference of the C header's step function: the output map interpolated between the
    grid members around the value (a grid value gives its member exactly), then
    ``u = C x + D y``, ``x <- A x + B [y; u]``.
    """
    x = np.zeros(schedule.A.shape[0])
    forces = np.empty(len(measurements))
    for k, (value, y) in enumerate(zip(values, measurements, strict=True)):
        C, D = interpolate_output_map(schedule, value)
        forces[k] = C[0] @ x + D[0, :-1] @ y
        x = schedule.A @ x + schedule.B @ np.append(y, forces[k])
    return forces


RAMP = (0.1, 0.05)
"""The ramp's start and length, s: the parameter moves from the grid's first to its last
value from 0.1 s to 0.15 s (the issue's 300 -> 4500 N/m in 50 ms), a force step acting."""


def ramp_trajectory(values: Sequence[float], time: np.ndarray) -> np.ndarray:
    """Return the parameter at each instant of the ramp from ``values[0]`` to ``values[-1]``."""
    start, length = RAMP
    return np.interp(time, [start, start + length], [values[0], values[-1]])


def simulate_target(
    spec: Spec, parameter: str, trajectory: np.ndarray, sample_time: float, force: float
) -> np.ndarray:
    """Return the time-varying target's link position at the samples (``force`` from t = 0).

    ``m q'' + b q' + k q = F_ext`` with the swept field following ``trajectory`` (held over
    each sample, exact in between): what the ramp figure's link position is compared with.
    """
    fields = {name: float(getattr(spec.target, name)) for name in ("mass", "damping", "stiffness")}
    x, position = np.zeros(2), np.empty(len(trajectory))
    steps: dict[float, tuple[np.ndarray, np.ndarray]] = {}
    for k, value in enumerate(trajectory):
        if value not in steps:
            m, b, s = (
                {**fields, parameter: float(value)}[n] for n in ("mass", "damping", "stiffness")
            )
            steps[value] = zoh_matrices(np.array([[0.0, 1.0], [-s / m, -b / m]]),
                                        np.array([[0.0], [1.0 / m]]), sample_time)  # fmt: skip
        position[k] = x[0]
        Phi, Gamma = steps[value]
        x = Phi @ x + Gamma[:, 0] * force
    return position


def _check_one_order(controllers: Sequence[Lti]) -> None:
    """Raise ValueError unless the controllers share one order (the state carried over)."""
    if len({k.order for k in controllers}) != 1:
        raise ValueError("switching needs controllers of one order to carry the state over")


@dataclass(frozen=True)
class SchedulePoint:
    """One loop of a schedule as it runs (sampled, with its delay), under the force step.

    Attributes
    ----------
    value
        The scheduled field's value: a member's, or the midpoint between two neighbours
        (in the interpolation coordinate: compliance for a stiffness).
    where
        ``"member"`` or ``"midpoint"`` (the output map interpolated there).
    peak_force
        ``max |u|`` over the step, N.
    max_tracking_error
        ``max |q - q_target|`` over the step relative to the target's static deflection (to
        its largest travel for a zero stiffness), 1.
    final_error
        ``q / q_target - 1`` at the end of the step, 1.
    norm
        The member's verified sampled weighted norm (None at a midpoint: not designed).
    """

    value: float
    where: str
    peak_force: float
    max_tracking_error: float
    final_error: float
    norm: float | None = None


def measure_points(spec: Spec, schedule: SampledSchedule, steps: int) -> tuple[SchedulePoint, ...]:
    """Every member, then every midpoint between neighbours, each held over the force step.

    The loop that runs: the sampled SEA with the computation delay and the schedule's own
    controller (a member, or the output map interpolated at the midpoint as ``schedule.h``
    does), against the target with the field at that value.
    """
    sea = sample_sea(spec, schedule.observer.measurements, schedule.sample_time, schedule.delay)
    values = np.asarray(schedule.values, dtype=float)
    coordinates = interpolation_coordinate(schedule.parameter, values)
    middle = (coordinates[:-1] + coordinates[1:]) / 2.0
    midpoints = (
        1.0 / middle
        if coordinates is not values and not np.array_equal(coordinates, values)
        else middle
    )
    force = spec.simulation.step
    runs = [(float(v), "member", member_controllers(schedule, [i] * steps), m.norm)
            for i, (v, m) in enumerate(zip(values, schedule.members, strict=True))]  # fmt: skip
    runs += [(float(v), "midpoint", interpolated_controllers(schedule, [v] * steps), None)
             for v in midpoints]  # fmt: skip
    points = []
    for value, where, controllers, norm in runs:
        run = simulate_sampled(sea, controllers, force)
        target = simulate_target(spec, schedule.parameter, np.full(steps, value),
                                 schedule.sample_time, force)  # fmt: skip
        stiffness = value if schedule.parameter == "stiffness" else spec.target.stiffness
        reference = force / stiffness if stiffness else float(np.max(np.abs(target)))
        error = float(np.max(np.abs(run.link_position - target)) / abs(reference))
        final = float(run.link_position[-1] / target[-1] - 1.0)
        peak = float(np.max(np.abs(run.force)))
        points.append(SchedulePoint(value, where, peak, error, final, norm))
    return tuple(points)
