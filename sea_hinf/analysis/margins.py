"""Classical margins of the loop broken at the motor force: gain, phase and delay margins.

The controller closes ``u = K y`` around the SEA's ``P_yu`` (positive feedback, the paper's
Fig. 3), so the loop transfer in the usual negative-feedback convention is
``L(s) = -K(s) P_yu(s)`` and the closed loop is stable when ``1 + L`` has no zeros in the
closed right half plane. Engineers ask for these numbers first: they say how much motor-force
gain error, phase lag and loop delay (sampling, amplifier, communication) the loop tolerates.

Every crossover is computed exactly, not read off a grid:

- gain crossovers (``|L(jw)| = 1``) are the imaginary eigenvalues of the Hamiltonian matrix
  of the bounded-real lemma at gamma = 1, the test of S. Boyd, V. Balakrishnan and
  P. Kabamba, "A bisection method for computing the H-infinity norm of a transfer matrix and
  related problems", Mathematics of Control, Signals and Systems 2, 207-219 (1989);
- phase crossovers (``L(jw)`` real) are the frequencies where ``Re[jw L(jw)] = 0``, i.e. the
  imaginary-axis zeros of the Popov function of ``s L(s)``
  (:func:`sea_hinf.analysis.passivity.popov_crossings`).

Eigenvalues lose accuracy on high-order loops exactly where two crossings are close (a dip
of ``|L|`` to 0.9918 between 118.8 and 125.5 rad/s came out of the Hamiltonian as an
off-axis quartet on one CPU's design and was missed), so the crossings are also sampled:
``|L(jw)|`` and the phase on a log grid and on scans around every eigenvalue's frequency,
every local extremum refined, every sign change bisected
(:mod:`sea_hinf.analysis.crossings`). Each candidate is then checked against ``L(jw)``
itself, which discards the spurious eigenvalues that poles of ``L`` on the imaginary axis
(the SEA's free rigid-body mode) leave near ``w = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sea_hinf.analysis.crossings import Function, find_roots, scan_around
from sea_hinf.analysis.frequency import frequency_grid
from sea_hinf.analysis.passivity import balance, on_axis_frequencies, popov_zeros
from sea_hinf.lti import Lti

METHOD = (
    "loop broken at the motor force, L = -K P_yu; gain crossovers from the imaginary "
    "eigenvalues of the bounded-real Hamiltonian at gamma = 1, phase crossovers from the "
    "imaginary zeros of the Popov function of s L(s), both also sampled (log grid, scans "
    "around every eigenvalue, refined extrema, bisected sign changes); each checked "
    "against L(jw)"
)
CHECK_TOLERANCE = 1e-6
"""Relative error of ``|L(jw)| - 1`` (gain) or ``Im L / |L|`` (phase) a crossover may have."""
JOIN_WIDTH = 1e-5
"""Relative distance within which an eigenvalue's crossing and a sampled one are the same."""
SAMPLE_POINTS = 800
"""Log-spaced points of the sampled crossover search (plus the scans around eigenvalues)."""


@dataclass(frozen=True)
class Margins:
    """Classical margins of ``L = -K P_yu``; meaningful when ``closed_loop_stable``.

    Attributes
    ----------
    closed_loop_stable
        True when the nominal loop (gain 1, no delay) is stable.
    gain_margin, gain_margin_db, gain_margin_frequency
        The smallest factor above 1 on the loop gain that puts a closed-loop pole on the
        imaginary axis (``inf`` and ``nan`` frequency when none exists), in ratio and dB, and
        its phase crossover, rad/s.
    lower_gain_margin, lower_gain_margin_db, lower_gain_margin_frequency
        The largest such factor below 1 (a conditionally stable loop loses stability when its
        gain drops); ``0`` (``-inf`` dB, ``nan`` frequency) when none exists.
    phase_margin, phase_margin_frequency
        The phase margin of smallest magnitude over the gain crossovers, deg, in
        ``[-180, 180)``, and its gain crossover, rad/s (``inf`` and ``nan`` without one).
    delay_margin, delay_margin_frequency
        The smallest loop delay that puts a closed-loop pole on the imaginary axis,
        ``min over crossovers of (PM mod 360) / w_c``, s, and the crossover it acts at (for
        a sampled loop, a pole on the unit circle, solved for a delay with a fraction of a
        sample: :mod:`sea_hinf.analysis.sampled_margins`; the frequency is then the pole's).
    gain_crossovers, phase_crossovers
        Every frequency with ``|L(jw)| = 1``, and every one with ``L(jw)`` real, rad/s.
    gain_factors
        ``-1 / L(jw)`` at each phase crossover where ``L(jw) < 0`` (and at ``w = 0`` when
        ``L(0)`` is finite and negative): the loop-gain factors at which a closed-loop pole
        is on the axis, sorted.
    method
        How the crossovers were found.
    """

    closed_loop_stable: bool
    gain_margin: float
    gain_margin_db: float
    gain_margin_frequency: float
    lower_gain_margin: float
    lower_gain_margin_db: float
    lower_gain_margin_frequency: float
    phase_margin: float
    phase_margin_frequency: float
    delay_margin: float
    delay_margin_frequency: float
    gain_crossovers: tuple[float, ...]
    phase_crossovers: tuple[float, ...]
    gain_factors: tuple[float, ...]
    method: str


def assess_margins(plant: Lti, controller: Lti) -> Margins:
    """Return the gain, phase and delay margins of the loop broken at the motor force.

    Parameters
    ----------
    plant
        The SEA with its sensors: an input ``u`` and an output for each of the controller's
        inputs (``y_<sensor>``), e.g. :func:`sea_hinf.plant.build_physical_loop_plant` (with
        ``sense`` for a controller such as the baseline). Its other signals are ignored.
    controller
        ``u = K y``, inputs ``y_<sensor>``, one output.

    Raises
    ------
    ValueError
        The plant lacks ``u`` or one of the controller's measurements, or feeds ``u``
        through to a measurement.
    """
    loop = loop_transfer(plant, controller)
    crossings = real_axis_crossings(loop)
    phase_crossovers = crossings[_relative_imaginary(loop, crossings) <= CHECK_TOLERANCE]
    gains = _gain_factors(loop, phase_crossovers)
    gain_crossovers = _gain_crossovers(loop)

    closed = Lti(loop.A - loop.B @ loop.C, loop.B, loop.C, loop.D)  # 1/(1 + L), D_L = 0
    response = _response(loop, gain_crossovers)
    return collect_margins(gains, gain_crossovers, response, phase_crossovers,
                           closed.is_stable(), METHOD)  # fmt: skip


def estimate_delays(response: np.ndarray, gain_crossovers: np.ndarray) -> np.ndarray:
    """The extra delay, s, that turns ``L`` at each gain crossover to -1: its phase margin
    (taken in [0, 360) degrees) over the crossover frequency. Exact for a continuous loop;
    for a sampled one, the first estimate that :mod:`sea_hinf.analysis.sampled_margins`
    solves from."""
    return np.radians(np.remainder(_phase_margins(response), 360.0)) / gain_crossovers


def _phase_margins(response: np.ndarray) -> np.ndarray:
    """The phase margin, degrees, of ``L`` at each gain crossover (its angle from -180)."""
    return np.remainder(np.angle(response, deg=True), 360.0) - 180.0


def collect_margins(
    gains: list[tuple[float, float]],
    gain_crossovers: np.ndarray,
    response: np.ndarray,
    phase_crossovers: np.ndarray,
    closed_loop_stable: bool,
    method: str,
) -> Margins:
    """The margins from the crossovers found (continuous or sampled loop alike).

    ``gains``: ``(-1/L, w)`` at the negative real-axis crossings; ``response``: ``L`` at each
    gain crossover.
    """
    upper = [(k, w) for k, w in gains if k > 1.0]
    lower = [(k, w) for k, w in gains if k < 1.0]
    gm, w_gm = min(upper) if upper else (np.inf, np.nan)
    lgm, w_lgm = max(lower) if lower else (0.0, np.nan)
    margins = _phase_margins(response)
    if margins.size:
        best = int(np.argmin(np.abs(margins)))
        pm, w_pm = float(margins[best]), float(gain_crossovers[best])
        delays = estimate_delays(response, gain_crossovers)
        first = int(np.argmin(delays))
        dm, w_dm = float(delays[first]), float(gain_crossovers[first])
    else:
        pm, w_pm, dm, w_dm = np.inf, np.nan, np.inf, np.nan
    with np.errstate(divide="ignore"):
        return Margins(
            closed_loop_stable=closed_loop_stable,
            gain_margin=float(gm),
            gain_margin_db=float(20 * np.log10(gm)),
            gain_margin_frequency=float(w_gm),
            lower_gain_margin=float(lgm),
            lower_gain_margin_db=float(20 * np.log10(lgm)),
            lower_gain_margin_frequency=float(w_lgm),
            phase_margin=pm,
            phase_margin_frequency=w_pm,
            delay_margin=dm,
            delay_margin_frequency=w_dm,
            gain_crossovers=tuple(float(w) for w in gain_crossovers),
            phase_crossovers=tuple(float(w) for w in phase_crossovers),
            gain_factors=tuple(k for k, _ in sorted(gains)),
            method=method,
        )


def loop_transfer(plant: Lti, controller: Lti) -> Lti:
    """Return ``L = -K P_yu`` (input and output ``u``), strictly proper.

    Raises
    ------
    ValueError
        As :func:`assess_margins`.
    """
    sensors = list(controller.inputs)
    missing = [name for name in ("u", *sensors) if name not in (*plant.inputs, *plant.outputs)]
    if missing:
        raise ValueError(f"the plant has no signal {', '.join(missing)}")
    p = plant.select(outputs=sensors, inputs=["u"])
    if np.any(p.D):
        raise ValueError("the plant feeds the motor force through to a measurement")
    k = controller
    A = np.block([[p.A, np.zeros((p.order, k.order))], [k.B @ p.C, k.A]])
    B = np.vstack([p.B, np.zeros((k.order, 1))])
    C = -np.hstack([k.D @ p.C, k.C])
    return Lti(A, B, C, np.zeros((1, 1)), ("u",), ("u",))


def real_axis_crossings(system: Lti) -> np.ndarray:
    """Return the candidate frequencies ``w > 0`` where a SISO ``G(jw)`` is real, rad/s.

    ``Im G(jw) = 0`` exactly where ``Re[jw (G(jw) - D)] = 0``, so these are the Popov
    crossings of ``s (G(s) - D) = C A (sI - A)^-1 B + C B``, joined by the sign changes of
    ``Im G / |G|`` that sampling finds (on a log grid and around every Popov zero).
    Candidates near poles of ``G`` on the imaginary axis may be spurious: check ``G(jw)``
    before using one.
    """
    A, B, C = system.A, system.B, system.C
    zeros = popov_zeros(Lti(A, B, C @ A, C @ B))
    exact = on_axis_frequencies(zeros)

    def phase(response: np.ndarray) -> np.ndarray:
        return response.imag / np.maximum(np.abs(response), np.finfo(float).tiny)

    def accurate(w: np.ndarray) -> np.ndarray:
        return phase(system.freqresp(w)[:, 0, 0])

    points = _sample_points(system, zeros)
    sampled = find_roots(lambda w: phase(system.scan_response(w)[:, 0, 0]), points, accurate)
    return _joined(sampled, exact, accurate)


def _gain_crossovers(loop: Lti) -> np.ndarray:
    """Frequencies where ``|L(jw)| = 1``: imaginary eigenvalues of ``[[A, BB'], [-C'C, -A']]``,
    and the sign changes of ``log |L(jw)|`` found by sampling around every eigenvalue."""
    A, B, C = loop.A, loop.B, loop.C
    if not loop.order:
        return np.array([])
    hamiltonian = np.block([[A, B @ B.T], [-C.T @ C, -A.T]])
    eigenvalues = np.linalg.eigvals(balance(hamiltonian)[0])  # LAPACK's, without scipy's
    # cast of its scaling to integers, which warned on loops with gains of 1e12

    def gain(response: np.ndarray) -> np.ndarray:
        return np.log(np.maximum(np.abs(response[:, 0, 0]), np.finfo(float).tiny))

    def accurate(w: np.ndarray) -> np.ndarray:
        return gain(loop.freqresp(w))

    points = _sample_points(loop, eigenvalues)
    sampled = find_roots(lambda w: gain(loop.scan_response(w)), points, accurate)
    candidates = _joined(sampled, on_axis_frequencies(eigenvalues), accurate)
    magnitude = np.abs(_response(loop, candidates))
    return candidates[np.abs(magnitude - 1.0) <= CHECK_TOLERANCE]


def _sample_points(system: Lti, eigenvalues: np.ndarray) -> np.ndarray:
    """A log grid around the system's poles, and scans around every eigenvalue's frequency."""
    grid = frequency_grid(system, points=SAMPLE_POINTS)
    return np.union1d(grid, scan_around(eigenvalues))


def _gain_factors(loop: Lti, phase_crossovers: np.ndarray) -> list[tuple[float, float]]:
    """``(-1/L(jw), w)`` at the crossings of the negative real axis, with ``w = 0`` if finite."""
    frequencies = phase_crossovers
    if loop.order and abs(np.linalg.det(loop.A)) > 0 and np.linalg.cond(loop.A) < 1e12:
        frequencies = np.concatenate([[0.0], frequencies])
    values = _response(loop, frequencies).real
    return [(float(-1.0 / v), float(w)) for v, w in zip(values, frequencies, strict=True) if v < 0]


def _relative_imaginary(loop: Lti, omega: np.ndarray) -> np.ndarray:
    response = _response(loop, omega)
    return np.abs(response.imag) / np.maximum(np.abs(response), np.finfo(float).tiny)


def _response(loop: Lti, omega: np.ndarray) -> np.ndarray:
    return loop.freqresp(np.asarray(omega, dtype=float))[:, 0, 0]


def _joined(sampled: np.ndarray, exact: np.ndarray, residual: Function) -> np.ndarray:
    """The sampled roots and the eigenvalues' roots, sorted, each pair of the two within
    ``JOIN_WIDTH`` of each other replaced by the one with the smaller ``|residual|`` (an
    eigenvalue's frequency can be the less accurate: 2e-7 off in ``|L| - 1`` on a paper
    loop, against 1e-13 for the sampled root bisected on the balanced solve)."""
    found = np.sort(np.concatenate([sampled, exact]))
    if not found.size:
        return found
    error = np.abs(residual(found))
    distinct: list[float] = [float(found[0])]
    best = [error[0]]
    for w, e in zip(found[1:], error[1:], strict=True):
        if w - distinct[-1] > JOIN_WIDTH * w:
            distinct.append(float(w))
            best.append(e)
        elif e < best[-1]:
            distinct[-1], best[-1] = float(w), e
    return np.array(distinct)
