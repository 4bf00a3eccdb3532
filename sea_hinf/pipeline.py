"""Spec in, verified design out: the one code path that ``synth``, ``compare``, ``batch``
and the Python API share.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sea_hinf.lti import Lti, lower_lft
from sea_hinf.outputs.design_files import write_design_files
from sea_hinf.outputs.folder import write_folder_atomically
from sea_hinf.outputs.report import build_report
from sea_hinf.plant import (
    GeneralizedPlant,
    build_desired,
    build_generalized_plant,
    build_physical_loop_plant,
)
from sea_hinf.simulate import StepMetrics, StepResponse, measure_step, simulate_step
from sea_hinf.spec import Spec
from sea_hinf.synthesis import SynthesisResult, check_assumptions, synthesize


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


@dataclass(frozen=True)
class Design:
    """A verified H-infinity design of one spec and its evaluation."""

    spec: Spec
    plant: GeneralizedPlant
    synthesis: SynthesisResult
    evaluation: Evaluation

    @property
    def controller(self) -> Lti:
        """The verified controller ``u = K y``."""
        return self.synthesis.controller

    @property
    def metrics(self) -> StepMetrics:
        """Tracking and effort figures of the step test (see :class:`StepMetrics`)."""
        return self.evaluation.metrics

    @property
    def gamma_bracket(self) -> tuple[float, float]:
        """``(lower, upper)``: the optimal gamma lies in between (upper was verified)."""
        return self.synthesis.gamma_lower, self.synthesis.gamma_upper

    def controller_ss(self):  # -> control.StateSpace (python-control imports slowly)
        """Return the controller as a ``control.StateSpace``.

        Inputs ``y_<sensor>`` (the measurements, SI units), output ``u`` (motor force, N),
        sign convention ``u = K y`` (added to the motor force, paper Fig. 3).
        """
        return self.controller.to_control()

    def closed_loop_ss(self, weighted: bool = False):  # -> control.StateSpace
        """Return the closed loop as a ``control.StateSpace``.

        By default the physical loop, F_ext (N) to the SEA states and ``u``, without sensor
        noise: use it to simulate or to plot the rendered impedance. ``weighted=True``
        gives the generalized loop ``w -> z`` whose norm was verified against gamma.
        """
        loop = self.synthesis.closed_loop if weighted else self.evaluation.loop
        return loop.to_control()

    def report(self) -> dict:
        """Return the design's report as plain data, the content of ``report.json``."""
        return build_report(self)


def close_physical_loop(spec: Spec, controller: Lti) -> Lti:
    """Return the noise-free SEA closed by ``controller``: F_ext -> [states, u]."""
    plant = build_physical_loop_plant(spec)
    return lower_lft(plant, controller, n_u=1, n_y=controller.B.shape[1])


def evaluate_controller(spec: Spec, controller: Lti) -> Evaluation:
    """Close the loop with any controller of the spec's sensors and measure its step.

    Used for the H-infinity design and for any other controller with the same
    measurements (a reduced or sampled one, or one loaded from a file).
    """
    loop = close_physical_loop(spec, controller)
    desired = build_desired(spec)
    response = simulate_step(loop, spec.simulation)
    desired_response = simulate_step(desired, spec.simulation)
    metrics = measure_step(
        loop,
        desired,
        response,
        desired_response,
        spec.actuator.max_force,
        spec.simulation.settling_band,
    )
    return Evaluation(loop, desired, response, desired_response, metrics)


def design(spec: Spec) -> Design:
    """Synthesize, verify and simulate the H-infinity controller of one spec.

    Raises
    ------
    DesignError
        When no verified controller exists (see :func:`sea_hinf.synthesis.synthesize`).
    """
    plant = build_generalized_plant(spec)
    result = synthesize(plant, spec.synthesis)
    return Design(spec, plant, result, evaluate_controller(spec, result.controller))


def check_spec(spec: Spec) -> None:
    """Run every check of :func:`design` that needs no synthesis (``seahinf validate``).

    Builds the generalized plant and checks the synthesis assumptions, e.g. that the
    sensors can see the actuator's position; fast, for editors and pre-commit hooks.

    Raises
    ------
    AssumptionError
        With the same message :func:`design` would give.
    """
    check_assumptions(build_generalized_plant(spec))


def write_design(design: Design, out_root: Path, force: bool = False) -> Path:
    """Write the design's folder ``out_root/<spec name>`` atomically; return its path."""
    folder = Path(out_root) / design.spec.name
    write_folder_atomically(folder, lambda tmp: write_design_files(design, tmp), force)
    return folder
