"""Both routes to a controller that runs at a loop rate, measured against the rate.

``seahinf sweep SPEC --rate START:STOP:N`` compares, at each loop rate (with the spec's
``implementation.computation_delay``):

- the *discretized* route (``implementation.design: discretize``): the continuous
  H-infinity controller, designed once, discretized at the rate by the spec's
  ``implementation.discretization`` method;
- the *sampled* route (``implementation.design: sampled``): a controller designed in
  discrete time at that rate (the pipeline supplies it, see :func:`run_rate_sweep`).

Both are measured the same way, by :func:`~sea_hinf.analysis.sampled_loop.evaluate_sampled`:
the continuous SEA with zero-order hold, sampler and delay, closed by the discrete
controller, its spectral radius and its force step simulated between the samples.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from sea_hinf.analysis.discretization import Method, discretize_controller
from sea_hinf.analysis.sampled_loop import evaluate_sampled
from sea_hinf.analysis.sweep import parse_range
from sea_hinf.loop import Evaluation
from sea_hinf.lti import Lti
from sea_hinf.sampled_plant import as_sampled
from sea_hinf.spec import Spec
from sea_hinf.spec_fields import MAX_RATE_HZ, MIN_RATE_HZ


@dataclass(frozen=True)
class RoutePoint:
    """One route's controller at one loop rate, in the sampled loop with delay.

    Attributes
    ----------
    available
        False when the route gave no discrete controller at this rate (``reason``).
    gamma
        The verified H-infinity norm of the design (continuous for the discretized route,
        discrete for the sampled one).
    spectral_radius
        Of the sampled loop: stable below 1.
    max_tracking_error, peak_force
        Of the force step, between samples (None when the loop is unstable).
    reason
        Why the route is unavailable (None when it is available).
    """

    available: bool
    gamma: float | None = None
    spectral_radius: float | None = None
    max_tracking_error: float | None = None
    peak_force: float | None = None
    reason: str | None = None

    @property
    def stable(self) -> bool:
        """True when the route has a controller and its sampled loop is stable."""
        return self.available and self.spectral_radius < 1.0


@dataclass(frozen=True)
class RatePoint:
    """Both routes at one loop rate (Hz)."""

    rate_hz: float
    discretized: RoutePoint
    sampled: RoutePoint


@dataclass(frozen=True)
class RateSweep:
    """The rate sweep of one spec.

    Attributes
    ----------
    spec
        The swept spec (its units, max_force and name).
    method, delay
        Discretization of the continuous route, and the computation delay (samples).
    max_error
        The tracking bound drawn on the plot (1).
    points
        One per rate, in the order given.
    """

    spec: Spec
    method: Method
    delay: int
    max_error: float
    points: tuple[RatePoint, ...]


def parse_rates(text: str) -> np.ndarray:
    """Return the rates of ``START:STOP:N[:log]`` (Hz), within the spec's rate bounds.

    Raises
    ------
    ValueError
        As :func:`~sea_hinf.analysis.sweep.parse_range`, or a rate outside
        ``[MIN_RATE_HZ, MAX_RATE_HZ]``.
    """
    rates = parse_range(text, "rate")
    if rates.min() < MIN_RATE_HZ or rates.max() > MAX_RATE_HZ:
        raise ValueError(
            f"rates must be between {MIN_RATE_HZ:g} and {MAX_RATE_HZ:g} Hz, got '{text}'"
        )
    return rates


def measure_route(evaluation: Evaluation, gamma: float) -> RoutePoint:
    """Return a route's point from its sampled-loop evaluation (no step metrics if unstable)."""
    radius = evaluation.loop.spectral_radius()
    if radius >= 1.0:
        return RoutePoint(True, gamma, radius)
    m = evaluation.metrics
    return RoutePoint(True, gamma, radius, m.max_tracking_error, m.peak_force)


def assess_discretized(
    spec: Spec, controller: Lti, gamma: float, rate_hz: float, method: Method, delay: int
) -> RoutePoint:
    """Return the continuous ``controller`` discretized at ``rate_hz``, in the sampled loop.

    The loop is :func:`~sea_hinf.analysis.sampled_loop.evaluate_sampled`'s (ZOH, sampler,
    ``delay`` samples of computation delay), as for a controller designed at the rate.
    A discretization with non-finite matrices is unavailable; an unstable loop's step
    may overflow, and its metrics are not reported.
    """
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", linalg.LinAlgWarning)
        discrete = discretize_controller(controller, rate_hz, method)
        matrices = (discrete.A, discrete.B, discrete.C, discrete.D)
        if not all(np.all(np.isfinite(m)) for m in matrices):
            return RoutePoint(False, gamma, reason=f"{method} gives non-finite matrices")
        sampled = as_sampled(discrete.as_lti(), discrete.sample_time)
        return measure_route(evaluate_sampled(spec, sampled, delay), gamma)


def run_rate_sweep(
    spec: Spec,
    controller: Lti,
    gamma: float,
    rates: Sequence[float],
    design_sampled: Callable[[float], RoutePoint],
    max_error: float,
) -> RateSweep:
    """Measure both routes at each rate.

    Parameters
    ----------
    spec
        Its ``implementation`` gives the discretization method and the delay.
    controller, gamma
        The continuous design and its verified norm (designed once: it does not depend
        on the rate).
    rates
        Loop rates, Hz.
    design_sampled
        The sampled route at a rate (the pipeline's design in discrete time, measured by
        :func:`measure_route`, or unavailable with the design error's message).
    max_error
        The tracking bound drawn on the plot.
    """
    impl = spec.implementation
    method, delay = impl.discretization, impl.computation_delay
    points = tuple(
        RatePoint(
            float(rate),
            assess_discretized(spec, controller, gamma, float(rate), method, delay),
            design_sampled(float(rate)),
        )
        for rate in rates
    )
    return RateSweep(spec, method, delay, max_error, points)
