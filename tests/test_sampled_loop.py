"""The discrete design in its loop: the step between samples against the discrete loop."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from sea_hinf.analysis.discretization import simulate_discrete_step
from sea_hinf.analysis.sampled_loop import SUBSTEPS, evaluate_sampled, simulate_between_samples
from sea_hinf.loading import spec_from_data
from sea_hinf.outputs.report import build_report, render_markdown
from sea_hinf.pipeline import design
from sea_hinf.plant import build_physical_loop_plant
from sea_hinf.sampled_plant import build_sampled_plant
from sea_hinf.synthesis.discrete import synthesize_discrete
from tests.conftest import paper_spec


def test_sampled_design_step_between_samples_matches_the_discrete_loop():
    """The step simulated between samples agrees with the discrete loop at the samples,
    and its largest error is at least the largest error at the samples."""
    spec, rate = paper_spec(3000), 1000.0
    result = synthesize_discrete(build_sampled_plant(spec, rate, 1), 1 / rate, spec.synthesis, 1)
    ev = evaluate_sampled(spec, result.controller, 1)
    assert ev.loop.is_stable()
    steps = (len(ev.response.time) - 1) // SUBSTEPS
    at = simulate_discrete_step(ev.loop, spec.simulation.step, steps, 1 / rate)
    fine = ev.response.outputs[::SUBSTEPS][:, [ev.response.names.index(n) for n in at.names]]
    assert np.allclose(fine, at.outputs, rtol=1e-9, atol=1e-9 * np.abs(at.outputs).max())
    q, q_des = ev.response.signal("link_position"), ev.desired_response.outputs[:, 0]
    error = np.abs(q - q_des) / abs(ev.metrics.desired_deflection)
    assert ev.metrics.max_tracking_error == pytest.approx(error.max())
    assert error.max() >= error[::SUBSTEPS].max()


@pytest.mark.parametrize(("k_des", "rate", "delay"), [(3000, 1000.0, 1), (300, 5000.0, 2),
                                                     (4500, 2000.0, 0)])  # fmt: skip
def test_the_linear_step_is_the_sample_by_sample_loop(k_des, rate, delay):
    """Without a clip the loop at the samples is iterated as one LTI system in blocks; with
    a clip no force reaches, the loop runs sample by sample: the same step to 1e-10 (for
    0, 1 and 2 samples of delay)."""
    spec = paper_spec(k_des)
    plant = build_sampled_plant(spec, rate, delay)
    K = synthesize_discrete(plant, 1 / rate, spec.synthesis, delay).controller
    sea = build_physical_loop_plant(spec)
    linear = simulate_between_samples(sea, K, delay, 1.0, 400)
    looped = simulate_between_samples(sea, K, delay, 1.0, 400, limit=1e300)
    scale = np.max(np.abs(looped.outputs), axis=0)
    assert np.all(np.max(np.abs(linear.outputs - looped.outputs), axis=0) <= 1e-10 * scale)


def quantized_force_noise(spec, controller, delay: int, q: np.ndarray, steps: int) -> float:
    """Monte Carlo: RMS of the force difference between encoders of resolution q and
    exact sensors, the SEA driven by a slowly varying external force (seeded)."""
    from sea_hinf.analysis.discretization import delay_plant
    from sea_hinf.plant import build_physical_loop_plant

    T = controller.sample_time
    plant = delay_plant(build_physical_loop_plant(spec), T, delay)
    rows = [plant.outputs.index(n) for n in controller.inputs]
    u_row = plant.outputs.index("u")
    rng = np.random.default_rng(0)
    t = np.arange(steps) * T
    waves = rng.uniform([0.5, 1.0, 0.0], [2.0, 8.0, 6.0], size=(4, 3))
    force = sum(a * np.sin(2 * np.pi * f * t + phase) for a, f, phase in waves)
    forces = []
    for quantize in (False, True):
        x, xk, u = np.zeros(plant.order), np.zeros(controller.order), np.empty(steps)
        for k in range(steps):
            y = plant.C[rows] @ x
            if quantize:
                y = q * np.round(y / q)
            command = controller.C @ xk + controller.D @ y
            xk = controller.A @ xk + controller.B @ y
            inputs = np.array([force[k], command[0]])
            u[k] = plant.C[u_row] @ x + plant.D[u_row] @ inputs
            x = plant.A @ x + plant.B @ inputs
        forces.append(u)
    difference = (forces[1] - forces[0])[steps // 10 :]
    return float(np.sqrt(np.mean(difference**2)))


def test_encoder_force_noise_agrees_with_monte_carlo():
    from sea_hinf.analysis.sampled_loop import assess_encoder_noise
    from tests.conftest import spec_with

    q = 1e-6
    spec = spec_with(3000, implementation={"control_rate_hz": 1000.0, "design": "sampled",
                                           "encoder_resolution": q})  # fmt: skip
    result = synthesize_discrete(build_sampled_plant(spec, 1000.0, 1), 1e-3, spec.synthesis, 1)
    noise = assess_encoder_noise(spec, result.controller, 1)
    measured = quantized_force_noise(spec, result.controller, 1, np.full(2, q), 20000)
    assert noise.rms_force == pytest.approx(measured, rel=0.05)  # 0.7 % when measured
    assert np.array_equal(noise.force_per_count, np.abs(result.controller.D[0]) * q)


def test_frequency_responses_stop_short_of_the_held_forces_zero():
    """Issue 32's plots: at the Nyquist frequency itself the held F_ext's zero drove the
    rendered stiffness of a sampled design to 1e14 N/m; the grid now ends at 0.9 of it, where
    the rendered stiffness stays within a decade of the target's."""
    from sea_hinf.analysis.sampled_loop import NYQUIST_SHARE, assess_sampled_responses
    from tests.conftest import spec_with

    spec = spec_with(3000, implementation={"control_rate_hz": 1000.0, "design": "sampled",
                                           "computation_delay": 1})  # fmt: skip
    result = synthesize_discrete(build_sampled_plant(spec, 1000.0, 1), 1e-3, spec.synthesis, 1)
    responses = assess_sampled_responses(evaluate_sampled(spec, result.controller, 1), result)
    assert responses.omega[-1] == pytest.approx(NYQUIST_SHARE * np.pi / 1e-3)
    ratio = np.abs(responses.desired[-1] / responses.rendered[-1])  # rendered over desired k
    assert 0.1 < ratio < 10.0


def test_sampled_saturation_clips_the_loop_that_runs():
    """Issue 29: a sampled design's step with the applied force clipped at max_force, its
    delay included. Checked against the loop clipped by hand at the samples (the SEA sampled
    with the force held over T, the command applied one sample late)."""
    from sea_hinf.analysis.sampled_loop import assess_sampled_saturation
    from sea_hinf.plant import build_physical_loop_plant
    from sea_hinf.sampled_plant import zoh_matrices
    from tests.conftest import spec_with

    implementation = {"control_rate_hz": 1000.0, "design": "sampled", "computation_delay": 1}
    small = spec_with(3000, implementation=implementation)
    big = spec_with(3000, implementation=implementation, simulation={"step": 4.0})
    result = synthesize_discrete(build_sampled_plant(small, 1000.0, 1), 1e-3, small.synthesis, 1)
    K = result.controller
    calm = assess_sampled_saturation(small, K, 1, evaluate_sampled(small, K, 1))
    assert not calm.saturated and calm.clipped == calm.linear  # 9.6 N peak, 22 N limit
    evaluation = evaluate_sampled(big, K, 1)
    clipped = assess_sampled_saturation(big, K, 1, evaluation)
    assert clipped.saturated and clipped.peak_command > 22.0
    assert clipped.linear.peak_force > 22.0 >= clipped.clipped.peak_force - 1e-9
    assert clipped.clipped.max_tracking_error > clipped.linear.max_tracking_error
    # by hand, at the samples
    plant = build_physical_loop_plant(big)
    Phi, Gamma = zoh_matrices(plant.A, plant.B, 1e-3)
    rows = [plant.outputs.index(n) for n in K.inputs]
    q = plant.outputs.index("link_position")
    x, xk, applied, positions = np.zeros(plant.order), np.zeros(K.order), 0.0, []
    for _ in range(100):
        positions.append(plant.C[q] @ x)
        y = plant.C[rows] @ x
        command = float((K.C @ xk + K.D @ y)[0])
        xk = K.A @ xk + K.B @ y
        x = Phi @ x + Gamma @ np.array([4.0, applied])
        applied = min(max(command, -22.0), 22.0)  # applied at the next sample
    sampled = clipped.response.signal("link_position")[: 100 * SUBSTEPS : SUBSTEPS]
    assert np.allclose(sampled, positions, rtol=0, atol=1e-9 * np.max(np.abs(positions)))


def test_a_sampled_design_over_the_uncertainty_box_as_it_runs(tmp_path):
    """Issue 29: the spec's tolerances for a sampled design, each actuator's loop the sampled
    one with the delay. Each case checked by another route: the loop's stability from the
    step's own sampled loop, the norm by AB13DD on the Cayley transform (not DICO = 'D')."""
    from sea_hinf import pipeline
    from sea_hinf.analysis.uncertainty import perturbed_spec
    from sea_hinf.sampled_schedule import sampled_norm
    from tests.conftest import spec_with

    implementation = {"control_rate_hz": 1000.0, "design": "sampled", "computation_delay": 1}
    uncertainty = {"spring_stiffness": 0.1, "link_mass": 0.2, "samples": 3}
    design = pipeline.design(spec_with(3000, implementation=implementation,
                                       uncertainty=uncertainty))  # fmt: skip
    box = design.rate_uncertainty
    assert len(box.cases) == 7 and design.analysis is None
    for case in box.cases:
        perturbed = perturbed_spec(design.spec, case.factors)
        assert case.stable == evaluate_sampled(perturbed, design.controller, 1).loop.is_stable()
        if case.stable:
            loop = build_sampled_plant(perturbed, 1000.0, 1).close(design.controller)
            assert case.norm == pytest.approx(sampled_norm(loop), rel=1e-6)
    folder = pipeline.write_design(design, tmp_path, plots=False)
    text = (folder / "report.md").read_text()
    assert "### Parameter uncertainty, in the loop at 1 kHz, 1 sample(s) late" in text


def test_a_discretized_design_over_the_uncertainty_box_as_it_runs():
    """Issue 29: a continuous design with a control rate has the spec's tolerances in the
    loop that runs too (the Tustin controller one sample late). Each case checked by another
    route: stability by the loop sampled with scipy's expm and closed by hand, the norm by
    AB13DD on the Cayley transform; the wide box has stable and unstable actuators."""
    from sea_hinf import pipeline
    from sea_hinf.analysis.uncertainty import perturbed_spec
    from sea_hinf.sampled_schedule import sampled_norm
    from tests.conftest import spec_with
    from tests.test_rate_coupling import oracle_radius

    implementation = {"control_rate_hz": 1000.0, "computation_delay": 1}
    uncertainty = {"spring_stiffness": 0.4, "link_mass": 0.5, "motor_mass": 0.3, "samples": 8}
    design = pipeline.design(spec_with(3000, implementation=implementation,
                                       uncertainty=uncertainty))  # fmt: skip
    box, K = design.rate_uncertainty, design.analysis.sampling.controller.as_lti()
    assert len(box.cases) == 16 and design.analysis.uncertainty is not None
    verdicts = set()
    for case in box.cases:
        perturbed = perturbed_spec(design.spec, case.factors)
        radius = oracle_radius(perturbed, K, 1e-3, 0.0, 0.0, 0.0)
        assert case.stable == (radius < 1.0), (case.factors, radius)
        verdicts.add(case.stable)
        if case.stable:
            loop = build_sampled_plant(perturbed, 1000.0, 1).close(K)
            assert case.norm == pytest.approx(sampled_norm(loop), rel=1e-6)
    assert verdicts == {True, False}


DRIFTING = {
    "name": "drifting",
    "actuator": {"spring_stiffness": 1116.59, "link_damping": 0.0, "motor_damping": 19.5029,
                 "link_mass": 0.144017, "motor_mass": 0.542799, "max_force": 64.2009},
    "target": {"mass": 0.0908923, "damping": 51.729, "stiffness": 0.0},
    "weights": {"sense": ["motor_position", "motor_velocity"]},
    "implementation": {"control_rate_hz": 2000.0, "computation_delay": 2, "design": "sampled",
                       "encoder_resolution": 3.43487e-07},
    "requirements": {"max_force_noise_rms": 1.0},
}  # fmt: skip
"""Found by random specs: a damper target sensed at the motor only; the loop that runs has a
pole 5e-7 inside the unit circle (the link's drift), the Lyapunov solution's trace came out
negative, and the encoder noise was NaN (sqrt of it), with numpy's warning."""


def test_encoder_noise_through_a_pole_at_the_circle_is_unbounded_not_nan():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's sqrt of a negative would raise here
        d = design(spec_from_data(DRIFTING))
        report = build_report(d, plots=False)
        markdown = render_markdown(report)
    assert math.isinf(d.encoder_noise.rms_force)
    json.dumps(report, allow_nan=False)  # raises on NaN or infinity
    assert report["controller"]["encoder_noise"]["unbounded"]
    check = next(c for c in report["requirements"]["checks"] if c["name"] == "max_force_noise_rms")
    assert not check["passed"] and check["unbounded"] and "within 1e-5" in check["detail"]
    assert "noise **unbounded**" in markdown
