"""The schedule for the loop it runs in: designed in discrete time on the sampled SEA.

A controller run at ``rate_hz`` sees the SEA through a zero-order hold and, with the spec's
``implementation.computation_delay`` of ``d`` samples, applies ``u[k]`` only at ``k + d``.
Fitting the members in continuous time and discretizing them afterwards loses the matching
at such rates (measured at 10 kHz: final error +68 % at 300 N/m, -97 % at 4500 N/m), so
here every piece of the cascade is built for that loop:

- the observer is the discrete Kalman predictor of the ZOH-sampled SEA with its ``d`` delay
  states, ``x_hat[k+1] = Phi x_hat + Gamma u + L (y - C2 x_hat)``, and the state feedback
  the discrete LQR of the same model, so the innovations do not see ``u`` and every
  closed-loop map is affine in a discrete Youla parameter ``Q(z)`` (the discrete form of
  D. C. Youla, H. A. Jabr and J. J. Bongiorno, "Modern Wiener-Hopf design of optimal
  controllers, part II", IEEE Transactions on Automatic Control 21(3), 319-338, 1976);
- the basis is a constant and ``(1 - p) / (z - p)`` terms, ``p = exp(-a T)``, per
  innovation, plus as anchors the Youla parameters of the sampled H-infinity designs at the
  grid values (SLICOT SB10DD, :func:`sea_hinf.synthesis.discrete.synthesize_discrete`);
- each member's coefficients minimize the sampled weighted channels' peak on a grid of the
  unit circle up to the Nyquist frequency, and are verified by the discrete H-infinity norm
  of the sampled generalized closed loop (AB13DD on its Cayley transform,
  :func:`sampled_norm`; tested against AB13DD with DICO = 'D'), against the member's own
  sampled optimum.

The common realization has the form of the continuous one (:mod:`sea_hinf.schedule`), so
the loop is the same cascade of fixed Schur-stable systems (observer error ``Phi - L C2``,
Q's states, ``Phi - Gamma F``) whatever the member in force: stable for any switching
sequence (J. P. Hespanha and A. S. Morse, "Switching between stabilizing controllers",
Automatica 38(11), 1905-1917, 2002), and for any time-varying output map between the
members' (:func:`interpolate_output_map`), since only Q's bounded output map changes.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from sea_hinf.analysis.sweep import swept_spec
from sea_hinf.errors import DesignError
from sea_hinf.lti import Lti
from sea_hinf.plant import build_sea
from sea_hinf.sampled_plant import (
    as_sampled,
    bound_spectral_radius,
    build_sampled_plant,
    zoh_matrices,
)
from sea_hinf.schedule import (
    REGULATOR_SPEEDUP,
    SCHEDULE_POLES,
    FittedMember,
    build_common_realization,
    build_output_map,
    close_force_input,
    solve_matching,
)
from sea_hinf.spec import Spec
from sea_hinf.synthesis import hinf_norm
from sea_hinf.synthesis.discrete import synthesize_discrete
from sea_hinf.youla import Observer, build_affine_maps, youla_parameter

SAMPLED_GRID_POINTS = 200
"""Frequencies of the sampled fit, log-spaced from 0.1 rad/s to the Nyquist frequency;
fewer make the fit faster and its verified norm less close to the grid's."""


class SampledMember(FittedMember):
    """A member of the sampled schedule (its norm and optimum those of the sampled loop)."""


@dataclass(frozen=True)
class SampledSchedule:
    """A discrete family in one realization: ``u = C_i x + D_i [y; u]``, ``x <- A x + B [y; u]``.

    Attributes
    ----------
    parameter, spec
        The swept target field and the spec the family was designed from.
    sample_time, delay
        The loop's period (s) and computation delay (samples).
    observer, basis
        The shared discrete observer controller and Youla basis (z-domain matrices).
    A, B
        The shared realization; inputs the measurements, then the commanded ``u``.
    members
        One per grid value, in grid order.
    optima
        The members' own sampled H-infinity controllers (own realizations), for comparison.
    """

    parameter: str
    spec: Spec
    sample_time: float
    delay: int
    observer: Observer
    basis: tuple[Lti, ...]
    A: np.ndarray
    B: np.ndarray
    members: tuple[SampledMember, ...]
    optima: tuple[Lti, ...]

    @property
    def values(self) -> np.ndarray:
        """The grid values, in order."""
        return np.array([m.value for m in self.members])

    def controller(self, C: np.ndarray, D: np.ndarray) -> Lti:
        """Return the output map ``(C, D)`` on the shared realization as ``u = K y`` (discrete)."""
        K = close_force_input(self.A, self.B, C, D, self.observer.measurements)
        return as_sampled(K, self.sample_time)


def build_sampled_observer(
    spec: Spec, sample_time: float, delay: int, regulator_bandwidth: float
) -> Observer:
    """Return the discrete LQR feedback and Kalman predictor of the sampled SEA with delay.

    The model is the ZOH-sampled SEA followed by ``delay`` states carrying the commanded
    force to the sample where it is applied. The costs are those of
    :func:`sea_hinf.youla.build_observer` (feedback bandwidth ``regulator_bandwidth``; a
    force disturbance of ``max_force`` on motor and link against the sensor noise, with
    covariances ``G G^T T`` and ``N^2 / T`` for the sampled process).
    """
    sea, h = build_sea(spec.sea), sample_time
    Phi, Gamma = zoh_matrices(sea.A, sea.B, h)
    n = Phi.shape[0]
    A = linalg.block_diag(Phi, np.eye(delay, k=-1))
    B2, G = np.zeros((n + delay, 1)), np.zeros((n + delay, Gamma.shape[1]))
    G[:n] = Gamma * spec.sea.max_force
    if delay:
        A[:n, n + delay - 1] = Gamma[:, 0]
        B2[n, 0] = 1.0
    else:
        B2[:n] = Gamma[:, :1]
    sense = spec.weights.sense_matrix()
    C2 = np.hstack([sense, np.zeros((sense.shape[0], delay))])
    k = spec.sea.spring_stiffness
    weight = np.array([[(k / regulator_bandwidth) ** 2 * h]])
    X = linalg.solve_discrete_are(A, B2, k**2 * C2.T @ C2 * h, weight)
    F = np.linalg.solve(weight + B2.T @ X @ B2, B2.T @ X @ A)
    noise = np.diag(spec.synthesis.noise_levels(sense.shape[0]) ** 2) / h
    P = linalg.solve_discrete_are(A.T, C2.T, G @ G.T / h, noise)
    L = A @ P @ C2.T @ np.linalg.inv(C2 @ P @ C2.T + noise)
    names = tuple(f"y_{name}" for name in spec.weights.sense_names())
    return Observer(A, B2, C2, F, L, names)


def build_sampled_basis(
    observer: Observer, poles: Sequence[float], sample_time: float
) -> tuple[Lti, ...]:
    """Return per innovation a constant and ``(1 - p)/(z - p)``, ``p = exp(-a T)``, per pole.

    Poles above the Nyquist frequency ``pi / T`` are dropped: their terms are all but a
    one-sample delay, the same column twice.
    """
    innovations, n_y = observer.innovations, len(observer.innovations)
    kept = [a for a in poles if a * sample_time < np.pi]
    basis = []
    for j in range(n_y):
        row = np.eye(n_y)[j : j + 1]
        basis.append(Lti(np.zeros((0, 0)), np.zeros((0, n_y)), np.zeros((1, 0)), row,
                         innovations, ("v",)))  # fmt: skip
        for a in kept:
            p = np.exp(-a * sample_time)
            basis.append(Lti(np.array([[p]]), (1 - p) * row, np.ones((1, 1)),
                             np.zeros((1, n_y)), innovations, ("v",)))  # fmt: skip
    return tuple(basis)


def unit_circle_grid(sample_time: float) -> np.ndarray:
    """Return the fit's frequencies (rad/s): 0.1 rad/s to just below Nyquist, log-spaced."""
    return np.geomspace(0.1, 0.999 * np.pi / sample_time, SAMPLED_GRID_POINTS)


def respond_sampled(system: Lti, omega: np.ndarray, sample_time: float) -> np.ndarray:
    """Return the discrete frequency response at ``z = exp(j omega T)``, (n_w, p, m)."""
    return as_sampled(system, sample_time).freqresp(omega)


def fit_sampled_member(
    spec: Spec, observer: Observer, basis: Sequence[Lti], sample_time: float, delay: int
) -> np.ndarray:
    """Return the coefficients minimizing the sampled weighted channels' peak on the grid.

    The sampled generalized plant (:func:`sea_hinf.sampled_plant.build_sampled_plant`) closed
    by the observer controller is affine in Q's coefficients; its offset and terms are taken
    on :func:`unit_circle_grid` and the peak minimized by one cone program
    (:func:`sea_hinf.schedule.solve_matching`).
    """
    plant = build_sampled_plant(spec, 1.0 / sample_time, delay)
    maps = build_affine_maps(plant.system, observer, basis)
    omega = unit_circle_grid(sample_time)
    z, w = list(plant.performance), list(plant.exogenous)
    offset = respond_sampled(maps.offset.select(z, w), omega, sample_time)
    left = respond_sampled(maps.to_outputs.select(outputs=z), omega, sample_time)
    right = respond_sampled(maps.innovation.select(inputs=w), omega, sample_time)
    terms = np.stack([left @ respond_sampled(q, omega, sample_time) @ right for q in basis])
    return solve_matching(offset, terms)


def verify_sampled(spec: Spec, controller: Lti, sample_time: float, delay: int) -> float:
    """Return the verified discrete weighted norm of the sampled closed loop.

    Raises
    ------
    DesignError
        The member does not stabilize the sampled loop.
    """
    loop = build_sampled_plant(spec, 1.0 / sample_time, delay).close(controller)
    if bound_spectral_radius(loop.A) >= 1.0:
        raise DesignError("a sampled schedule member does not stabilize its loop",
                          "widen the basis or raise implementation.control_rate_hz")  # fmt: skip
    return sampled_norm(loop)


def sampled_norm(loop: Lti) -> float:
    """Return a Schur-stable discrete system's H-infinity norm: AB13DD on its Cayley transform.

    ``z = (1 + s) / (1 - s)`` maps the unit circle onto the imaginary axis, so the
    continuous system ``A_c = (A - I)(I + A)^-1``, ``B_c = sqrt(2) (I + A)^-1 B``,
    ``C_c = sqrt(2) C (I + A)^-1``, ``D_c = D - C (I + A)^-1 B`` has the same peak gain
    (K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice Hall, 1996,
    section 21.1, the bilinear transformation). AB13DD in continuous time on it gave the
    same norm as AB13DD with DICO = 'D' (:func:`sea_hinf.synthesis.norms.hinf_norm` with
    ``sample_time``; relative difference 5e-11 on a 63-state member's loop) in 51 ms
    instead of 2.2 s: the members' loops have poles near z = 1 (the basis' slowest term).
    """
    n = loop.order
    if n == 0:
        return float(np.linalg.norm(loop.D, 2))
    resolvent = np.linalg.inv(np.eye(n) + loop.A)
    cayley = Lti(
        (loop.A - np.eye(n)) @ resolvent,
        np.sqrt(2.0) * resolvent @ loop.B,
        np.sqrt(2.0) * loop.C @ resolvent,
        loop.D - loop.C @ resolvent @ loop.B,
        loop.inputs,
        loop.outputs,
    )
    return hinf_norm(cayley)


def design_sampled_schedule(
    spec: Spec,
    parameter: str,
    values: Sequence[float],
    rate_hz: float,
    poles: Sequence[float] = SCHEDULE_POLES,
) -> SampledSchedule:
    """Design a family over the target's ``parameter`` for the loop sampled at ``rate_hz``.

    The delay is the spec's ``implementation.computation_delay``.

    Raises
    ------
    DesignError
        A member's sampled H-infinity design fails, or a member does not stabilize its loop.
    """
    h, delay = 1.0 / rate_hz, spec.implementation.computation_delay
    specs = [swept_spec(spec, ((parameter, float(v)),)) for v in values]
    resonance = np.sqrt(spec.sea.spring_stiffness / spec.sea.motor_mass)
    observer = build_sampled_observer(spec, h, delay, REGULATOR_SPEEDUP * resonance)
    optima = [
        synthesize_discrete(build_sampled_plant(s, rate_hz, delay), h, s.synthesis, delay)
        for s in specs
    ]
    anchors = tuple(youla_parameter(observer, o.controller) for o in optima)
    basis = build_sampled_basis(observer, poles, h) + anchors
    A, B = build_common_realization(observer, basis)
    members = []
    for value, variant, optimum in zip(values, specs, optima, strict=True):
        start = time.perf_counter()
        coefficients = fit_sampled_member(variant, observer, basis, h, delay)
        seconds = time.perf_counter() - start
        C, D = build_output_map(observer, basis, coefficients)
        K = as_sampled(close_force_input(A, B, C, D, observer.measurements), h)
        norm = verify_sampled(variant, K, h, delay)
        members.append(SampledMember(float(value), coefficients, C, D, norm, optimum.norm,
                                     seconds))  # fmt: skip
    return SampledSchedule(parameter, spec, h, delay, observer, basis, A, B, tuple(members),
                           tuple(o.controller for o in optima))  # fmt: skip


def interpolation_coordinate(parameter: str, values: np.ndarray) -> np.ndarray:
    """Return the coordinate the output maps are interpolated in: compliance for stiffness.

    The loop's maps are affine in Q, so mixing two members mixes their compliances; in
    ``1 / k`` the mix has the target's static compliance exactly. Measured on
    300/1500/3000/4500 N/m at 10 kHz: interpolating linearly in ``k`` put 900 N/m at 258
    times its own optimum, in compliance at 49 times (3750 N/m: 7.9 and 1.27). Other
    fields (and grids reaching stiffness 0) are interpolated in their value.
    """
    values = np.asarray(values, dtype=float)
    return 1.0 / values if parameter == "stiffness" and np.all(values > 0) else values


def interpolation_weight(coordinates: np.ndarray, value: float) -> tuple[int, float]:
    """Return ``(i, w)``: the coordinate ``value`` lies ``w`` of the way from ``i`` to ``i + 1``.

    ``coordinates`` is monotone (either way); ``w`` is clipped to [0, 1] outside the range.
    The same scan as ``schedule.h``'s, so that both pick the same pair.
    """
    if len(coordinates) == 1:
        return 0, 0.0
    i = 0
    while (
        i + 2 < len(coordinates)
        and (value - coordinates[i + 1]) * (coordinates[i + 1] - coordinates[i]) > 0
    ):
        i += 1
    w = (value - coordinates[i]) / (coordinates[i + 1] - coordinates[i])
    return i, float(min(max(w, 0.0), 1.0))


def interpolate_output_map(
    schedule: SampledSchedule, value: float
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(C, D)`` interpolated between the two grid members around ``value``.

    Linear in :func:`interpolation_coordinate`, clipped to the grid's range. Any such map
    keeps the loop stable for any parameter trajectory within the range: only Q's output
    map changes, and it stays within the members' convex hull.
    """
    coordinates = interpolation_coordinate(schedule.parameter, schedule.values)
    (point,) = interpolation_coordinate(schedule.parameter, np.array([value]))
    i, w = interpolation_weight(coordinates, float(point))
    if w == 0.0:
        return schedule.members[i].C, schedule.members[i].D
    a, b = schedule.members[i], schedule.members[i + 1]
    return (1 - w) * a.C + w * b.C, (1 - w) * a.D + w * b.D
