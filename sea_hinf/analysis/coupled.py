"""Coupled stability: the closed loop against a class of passive environments at the link.

The environment is a mass-damper-spring ``Z_e(s) = m_e s^2 + b_e s + k_e`` pushing back on
the link, ``F_ext = -(m_e q'' + b_e q' + k_e q)``. With the loop ``x' = A x + b F_ext``,
``q = c_q x`` and ``q' = c_v x`` this is static state feedback,

    ``A_cl = A - g (m_e c_v A + b_e c_v + k_e c_q)``, ``g = b / (1 + m_e c_v b)``,

well posed because ``c_v b = 1/m_L > 0`` (the force reaches the link acceleration through
the link mass alone), so ``1 + m_e c_v b > 0`` for every ``m_e >= 0``.

What is proven and what is sampled. Along each line of constant ``(m_e, b_e)`` the stiffness
enters as a rank-one term, ``det(sI - A_cl) = det(sI - A_0) (1 + k_e G(s))`` with
``G(s) = c_q (sI - A_0)^-1 g`` the compliance of the loop already coupled to ``m_e`` and
``b_e``. A coupled pole is on the imaginary axis at ``s = jw`` exactly when
``k_e = -1/G(jw)``, which needs ``G(jw)`` real and negative: the crossing stiffnesses are
``-1/G(jw)`` at the frequencies where the Nyquist plot of ``G`` crosses the negative real
axis, found as eigenvalues (:func:`sea_hinf.analysis.margins.real_axis_crossings`), not on a
grid. Between consecutive crossings the number of unstable poles is constant, so one
eigenvalue test per interval gives the exact set of stable stiffnesses on that line, from 0
to infinity. This is the Nyquist argument (H. Nyquist, "Regeneration theory", Bell System
Technical Journal 11, 126-147, 1932) with the stiffness as loop gain, per line of the class;
the coupled-stability question is that of J. E. Colgate and N. Hogan, "Robust control of
dynamically interacting systems", International Journal of Control 48(1), 65-88 (1988).

The lines sample the masses and dampings on a grid that includes the class's ends (the stiff
light lightly damped corner, where these loops fail, is always on it); they give the
boundary the reports draw. The verdict over the whole box is decided by one frequency sweep
(the same Nyquist argument with all three parameters at once): a coupled pole is at ``jw``
exactly when ``m_e (jw)^2 + b_e jw + k_e = Z(w) := -1/G_0(jw)``, ``G_0`` the loop's own
compliance, i.e. when ``b_e = Im Z / w`` and ``k_e - m_e w^2 = Re Z``. The box is connected
and stable at its least corner, so it is stable throughout exactly when no ``w > 0`` has
``b_lo <= Im Z / w <= b_hi`` and ``k_lo - m_hi w^2 <= Re Z <= k_hi - m_lo w^2``; those four
inequalities are sampled, refined and bisected (:mod:`sea_hinf.analysis.crossings`), and a
frequency that meets them names an environment of the class with a pole on the axis (a mass
between the sampled masses hid such a band: 0.527 kg, 0 to 10 N s/m, 5e4 to 7.5e4 N/m). The
verdict is "stable" only when the lines, the sweep, the growth rates and the reference grid
all agree. The worst environment and its growth rate are the largest coupled-pole real part
over the lines' grid, a log stiffness grid with a probe inside every unstable interval, two
finer grids around the best stiffness, and the sweep's environment: sampled, not proven.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np

from sea_hinf.analysis.coupling import Coupling, StiffnessLine, probe_between
from sea_hinf.analysis.crossings import negative_intervals, scan_around
from sea_hinf.analysis.frequency import frequency_grid
from sea_hinf.analysis.passivity import popov_zeros
from sea_hinf.lti import Lti

METHOD = (
    "environment m s^2 + b s + k at the link as state feedback; on each (m, b) line of a "
    "mass x damping grid, the exact stiffnesses where a coupled pole crosses the imaginary "
    "axis (k = -1/G(jw) where the loop's coupled compliance G is real and negative), with "
    "one eigenvalue test per interval between them; the whole box by one frequency sweep "
    "for an environment with m (jw)^2 + b jw + k = -1/G(jw) (sampled, refined, bisected); "
    "stable only when the lines, the sweep, the growth rates and the reference grid agree"
)
SWEEP_POINTS = 800
"""Log-spaced points of the box sweep (plus scans around every loop pole and Popov zero)."""
SWEEP_TOLERANCE = 1e-9
"""Share of their scale by which the sweep's four inequalities may fail and still count as
met (rounding): in doubt, an environment on the boundary counts as a crossing."""
ISSUE_MASSES = (0.0, 0.1, 0.5, 1.0, 5.0, 20.0)
ISSUE_DAMPINGS = (0.0, 1.0, 10.0, 100.0)
ISSUE_STIFFNESSES = (0.0, 1e2, 1e3, 1e4, 1e5, 1e6)
"""The 144-environment grid of docs/design-note.md, section "Known limits", for comparison."""
STIFFNESS_SAMPLES = 12
"""Stiffnesses per (m, b) line, log-spaced, searched for the worst growth rate (then refined)."""
STIFFNESS_CAP = 100.0
"""Crossings are sought up to this factor times the class's largest stiffness (at least 1 N/m):
beyond it eigenvalues lose accuracy, and a limit of ``inf`` means none destabilizes up to there."""


@dataclass(frozen=True)
class EnvironmentClass:
    """Passive environments ``m s^2 + b s + k`` with each parameter in a ``(low, high)`` range.

    The defaults span the issue's class: up to a 20 kg load, 100 N s/m of damping and a
    1e6 N/m wall. Widen ``stiffness`` for stiffer contact (metal on metal), narrow ``mass``
    when the actuator only ever touches light objects. The grid sizes trade analysis time
    (about linear in ``mass_points * damping_points``) for resolution of the sampled axes.

    Raises
    ------
    ValueError
        A range is not ``0 <= low <= high < inf``, or a grid has fewer than 2 points.
    """

    mass: tuple[float, float] = (0.0, 20.0)
    damping: tuple[float, float] = (0.0, 100.0)
    stiffness: tuple[float, float] = (0.0, 1e6)
    mass_points: int = 21
    damping_points: int = 5

    def __post_init__(self) -> None:
        for name in ("mass", "damping", "stiffness"):
            low, high = getattr(self, name)
            if not 0.0 <= low <= high < math.inf:
                raise ValueError(
                    f"environment {name}: need 0 <= low <= high < inf, got {low, high}"
                )
        if min(self.mass_points, self.damping_points) < 2:
            raise ValueError("environment grids need at least 2 points (the ends)")

    def contains(self, mass: float, damping: float, stiffness: float) -> bool:
        """True when the environment lies in the class (ends included)."""
        return all(
            low <= value <= high
            for value, (low, high) in zip(
                (mass, damping, stiffness), (self.mass, self.damping, self.stiffness), strict=True
            )
        )

    def masses(self) -> np.ndarray:
        """The sampled masses, kg: the ends and a log grid between (ascending)."""
        return _axis(*self.mass, self.mass_points)

    def dampings(self) -> np.ndarray:
        """The sampled dampings, N s/m: the ends and a log grid between (ascending)."""
        return _axis(*self.damping, self.damping_points)


@dataclass(frozen=True)
class Environment:
    """One passive environment: mass kg, damping N s/m, stiffness N/m."""

    mass: float
    damping: float
    stiffness: float


@dataclass(frozen=True)
class CoupledStability:
    """The closed loop against an environment class.

    Attributes
    ----------
    stable
        True when on every sampled (mass, damping) line the coupled loop is stable for every
        stiffness of the class (exact along the line), the box sweep finds no environment of
        the class with a pole on the axis, and no growth rate computed is positive.
    environment
        The class checked.
    worst
        The environment with the largest coupled-pole real part found (the least stable one
        when all are stable).
    growth_rate
        That real part, 1/s: positive is the growth rate of the instability, negative the
        slowest decay.
    lines
        The exact stiffness boundary on every (mass, damping) line, masses outer.
    masses, dampings
        The sampled axes, kg and N s/m.
    grid_unstable, grid_size
        Unstable environments on the issue's 144-point grid (:data:`ISSUE_MASSES` etc.).
    method
        How the verdict was reached.
    crossing, crossing_frequency
        An environment of the class with a coupled pole on the imaginary axis, and that
        pole's frequency, rad/s, found by the box sweep (``None`` and ``nan`` if none).
    """

    stable: bool
    environment: EnvironmentClass
    worst: Environment
    growth_rate: float
    lines: tuple[StiffnessLine, ...]
    masses: np.ndarray
    dampings: np.ndarray
    grid_unstable: int
    grid_size: int
    method: str
    crossing: Environment | None = None
    crossing_frequency: float = math.nan

    def limits(self) -> np.ndarray:
        """Return the stiffness limits (N/m) as an array of shape (masses, dampings).

        Column 0 is the class's least damping (an undamped wall by default), column -1 its
        largest: the two boundaries a report shows per mass.
        """
        return np.array([line.limit for line in self.lines]).reshape(
            len(self.masses), len(self.dampings)
        )


def assess_coupled_stability(
    loop: Lti, environment: EnvironmentClass | None = None
) -> CoupledStability:
    """Decide whether ``loop`` stays stable coupled to every environment of a class.

    Parameters
    ----------
    loop
        A closed loop with F_ext as first input and ``link_position`` and ``link_velocity``
        outputs without feedthrough, e.g. :attr:`sea_hinf.pipeline.Evaluation.loop` of the
        H-infinity design or of the baseline.
    environment
        The class; by default :class:`EnvironmentClass` ().

    Raises
    ------
    ValueError
        The loop lacks those outputs, or they feed F_ext through.
    """
    environment = environment or EnvironmentClass()
    coupling = Coupling.of(loop)
    masses, dampings = environment.masses(), environment.dampings()
    k_low, k_high = environment.stiffness
    samples = np.unique(np.concatenate([[k_low, k_high], _axis(k_low, k_high, STIFFNESS_SAMPLES)]))
    cap = STIFFNESS_CAP * max(k_high, 1.0)
    pairs = [(float(m), float(b)) for m, b in itertools.product(masses, dampings)]
    lines = coupling.stiffness_lines(pairs, cap)
    covered = [
        any(lo <= k_low and k_high <= hi for lo, hi in line.stable_intervals) for line in lines
    ]
    # The worst environment is the largest sampled growth rate. When a line is unstable
    # inside the class, that maximum is positive, so no stiffness inside a stable interval
    # (every rate negative) can hold it: only the unstable lines are searched, at their
    # stiffnesses outside the stable intervals, in the same order (the same result; the
    # others count as -inf).
    pruned = not all(covered)
    searched = [i for i, ok in enumerate(covered) if not ok] or range(len(lines))
    points = [
        np.sort(np.concatenate([samples, _unstable_probes(lines[i], k_low, k_high)]))
        for i in searched
    ]
    kept = [
        _outside(lines[i].stable_intervals, p) if pruned else np.ones(len(p), bool)
        for i, p in zip(searched, points, strict=True)
    ]
    found = coupling.growth_rates_of(
        [(*pairs[i], p[keep]) for i, p, keep in zip(searched, points, kept, strict=True)]
    )
    rates = [np.full(len(p), -math.inf) for p in points]
    for line_rates, keep, values in zip(rates, kept, found, strict=True):
        line_rates[keep] = values
    worst, growth = None, -math.inf
    for i, at, line_rates in zip(searched, points, rates, strict=True):
        best = int(np.argmax(line_rates))
        if line_rates[best] > growth:
            growth = float(line_rates[best])
            worst = Environment(*pairs[i], float(at[best]))
            window = (at[max(best - 1, 0)], at[min(best + 1, len(at) - 1)])
    worst, growth = _refine(coupling, worst, growth, window)
    grid = [
        (m, b, np.array(ISSUE_STIFFNESSES))
        for m, b in itertools.product(ISSUE_MASSES, ISSUE_DAMPINGS)
    ]
    grid_rates = coupling.growth_rates_of(grid)
    unstable = sum(int(np.sum(r >= 0)) for r in grid_rates)
    contradicted = any(  # an unstable reference environment that lies inside the class
        environment.contains(m, b, k)
        for (m, b, ks), r in zip(grid, grid_rates, strict=True)
        for k in ks[r >= 0]
    )
    crossing, at = _box_crossing(coupling, environment)
    if crossing is not None:
        worst, growth = _worse(coupling, crossing, worst, growth)
    return CoupledStability(
        stable=all(covered) and crossing is None and growth < 0 and not contradicted,
        environment=environment,
        worst=worst,
        growth_rate=growth,
        lines=tuple(lines),
        masses=masses,
        dampings=dampings,
        grid_unstable=unstable,
        grid_size=len(ISSUE_MASSES) * len(ISSUE_DAMPINGS) * len(ISSUE_STIFFNESSES),
        method=METHOD,
        crossing=crossing,
        crossing_frequency=at,
    )


def _box_crossing(
    coupling: Coupling, environment: EnvironmentClass
) -> tuple[Environment | None, float]:
    """An environment of the class with a coupled pole at ``jw``, and ``w``; or ``(None, nan)``.

    The four inequalities of the module docstring, each scaled to order one, as one function
    ``phi(w) = min(...)``: the box holds a pole on the axis at ``w`` exactly when
    ``phi(w) >= 0``. ``phi`` is sampled on a log grid and around every loop pole and Popov
    zero of the admittance, and its local maxima are refined.
    """
    (m_lo, m_hi), (b_lo, b_hi), (k_lo, k_hi) = (
        environment.mass,
        environment.damping,
        environment.stiffness,
    )
    compliance = Lti(coupling.A, coupling.b[:, None], coupling.c_q[None], np.zeros((1, 1)))
    admittance = Lti(coupling.A, coupling.b[:, None], coupling.c_v[None], np.zeros((1, 1)))

    def phi(w: np.ndarray) -> np.ndarray:
        g = compliance.scan_response(w)[:, 0, 0]
        z = -1.0 / np.where(g == 0, np.finfo(float).tiny, g)
        damping, spring = z.imag / w, z.real
        b_scale = np.abs(damping) + b_hi + np.finfo(float).tiny
        k_scale = np.abs(spring) + k_hi + m_hi * w**2 + np.finfo(float).tiny
        return (
            np.min(
                [
                    (damping - b_lo) / b_scale,
                    (b_hi - damping) / b_scale,
                    (spring - k_lo + m_hi * w**2) / k_scale,
                    (k_hi - m_lo * w**2 - spring) / k_scale,
                ],
                axis=0,
            )
            + SWEEP_TOLERANCE
        )

    poles = np.linalg.eigvals(coupling.A)
    points = np.union1d(
        frequency_grid(compliance, points=SWEEP_POINTS),
        scan_around(np.concatenate([poles, popov_zeros(admittance)])),
    )
    found = negative_intervals(lambda w: -phi(w), points)
    if not found:
        return None, math.nan
    candidates = np.concatenate([np.geomspace(low, max(low, high), 33) for low, high in found])
    w = float(candidates[int(np.argmax(phi(candidates)))])  # the deepest inside the box
    z = -1.0 / compliance.freqresp(np.array([w]))[0, 0, 0]
    damping = float(np.clip(z.imag / w, b_lo, b_hi))
    mass, stiffness = m_lo, z.real + m_lo * w**2  # k - m w^2 = Re Z, inside the box
    if stiffness < k_lo:
        mass, stiffness = min((k_lo - z.real) / w**2, m_hi), k_lo
    stiffness = float(np.clip(stiffness, k_lo, k_hi))
    return Environment(float(mass), damping, stiffness), w


def _worse(
    coupling: Coupling, crossing: Environment, worst: Environment, growth: float
) -> tuple[Environment, float]:
    """The sampled worst, or the sweep's environment and its neighbours if they grow faster.

    The sweep's environment has a pole on the axis (rate about 0); the instability lies
    beside it, a little stiffer or softer, so stiffnesses within 1 % of it are tried too.
    """
    stiffness = crossing.stiffness * np.array([0.99, 0.999, 1.0, 1.001, 1.01])
    rates = coupling.growth_rates(crossing.mass, crossing.damping, stiffness)
    best = int(np.argmax(rates))
    if rates[best] > growth:
        return replace(crossing, stiffness=float(stiffness[best])), float(rates[best])
    return worst, growth


def _refine(
    coupling: Coupling, worst: Environment, growth: float, window: tuple[float, float]
) -> tuple[Environment, float]:
    """Search the worst line between the best sample's neighbours, twice, on finer grids."""
    low, high = window
    for _ in range(2):
        points = _axis(low, high, 17)
        rates = coupling.growth_rates(worst.mass, worst.damping, points)
        best = int(np.argmax(rates))
        if rates[best] > growth:
            growth, worst = float(rates[best]), replace(worst, stiffness=float(points[best]))
        low, high = points[max(best - 1, 0)], points[min(best + 1, len(points) - 1)]
    return worst, growth


def _unstable_probes(line: StiffnessLine, low: float, high: float) -> np.ndarray:
    """A stiffness inside each unstable interval of ``line`` that meets ``[low, high]``.

    The stiffness grid may miss a narrow unstable band; these probes make the worst case
    unstable whenever the verdict is.
    """
    bounds = np.array([0.0, *itertools.chain.from_iterable(line.stable_intervals), math.inf])
    a, b = np.maximum(bounds[::2], low), np.minimum(bounds[1::2], high)
    a, b = a[a <= b], b[a <= b]
    return np.where(a < b, probe_between(a, b), a)


def _outside(intervals: tuple[tuple[float, float], ...], stiffness: np.ndarray) -> np.ndarray:
    """True for each stiffness not strictly inside one of the (stable) ``intervals``."""
    inside = np.zeros(len(stiffness), bool)
    for low, high in intervals:
        inside |= (stiffness > low) & (stiffness < high)
    return ~inside


def _axis(low: float, high: float, points: int) -> np.ndarray:
    """``points`` values from ``low`` to ``high``: log-spaced, with 0 and the floor joined.

    A zero lower end is kept and the log grid starts at ``high / 1000``: the effect of an
    environment parameter is relative to the actuator's own, so tiny values add nothing.
    Two points are the two ends (a log grid of one point would be its start, not ``high``).
    """
    if high == low:
        return np.array([low])
    if low > 0:
        return np.geomspace(low, high, points)
    return np.concatenate([[0.0], np.geomspace(high * (1e-3 if points > 2 else 1.0), high,
                                               points - 1)])  # fmt: skip
