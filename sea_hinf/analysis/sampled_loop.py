"""A controller designed in discrete time, in the loop it will run in.

``implementation.design: sampled`` gives a discrete controller
(:mod:`sea_hinf.synthesis.discrete`). Here it is closed around the continuous SEA with a
zero-order hold, a sampler and the computation delay: the loop's stability is its spectral
radius (a :class:`~sea_hinf.sampled_plant.SampledLti`), and the force step is simulated
:data:`SUBSTEPS` times per sample, so that the link's motion between the samples is seen
(the largest tracking error may fall between two samples).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from sea_hinf.analysis.discretization import (
    MAX_STEPS,
    delay_plant,
    simulate_discrete_step,
)
from sea_hinf.analysis.frequency import frequency_grid
from sea_hinf.analysis.responses import FrequencyResponses, responses_on
from sea_hinf.analysis.saturation import SaturationResult
from sea_hinf.loop import Evaluation
from sea_hinf.lti import Lti, diverging_quietly, lower_lft
from sea_hinf.plant import build_desired, build_physical_loop_plant
from sea_hinf.sampled_plant import (
    NEAR_CIRCLE,
    SampledLti,
    as_sampled,
    bound_spectral_radius,
    sample_system,
    zoh_matrices,
)
from sea_hinf.simulate import BLOCK, StepResponse, iterate_states, measure_step
from sea_hinf.spec import Spec
from sea_hinf.synthesis import SynthesisResult

ENCODER_NOISE = "q_"
"""Prefix of the quantization-noise inputs of :func:`assess_encoder_noise`'s loop."""
NYQUIST_SHARE = 0.9
"""Share of the Nyquist frequency a discrete design's frequency responses are shown up to."""
SUBSTEPS = 10
"""Points per sample at which :func:`evaluate_sampled` shows the motion between samples."""


def _steps(spec: Spec, sample_time: float) -> int:
    """Samples of the spec's step in a loop at ``sample_time`` (capped at ``MAX_STEPS``)."""
    return min(int(np.floor(spec.simulation.duration / sample_time)), MAX_STEPS)


def evaluate_sampled(spec: Spec, controller: SampledLti, delay: int) -> Evaluation:
    """Close a discrete controller around the ZOH-sampled SEA and step it.

    The loop of :class:`~sea_hinf.loop.Evaluation` is the discrete one (F_ext held,
    sampled at the controller's rate: its stability is the spectral radius); the step
    response is simulated :data:`SUBSTEPS` times per sample with the force held, so that
    the link's motion between the samples (and its largest tracking error) is seen. An
    unstable loop (``loop.is_stable()`` False) is stepped too: the caller refuses it. Its
    response may overflow to inf and NaN, silently (numpy's warnings reached the terminal
    of a ``synth`` whose reduced controller was unstable); a stable loop's still warns.
    """
    T = controller.sample_time
    plant = build_physical_loop_plant(spec)
    loop = as_sampled(lower_lft(delay_plant(plant, T, delay), controller), T)
    desired = build_desired(spec)
    steps = _steps(spec, T)
    amplitude = spec.simulation.step
    fine = T / SUBSTEPS
    desired_response = simulate_discrete_step(
        sample_system(desired, fine), amplitude, steps * SUBSTEPS, fine
    )
    with diverging_quietly(loop):
        response = simulate_between_samples(plant, controller, delay, amplitude, steps)
        metrics = measure_step(
            loop, desired, response, desired_response, spec.sea.max_force,
            spec.simulation.settling_band,
        )  # fmt: skip
    return Evaluation(loop, desired, response, desired_response, metrics)


def assess_sampled_responses(
    evaluation: Evaluation, synthesis: SynthesisResult
) -> FrequencyResponses:
    """Return a discrete design's frequency responses, up to the Nyquist frequency.

    The loop's and the weighted loop's responses are discrete (at ``z = exp(j w T)``);
    the grid is that of the continuous design's plots, ending at :data:`NYQUIST_SHARE` of
    ``pi / T``: the loop holds F_ext over each sample, and the hold's zero near ``z = -1``
    drove the rendered stiffness to 1e14 N/m at the Nyquist frequency itself (k_des 3000 N/m
    at 1 kHz), a property of the held force, not of the port.
    """
    low = frequency_grid(evaluation.desired)[0]
    omega = np.geomspace(low, NYQUIST_SHARE * np.pi / synthesis.sample_time, 400)
    return responses_on(evaluation, synthesis, omega, omega)


def simulate_between_samples(
    plant: Lti,
    controller: SampledLti,
    delay: int,
    amplitude: float,
    steps: int,
    limit: float | None = None,
    commands: list[float] | None = None,
) -> StepResponse:
    """Return the sampled loop's step response at :data:`SUBSTEPS` points per sample.

    The continuous SEA (``plant``: inputs ``[F_ext, u]``) moves under the held force; the
    controller reads its measurements at each sample, and its output is applied ``delay``
    samples later, clipped at ``+-limit`` when one is given (the motor's saturation; the
    controller's state runs on: no anti-windup). ``commands`` receives each sample's
    command before the clip.
    """
    fine = controller.sample_time / SUBSTEPS
    Phi, Gamma = zoh_matrices(plant.A, plant.B, fine)
    # x at substep j of a sample from the sample's state and held inputs: P_j x + G_j u
    P = np.empty((SUBSTEPS + 1, plant.order, plant.order))
    G = np.empty((SUBSTEPS + 1, *Gamma.shape))
    P[0], G[0] = np.eye(plant.order), np.zeros(Gamma.shape)
    for j in range(SUBSTEPS):
        P[j + 1], G[j + 1] = Phi @ P[j], Phi @ G[j] + Gamma
    sensors = plant.C[[plant.outputs.index(n) for n in controller.inputs]]
    loop = _SampleLoop(sensors, controller, delay, P[SUBSTEPS], G[SUBSTEPS], amplitude, steps)
    if limit is None and commands is None:  # linear: the loop at the samples is one LTI system
        states, held, x = _linear_samples(loop)
    else:
        states, held, x = _clipped_samples(loop, limit, commands)
    inputs = held[-1] if steps else np.zeros(Gamma.shape[1])
    between = states @ P[:SUBSTEPS].transpose(0, 2, 1) + held @ G[:SUBSTEPS].transpose(0, 2, 1)
    outputs = np.empty((steps * SUBSTEPS + 1, len(plant.outputs)))
    outputs[:-1] = (between.transpose(1, 0, 2) @ plant.C.T + (held @ plant.D.T)[:, None]).reshape(
        -1, len(plant.outputs)
    )
    outputs[-1] = plant.C @ x + plant.D @ inputs if steps else 0.0
    time = np.arange(steps * SUBSTEPS + 1) * fine
    return StepResponse(time, outputs, plant.outputs, amplitude)


@dataclass(frozen=True)
class _SampleLoop:
    """The loop at the samples: the SEA's sensor rows and period map ``(Phi, Gamma)`` (inputs
    ``[F_ext, u]``), the discrete controller and its delay, the step and its length."""

    sensors: np.ndarray
    controller: SampledLti
    delay: int
    Phi: np.ndarray
    Gamma: np.ndarray
    amplitude: float
    steps: int


def _clipped_samples(
    loop: _SampleLoop, limit: float | None, commands: list[float] | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The SEA's state at each sample, the held inputs ``[F_ext, u]`` there and the state
    after the last, sample by sample (the command clipped at ``+-limit`` when given)."""
    sensors, controller, delay, Phi, Gamma = (loop.sensors, loop.controller, loop.delay,
                                              loop.Phi, loop.Gamma)  # fmt: skip
    amplitude, steps = loop.amplitude, loop.steps
    x, xk = np.zeros(Phi.shape[0]), np.zeros(controller.order)
    pending = [0.0] * delay
    states, held = np.empty((steps, Phi.shape[0])), np.empty((steps, Gamma.shape[1]))
    # A clipped loop that windup destabilizes (an unstable controller, the plant saturated)
    # grows until it overflows to inf and nan; the result says so (the continuous analysis
    # does the same: :mod:`sea_hinf.analysis.saturation`), so numpy's warnings are noise.
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(steps):
            y = sensors @ x  # sensors read states (no feedthrough)
            command = float((controller.C @ xk + controller.D @ y)[0])
            if commands is not None:
                commands.append(command)
            pending.append(command if limit is None else min(max(command, -limit), limit))
            xk = controller.A @ xk + controller.B @ y
            inputs = np.array([amplitude, pending.pop(0)])
            states[k], held[k] = x, inputs
            x = Phi @ x + Gamma @ inputs
    return states, held, x


def _linear_samples(loop: _SampleLoop) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_clipped_samples` without a clip: the loop at the samples, state
    ``[x, x_K, u[k-d] .. u[k-1]]``, iterated in blocks (:func:`iterate_states`) instead of one
    sample at a time (the same figures to rounding; 15,000 samples at 50 kHz in a few ms)."""
    sensors, controller, delay, Phi, Gamma = (loop.sensors, loop.controller, loop.delay,
                                              loop.Phi, loop.Gamma)  # fmt: skip
    amplitude, steps = loop.amplitude, loop.steps
    n, nk = Phi.shape[0], controller.order
    size = n + nk + delay
    command = np.zeros(size)  # u[k] = C_K x_K + D_K y, y = sensors x
    command[:n], command[n : n + nk] = (controller.D @ sensors)[0], controller.C[0]
    applied = np.eye(size)[n + nk] if delay else command  # the oldest pending command
    M, g = np.zeros((size, size)), np.zeros(size)
    M[:n, :n] = Phi
    M[:n] += np.outer(Gamma[:, 1], applied)
    g[:n] = Gamma[:, 0] * amplitude
    M[n : n + nk, :n], M[n : n + nk, n : n + nk] = controller.B @ sensors, controller.A
    for j in range(delay - 1):  # the delay line moves up by one
        M[n + nk + j, n + nk + j + 1] = 1.0
    if delay:
        M[-1] = command
    z = iterate_states(M, g, steps + 1, BLOCK)
    held = np.empty((steps, Gamma.shape[1]))
    held[:, 0], held[:, 1] = amplitude, z[:steps] @ applied
    return z[:steps, :n], held, z[steps, :n]


def assess_sampled_saturation(
    spec: Spec, controller: SampledLti, delay: int, evaluation: Evaluation
) -> SaturationResult:
    """The spec's force step in the sampled loop with the applied force clipped at
    ``max_force`` (the loop that runs, with its delay), against the linear one.

    ``evaluation`` is the controller's :func:`evaluate_sampled` (its linear step is reused).
    A step never clipped reports the linear figures, as the continuous analysis does.
    """
    T, limit = controller.sample_time, spec.sea.max_force
    steps = _steps(spec, T)
    commands: list[float] = []
    response = simulate_between_samples(build_physical_loop_plant(spec), controller, delay,
                                        spec.simulation.step, steps, limit, commands)  # fmt: skip
    clipped = np.abs(np.array(commands)) > limit
    at = np.flatnonzero(clipped) * T + delay * T  # the clipped force is applied delay later
    metrics = evaluation.metrics
    if clipped.any():
        metrics = measure_step(evaluation.loop, evaluation.desired, response,
                               evaluation.desired_response, limit,
                               spec.simulation.settling_band)  # fmt: skip
    return SaturationResult(
        max_force=limit,
        saturated=bool(clipped.any()),
        saturated_time=float(clipped.sum() * T),
        first_saturation=float(at[0]) if at.size else None,
        last_saturation=float(at[-1] + T) if at.size else None,
        peak_command=float(np.max(np.abs(commands))) if commands else 0.0,
        clipped=metrics,
        linear=evaluation.metrics,
        response=response,
        linear_response=evaluation.response,
        desired_response=evaluation.desired_response,
    )


@dataclass(frozen=True)
class EncoderNoise:
    """The motor-force noise that the encoders' quantization causes in the sampled loop.

    Attributes
    ----------
    sensors, resolution
        The measured signals and their resolution per count (spec units).
    rms_force
        Standard deviation of the applied force, N: the quantization error of each sensor
        taken as white, uniform on one count (variance q^2/12), through the discrete loop
        (its H2 norm, a discrete Lyapunov equation); infinite when a pole of the loop lies
        within :data:`~sea_hinf.sampled_plant.NEAR_CIRCLE` of the unit circle, where the
        noise is not bounded reliably (the Lyapunov solution's trace came out negative at
        a radius of 1 - 5e-7) and nearly integrated.
    force_per_count
        ``|D_i| q_i``, N: the force step one count of sensor i causes at once.
    """

    sensors: tuple[str, ...]
    resolution: np.ndarray
    rms_force: float
    force_per_count: np.ndarray


def assess_encoder_noise(spec: Spec, controller: SampledLti, delay: int) -> EncoderNoise | None:
    """Return the force noise of ``controller`` on encoders of the spec's resolution.

    The quantization error of an encoder reading a signal that moves over several counts
    per sample is close to white and uniform on ``[-q/2, q/2]`` (B. Widrow, I. Kollar,
    *Quantization Noise*, Cambridge University Press, 2008); None without
    ``implementation.encoder_resolution``.
    """
    q = spec.implementation.resolutions(len(controller.inputs))
    if q is None:
        return None
    plant = delay_plant(build_physical_loop_plant(spec), controller.sample_time, delay)
    names = tuple(ENCODER_NOISE + n for n in controller.inputs)
    E = np.zeros((len(plant.outputs), len(names)))
    for j, name in enumerate(controller.inputs):
        E[plant.outputs.index(name), j] = q[j] / np.sqrt(12.0)
    noisy = Lti(
        plant.A, np.hstack([plant.B, np.zeros((plant.order, len(names)))]), plant.C,
        np.hstack([plant.D, E]), plant.inputs + names, plant.outputs, plant.states,
    )  # fmt: skip
    loop = lower_lft(noisy, controller).select(outputs=["u"], inputs=list(names))
    sensors = tuple(n.removeprefix("y_") for n in controller.inputs)
    per_count = np.abs(controller.D[0]) * q
    if bound_spectral_radius(loop.A) > 1.0 - NEAR_CIRCLE:
        return EncoderNoise(sensors, q, math.inf, per_count)
    gramian = linalg.solve_discrete_lyapunov(loop.A, loop.B @ loop.B.T)
    variance = float(np.trace(loop.C @ gramian @ loop.C.T + loop.D @ loop.D.T))
    rms = math.sqrt(variance) if variance >= 0.0 and math.isfinite(variance) else math.inf
    return EncoderNoise(sensors, q, rms, per_count)
