"""Margins by construction: sensitivity bounds as second-order cones in the Youla coefficients.

Broken at the motor force, the loop ``L = -K P_yu`` has the input sensitivity
``S = 1 / (1 + L)``, the map from a force added to the command to the force applied, and
``T = 1 - S``. Both are affine in the Youla coefficients (the map from an injected force
``d_u`` through the affine maps of :mod:`sea_hinf.youla`), so bounds on them are cones, one
per frequency (the textbook bounds: S. Skogestad and I. Postlethwaite, *Multivariable
Feedback Control*, 2nd ed., Wiley 2005, sec. 2.4.3):

- ``|S(jw)| <= M`` gives a gain margin of at least ``M / (M - 1)`` (and a lower one of at
  most ``M / (M + 1)``) and a phase margin of at least ``2 arcsin(1 / (2 M))``; ``M`` is the
  smaller of the two the requirements ``min_gain_margin`` and ``min_phase_margin`` ask for;
- a loop delay ``tau`` is the multiplicative perturbation ``exp(-j w tau) - 1``, of size
  ``2 |sin(w tau / 2)| <= min(w tau, 2)``, so ``|T(jw)| min(w tau, 2) < 1`` at every
  frequency (small gain) keeps the loop stable for every delay up to ``tau``
  (``min_delay_margin``).

The rows hold on grid frequencies; the realized loop is then scanned densely and the
frequencies where a bound is broken join the grid (cutting planes), and the exact margins of
:mod:`sea_hinf.analysis.margins` decide the requirement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sea_hinf.analysis.margins import loop_transfer
from sea_hinf.lti import Lti
from sea_hinf.plant import CONTROL, build_physical_loop_plant
from sea_hinf.settings import Requirements
from sea_hinf.spec import Spec
from sea_hinf.youla import AffineMaps, Observer, build_affine_maps

GRID = (1e-1, 1e5, 160)
"""The cones' first frequencies: lowest, highest rad/s and points (log-spaced)."""
SCAN = (1e-2, 1e6, 4001)
"""Dense scan of the realized loop's ``|S|`` and ``|T|`` for cutting planes."""
SLACK = 0.98
"""The cones ask this share of each bound, so that the realized loop meets it between them."""
INJECTED = "d_u"
"""The force added to the command, the cones' input."""


def margin_bounds(requirements: Requirements) -> tuple[float, float]:
    """``(M, tau)``: the peak of ``|S|`` and the delay the margin requirements ask for.

    ``inf`` and ``0`` when they ask for nothing.
    """
    peaks = [math.inf]
    if requirements.min_gain_margin is not None and requirements.min_gain_margin > 0:
        factor = 10 ** (requirements.min_gain_margin / 20)
        peaks.append(factor / (factor - 1))
    if requirements.min_phase_margin is not None and requirements.min_phase_margin > 0:
        peaks.append(1 / (2 * math.sin(math.radians(min(requirements.min_phase_margin, 179)) / 2)))
    return min(peaks), requirements.min_delay_margin or 0.0


@dataclass
class MarginCones:
    """The injection map's affine terms and the bounds; :meth:`cones` builds the rows
    (``cache``: ``S`` and its terms on the current frequencies)."""

    spec: Spec
    injection: AffineMaps
    peak: float
    delay: float
    omega: np.ndarray = field(default_factory=lambda: np.geomspace(*GRID[:2], GRID[2]))
    cache: dict = field(default_factory=dict)

    @classmethod
    def build(cls, spec: Spec, observer: Observer, basis: tuple[Lti, ...]) -> MarginCones | None:
        """The cones of the spec's margin requirements (None when it sets none)."""
        peak, delay = margin_bounds(spec.requirements)
        if math.isinf(peak) and delay <= 0:
            return None
        plant = build_physical_loop_plant(spec, spec.weights.sense_names())
        column = plant.inputs.index(CONTROL)
        injected = Lti(plant.A, np.hstack([plant.B, plant.B[:, column : column + 1]]), plant.C,
                       np.hstack([plant.D, plant.D[:, column : column + 1]]),
                       (*plant.inputs, INJECTED), plant.outputs, plant.states)  # fmt: skip
        return cls(spec, build_affine_maps(injected, observer, basis), peak, delay)

    def cones(self, scale: np.ndarray, extra: int) -> list[tuple[np.ndarray, np.ndarray, int, int]]:
        """Clarabel's ``(A, b, count, 3)`` blocks: ``(bound, Re, Im)`` per frequency."""
        key = self.omega.tobytes()
        if key not in self.cache:  # the frequencies change only when a cut adds to them
            offset, terms = self.injection.freqresp(self.omega, [CONTROL], [INJECTED])
            self.cache = {key: (offset[:, 0, 0] + 1.0, terms[:, :, 0, 0])}
        sensitivity, terms = self.cache[key]  # S: applied force = command + d_u
        gains = terms * scale[:, None]  # (n, w)
        blocks = []
        if math.isfinite(self.peak):
            blocks.append(_cone(sensitivity, gains, SLACK * self.peak * np.ones(len(self.omega)),
                                extra))  # fmt: skip
        if self.delay > 0:  # |1 - S| <= 1 / min(w tau, 2)
            size = np.minimum(self.omega * self.delay, 2.0)
            blocks.append(_cone(1.0 - sensitivity, -gains, SLACK / size, extra))
        return blocks

    def cut(self, controller: Lti) -> bool:
        """Add the frequencies where the realized loop breaks a bound; False when none does."""
        plant = build_physical_loop_plant(self.spec, self.spec.weights.sense_names())
        scan = np.geomspace(*SCAN[:2], SCAN[2])
        loop = loop_transfer(plant, controller).freqresp(scan)[:, 0, 0]
        sensitivity = 1.0 / (1.0 + loop)
        excess = np.abs(sensitivity) / self.peak
        if self.delay > 0:
            excess = np.maximum(
                excess, np.abs(1.0 - sensitivity) * np.minimum(scan * self.delay, 2)
            )
        broken = (excess > 1.0) & (excess >= np.roll(excess, 1)) & (excess >= np.roll(excess, -1))
        found = np.concatenate([scan[broken] * f for f in (0.99, 1.0, 1.01)])
        new = np.setdiff1d(found, self.omega)
        self.omega = np.union1d(self.omega, new)
        return bool(new.size)


def _cone(
    offset: np.ndarray, gains: np.ndarray, bound: np.ndarray, extra: int
) -> tuple[np.ndarray, np.ndarray, int, int]:
    """``|offset + gains' x| <= bound`` per frequency as ``b - A x`` in 3-dim cones."""
    n, count = gains.shape
    A = np.zeros((count, 3, n + extra))
    b = np.zeros((count, 3))
    b[:, 0] = bound
    A[:, 1, :n], b[:, 1] = -gains.real.T, offset.real
    A[:, 2, :n], b[:, 2] = -gains.imag.T, offset.imag
    return A.reshape(-1, n + extra), b.ravel(), count, 3
