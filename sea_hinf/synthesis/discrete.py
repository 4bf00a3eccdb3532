"""The verified gamma search in discrete time, on SLICOT SB10DD, for a sampled plant.

The same search as :mod:`sea_hinf.synthesis.search` (bracket, bisection, certificates,
back-off, the honest bracket: ``upper`` the least verified norm, ``lower`` the largest
uncontradicted refusal), with the discrete-time counterparts of its three numerical steps:

- the solver: SB10DD (H-infinity (sub)optimal controller of a discrete-time system for a
  fixed gamma, by Riccati equations; P. A. Iglesias, K. Glover, "State-space approach to
  discrete-time H-infinity control", International Journal of Control 54(5):1031-1073,
  1991, as implemented in SLICOT);
- stability: the closed loop's spectral radius below 1;
- the verified norm: AB13DD with DICO = 'D' on an equilibrated realization
  (:func:`sea_hinf.synthesis.norms.hinf_norm` with ``sample_time``), the peak of the
  closed loop's gain over the unit circle.

SLICOT: P. Benner, V. Mehrmann, V. Sima, S. Van Huffel, A. Varga, "SLICOT - A subroutine
library in systems and control theory", Applied and Computational Control, Signals, and
Circuits, vol. 1, Birkhauser, 1999, called through slycot.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import slycot

from sea_hinf.lti import Lti
from sea_hinf.plant import GeneralizedPlant
from sea_hinf.sampled_plant import as_sampled
from sea_hinf.settings import Synthesis
from sea_hinf.synthesis.norms import hinf_norm, is_schur_stable
from sea_hinf.synthesis.records import SynthesisResult
from sea_hinf.synthesis.search import _Search, run_search

RCOND_NAMES = (
    "r3", "r1_schur", "v21", "st3", "v12", "im2_dkhat_d22", "x_riccati", "z_riccati",
)  # fmt: skip
"""SB10DD's reciprocal condition estimates, in its order."""

_SB10DD_INFO = {
    1: "[A - e^(j theta) I, B2; C1, D12] loses column rank on the unit circle (A3)",
    2: "[A - e^(j theta) I, B1; C2, D21] loses row rank on the unit circle (A4)",
    3: "D12 is not of full column rank",
    4: "D21 is not of full row rank",
    5: "the controller is not admissible (gamma too small)",
    6: "the X-Riccati equation could not be solved (gamma too small or ill-conditioned)",
    7: "the Z-Riccati equation could not be solved (gamma too small or ill-conditioned)",
    8: "Im2 + DKHAT D22 is singular",
    9: "an SVD did not converge",
}

_SB10DD_HINTS = {
    1: "the motor force loses its effect at some frequency below the Nyquist rate: raise "
    "weights.control (W_u) or implementation.control_rate_hz",
    2: "the sensors lose a mode at some sampled frequency: raise synthesis.sensor_noise, or "
    "implementation.control_rate_hz",
    6: "raise weights.control (W_u): a tiny control weight leaves the X-Riccati equation "
    "ill-conditioned",
    7: "raise synthesis.sensor_noise: small levels leave the Z-Riccati equation ill-conditioned",
}
"""What to change when SB10DD refused every gamma for this reason (its INFO code)."""


def synthesize_discrete(
    plant: GeneralizedPlant, sample_time: float, settings: Synthesis, computation_delay: int
) -> SynthesisResult:
    """Find the optimal gamma of a sampled plant by verified bisection on SB10DD.

    Parameters
    ----------
    plant
        A discrete generalized plant (:func:`sea_hinf.sampled_plant.build_sampled_plant`);
        its continuous counterpart's assumptions should have been checked
        (:func:`sea_hinf.synthesis.check_assumptions`).
    sample_time
        Its sample time, s (the verified norm's frequencies are in rad/s).
    settings
        Tolerance, back-off and search range, as in continuous time.
    computation_delay
        The delay (samples) built into ``plant``, recorded on the result.

    Raises
    ------
    InfeasibleError
        No gamma up to ``settings.gamma_max`` gave a stabilizing discrete controller.
    """
    result = run_search(_DiscreteSearch(plant, settings, sample_time))
    return replace(
        result,
        controller=as_sampled(result.controller, sample_time),
        closed_loop=as_sampled(result.closed_loop, sample_time),
        sample_time=sample_time,
        computation_delay=computation_delay,
    )


class _DiscreteSearch(_Search):
    """:class:`~sea_hinf.synthesis.search._Search` with SB10DD and discrete verification."""

    routine = "SB10DD"
    info_text = _SB10DD_INFO
    hints = _SB10DD_HINTS

    def __init__(self, plant: GeneralizedPlant, settings: Synthesis, sample_time: float) -> None:
        super().__init__(plant, settings)
        self.sample_time = sample_time

    def certified_lower(self) -> tuple[float, str]:
        """The largest uncontradicted SB10DD refusal: the continuous Riccati certificate
        does not apply to the sampled problem, and no discrete one is checked yet."""
        return self.lower, self.lower_evidence() + " (a refusal, not a certificate)"

    def derived(self, plant: GeneralizedPlant) -> _DiscreteSearch:
        """Return a discrete search on a nearby plant, at the same sample time."""
        return _DiscreteSearch(plant, self.settings, self.sample_time)

    def solve(self, gamma: float, scaled: Lti) -> tuple[np.ndarray, ...]:
        """Return ``(Ak, Bk, Ck, Dk, rcond)`` of SB10DD at ``gamma`` (raises SlycotError)."""
        plant = self.plant
        n, m, p = scaled.order, scaled.B.shape[1], scaled.C.shape[0]
        _, Ak, Bk, Ck, Dk, _, _, rcond = slycot.sb10dd(
            n, m, p, plant.n_control, plant.n_measurements, gamma,
            scaled.A, scaled.B, scaled.C, scaled.D,
        )  # fmt: skip
        return Ak, Bk, Ck, Dk, dict(zip(RCOND_NAMES, (float(r) for r in rcond), strict=True))

    def is_stable(self, loop: Lti) -> bool:
        """True when the discrete closed loop's spectral radius is below 1."""
        return is_schur_stable(loop)

    def norm(self, loop: Lti) -> float:
        """Return the verified discrete H-infinity norm (AB13DD, DICO = 'D')."""
        return hinf_norm(loop, self.sample_time)
