"""The frequency responses a design's report shows: rendered impedance and weighted gain.

Computed once per design (by the pipeline) so that the plots only draw them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sea_hinf.analysis.frequency import compliance, frequency_grid, largest_singular_value
from sea_hinf.loop import Evaluation
from sea_hinf.synthesis import SynthesisResult


@dataclass(frozen=True)
class FrequencyResponses:
    """What ``impedance.png`` and ``sigma.png`` show.

    Attributes
    ----------
    omega
        Grid of the impedance responses, rad/s.
    desired, rendered
        Complex response F_ext -> matched signal (the link position, or its velocity for
        a zero-stiffness target) of the target and of the closed loop: the same quantity.
    sigma_omega
        Grid of the weighted closed loop's responses, rad/s.
    sigma, sigma_noise_free
        Largest singular value of the weighted loop ``w -> z`` and of its F_ext channel.
    """

    omega: np.ndarray
    desired: np.ndarray
    rendered: np.ndarray
    sigma_omega: np.ndarray
    sigma: np.ndarray
    sigma_noise_free: np.ndarray


def assess_responses(evaluation: Evaluation, synthesis: SynthesisResult) -> FrequencyResponses:
    """Return the frequency responses of a design's loop and of its weighted loop."""
    omega = frequency_grid(evaluation.desired)
    return responses_on(evaluation, synthesis, omega, frequency_grid(synthesis.closed_loop))


def responses_on(
    evaluation: Evaluation,
    synthesis: SynthesisResult,
    omega: np.ndarray,
    sigma_omega: np.ndarray,
) -> FrequencyResponses:
    """Return the responses on given grids (a discrete design's end at its Nyquist frequency)."""
    weighted = synthesis.closed_loop
    response = weighted.freqresp(sigma_omega)  # one response for both sigma curves
    noise_free = response[:, :, [weighted.inputs.index("w_ext")]]
    return FrequencyResponses(
        omega=omega,
        desired=compliance(evaluation.desired, omega, output=evaluation.desired.outputs[0]),
        rendered=compliance(evaluation.loop, omega, output=evaluation.metrics.matched),
        sigma_omega=sigma_omega,
        sigma=largest_singular_value(response),
        sigma_noise_free=largest_singular_value(noise_free),
    )
