"""Closing the SEA's loop with a controller and testing it with a force step.

Every controller seahinf judges (the H-infinity design, a reduced or loaded one, the
passivity-based baseline, a perturbed actuator's) goes through the same two functions
here, so that every analysis, the pipeline and the tests see one definition of "the
closed loop" (the lower LFT of the paper's Fig. 3, noise-free) and of its step metrics
(the paper's Figs. 5 to 8).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from sea_hinf.lti import Lti, diverging_quietly, lower_lft
from sea_hinf.plant import build_desired, build_physical_loop_plant
from sea_hinf.simulate import StepMetrics, StepResponse, measure_step, simulate_step
from sea_hinf.spec import Spec


@dataclass(frozen=True)
class Evaluation:
    """A controller closed around the (noise-free) SEA and tested with a force step.

    Attributes
    ----------
    loop
        F_ext to ``[theta, theta', q, q', u]``.
    desired
        P_des, F_ext to ``q_des``.
    response, desired_response
        Step responses of ``loop`` and ``desired``.
    metrics
        Tracking and effort figures read from them.
    """

    loop: Lti
    desired: Lti
    response: StepResponse
    desired_response: StepResponse
    metrics: StepMetrics


def close_physical_loop(spec: Spec, controller: Lti, sense: Sequence[str] | None = None) -> Lti:
    """Return the noise-free SEA closed by ``u = K y``: F_ext -> [states, u].

    ``sense`` names the controller's measurements when they are not the spec's sensors
    (the baseline's, for instance); the controller's inputs are matched to the plant's
    measurement outputs by name.
    """
    return lower_lft(build_physical_loop_plant(spec, sense), controller)


def evaluate_controller(
    spec: Spec, controller: Lti, sense: Sequence[str] | None = None
) -> Evaluation:
    """Close the loop with any controller and measure its step.

    Used for the H-infinity design and for any other controller with the same
    measurements (a reduced or sampled one, or one loaded from a file); ``sense`` names
    other measurements, e.g. the passivity-based baseline's (see :mod:`sea_hinf.baseline`).
    An unstable loop is stepped too (the caller refuses it): its step may overflow to inf
    and NaN, silently (a passive design's round whose realized loop rounding made unstable
    printed numpy's warnings); a stable loop's still warns.
    """
    loop = close_physical_loop(spec, controller, sense)
    desired = build_desired(spec)
    desired_response = simulate_step(desired, spec.simulation)
    with diverging_quietly(loop):
        response = simulate_step(loop, spec.simulation)
        metrics = measure_step(loop, desired, response, desired_response, spec.sea.max_force,
                               spec.simulation.settling_band)  # fmt: skip
    return Evaluation(loop, desired, response, desired_response, metrics)
