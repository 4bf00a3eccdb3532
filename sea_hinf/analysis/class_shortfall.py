"""What a loop that fails its environment class at its rate is still certified for.

A design sold as safe against the class (``synthesis.passive``) fails when the controller
that runs, at the spec's rate and with its delay, is unstable against part of the class
(:mod:`sea_hinf.analysis.rate_coupling`). Before it fails, this module measures what the
user can change instead, each figure a tested loop, never an extrapolation:

- the stiffest wall certified at this rate at every (mass, damping) line of the class;
- the slowest loop rate at which the class is met: the spec's rate doubled up to
  :data:`RATE_FACTOR_LIMIT` times, then bisected (geometrically) between the last failing
  and the first passing rate; the controller at each rate is the caller's (the sampled
  design synthesized again, or the continuous one discretized again);
- the least contact damping at which the class is met at this rate: the class's damping
  range raised from its low end (its other ranges kept), on a log grid, bisected.

The searches assume that a faster rate and more contact damping do not make the loop
worse; the figures reported are the tested passing values, and the next value tested on
the failing side failed, so each statement holds where it was tested even when that
assumption does not.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from sea_hinf.analysis.rate_coupling import RateCoupling, assess_rate_coupling
from sea_hinf.analysis.safety import environment_class
from sea_hinf.errors import DesignError
from sea_hinf.lti import Lti
from sea_hinf.quantities import loop_rate
from sea_hinf.spec import Spec
from sea_hinf.spec_fields import MAX_RATE_HZ

RATE_FACTOR_LIMIT = 16
"""The fastest rate searched, in multiples of the spec's (four doublings): 16 kHz for a
1 kHz loop. Beyond it the sampled designs are the continuous one to a few percent, and a
lightly damped contact mode's radius is within 1e-9 of 1 (measured: 5e-9 at 800 kHz for
``specs/k300-passive.yaml``), where a verdict would rest on rounding."""
RATE_BISECTIONS = 3
"""Geometric bisections between the last failing and the first passing doubling: the
slowest rate to within a factor 2^(1/8), about 9 %."""
DAMPING_POINTS = 17
"""Log grid of contact-damping floors from the class's low end (or 1e-4 of its high end)
to its high end, bisected: a factor about 1.8 apart over four decades."""

ControllerAt = Callable[[float], Lti]
"""A rate in Hz -> the discrete controller that would run at it (raises DesignError when
none can be made)."""


@dataclass(frozen=True)
class ClassShortfall:
    """A loop unstable against part of its class, and what it is certified for.

    Attributes
    ----------
    coupling
        The loop against the class at the spec's rate (unstable).
    stiffest_wall
        The stiffest wall stable at every (mass, damping) line of the class at this rate
        (0 when some line is unstable even without a wall): the least proven end when the
        coupling was certified (``environment.certify_stiffness``).
    slowest_rate
        The slowest rate found at which the class is met, Hz; None when no rate up to
        ``fastest_searched`` meets it.
    fastest_searched
        The fastest rate tried, Hz.
    damping_floor
        The least contact damping found at which the class is met at this rate (the class's
        other ranges kept); None when not even the class's highest damping meets it.
    """

    coupling: RateCoupling
    stiffest_wall: float
    slowest_rate: float | None
    fastest_searched: float
    damping_floor: float | None

    def describe(self, spec: Spec) -> str:
        """The figures as one clause for an error message, in the actuator's units."""
        units, here = spec.units, loop_rate(self.coupling.rate_hz)
        stiffness, damping = units.stiffness.unit, units.damping.unit
        how = (
            "every stiffness below proven"
            if self.coupling.certified
            else "on the sampled stiffnesses"
        )
        parts = [f"certified at {here} for walls up to {self.stiffest_wall:.3g} {stiffness} at "
                 f"every mass and damping of the class ({how})"]  # fmt: skip
        if self.slowest_rate is not None:
            rate = loop_rate(self.slowest_rate)
            parts.append(f"the class is met at {rate} (the controller made again there)")
        else:
            parts.append(f"no rate up to {loop_rate(self.fastest_searched)} meets the class")
        if self.damping_floor is not None:
            floor = f"{self.damping_floor:.3g} {damping}"
            parts.append(f"at {here} the class is met from {floor} of contact damping")
        else:
            high = spec.environment.damping[1]
            parts.append(f"no contact damping up to {high:g} {damping} meets it at this rate")
        return "; ".join(parts)

    def remedies(self, spec: Spec) -> list[str]:
        """What the figures say the user can change, as hint clauses (maybe none)."""
        found = []
        if self.slowest_rate is not None:
            found.append(f"raise implementation.control_rate_hz to {self.slowest_rate:.4g}")
        if self.damping_floor is not None:
            high = spec.environment.damping[1]
            found.append(f"narrow environment.damping to [{self.damping_floor:.3g}, {high:g}] "
                         "if every contact the robot makes dissipates that much")  # fmt: skip
        return found


def assess_shortfall(
    spec: Spec, coupling: RateCoupling, controller: Lti, controller_at: ControllerAt
) -> ClassShortfall:
    """Measure what ``controller``, whose loop ``coupling`` is (unstable against the class),
    is certified for; ``controller_at`` makes the discrete controller at another rate.
    """
    rate, delay = coupling.rate_hz, coupling.delay

    def meets_rate(hz: float) -> bool:
        try:
            other = controller_at(hz)
        except DesignError:
            return False
        return _meets(spec, other, hz, delay, spec.environment.damping)

    def meets_damping(floor: float) -> bool:
        return _meets(spec, controller, rate, delay, [floor, spec.environment.damping[1]])

    low, high = spec.environment.damping
    floors = np.geomspace(max(low, high * 1e-4), high, DAMPING_POINTS) if high > 0 else []
    fastest = min(rate * RATE_FACTOR_LIMIT, MAX_RATE_HZ)
    return ClassShortfall(
        coupling=coupling,
        stiffest_wall=min(
            coupling.certified or [wall for _, _, wall in coupling.walls], default=0.0
        ),
        slowest_rate=find_slowest_rate(meets_rate, rate, fastest),
        fastest_searched=fastest,
        damping_floor=find_least(meets_damping, [float(f) for f in floors if f > low]),
    )


def find_slowest_rate(
    meets: Callable[[float], bool], failing: float, fastest: float
) -> float | None:
    """The slowest rate that ``meets``, searched by doubling from ``failing`` (which fails)
    up to ``fastest``, then :data:`RATE_BISECTIONS` geometric bisections (None if none)."""
    passing = failing * 2.0
    while passing <= fastest * (1 + 1e-12) and not meets(passing):
        failing, passing = passing, passing * 2.0
    if passing > fastest * (1 + 1e-12):
        return None
    for _ in range(RATE_BISECTIONS):
        middle = math.sqrt(failing * passing)
        failing, passing = (failing, middle) if meets(middle) else (middle, passing)
    return passing


def find_least(meets: Callable[[float], bool], grid: Sequence[float]) -> float | None:
    """The smallest value of the ascending ``grid`` that ``meets``, by bisection on its
    index, assuming every value above a passing one passes (None when the last fails)."""
    if not grid or not meets(grid[-1]):
        return None
    low, high = -1, len(grid) - 1  # grid[high] passes; grid[low] fails (or is off the grid)
    while high - low > 1:
        middle = (low + high) // 2
        low, high = (low, middle) if meets(grid[middle]) else (middle, high)
    return grid[high]


def _meets(
    spec: Spec, controller: Lti, rate_hz: float, delay: int, damping: Sequence[float]
) -> bool:
    """True when ``controller`` at ``rate_hz`` is stable against the class with ``damping``."""
    environment = spec.environment.model_copy(update={"damping": list(damping)})
    coupling = assess_rate_coupling(spec, controller, 1.0 / rate_hz, delay,
                                    environment_class(environment), walls=False)  # fmt: skip
    return coupling.stable
