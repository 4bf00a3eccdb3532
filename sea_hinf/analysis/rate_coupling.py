"""Coupled stability at the loop rate: the controller that runs, against the environments.

A robot runs the discrete controller, one or more samples late. Here the SEA and each
passive environment ``m s^2 + b s + k`` at the link are sampled together with a zero-order
hold (exactly: the environment is continuous, only the force is held), the discrete
controller closes the loop with its computation delay
(:func:`sea_hinf.sampled_plant.sampled_loop_matrices`), and the loop is stable when the
spectral radius is below 1. The environment enters the sampled transition through a matrix
exponential, not as a rank-one term, so the continuous route's exact crossings do not carry
over: the class is sampled, every (mass, damping) line of the class's grid on a log grid of
stiffnesses with 0 and the class's ends. Each line's stiffest wall is then where a pole
crosses the unit circle in its first unstable grid interval, solved by Brent's method on the
spectral radius to 1e-10 relative (the circle's counterpart of the continuous route's exact
crossing of the axis). That the grid misses no unstable band below it is sampled, so a
verdict "stable" is a sampled one, and the report says so (the tests hold it against loops
closed by hand on a stiffness grid 2.5 times finer and on random environments). With
``certify`` (the spec's ``environment.certify_stiffness``) every stiffness of each line up to
its wall, or to the class's stiffest, is proven stable instead
(:mod:`sea_hinf.analysis.stiffness_certificate`), and "stable" then needs that proof on
every line.

Light undamped contacts put coupled poles within 1e-5 to 1e-7 of the circle, and a
conservative loop (no damping anywhere) puts them on it: a radius computed just below 1 is
then rounding, not stability. An environment counts as stable only when its radius plus
the eigenvalue's rounding bound (LAPACK's ``p(n) eps ||A|| / rcond`` on the balanced matrix,
:func:`sea_hinf.sampled_plant.bound_spectral_radii`, as for every discrete verdict) is below
1; otherwise it is in doubt and counts as unstable, with that upper bound (at least 1) as
its radius.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import linalg, optimize

from sea_hinf.analysis.coupled import Environment, EnvironmentClass
from sea_hinf.analysis.stiffness_certificate import certify_intervals, cover_lines
from sea_hinf.lti import Lti
from sea_hinf.plant import CONTROL, build_physical_loop_plant
from sea_hinf.quantities import Units
from sea_hinf.sampled_plant import SampledSea, bound_spectral_radii, sampled_loop_matrices
from sea_hinf.spec import Spec
from sea_hinf.spec_fields import STATE_NAMES

STIFFNESS_POINTS = 24
"""Log-spaced stiffnesses per line (plus 0 and the class's ends): a factor 1.8 apart over
six decades. Each point costs a matrix exponential (about 0.2 ms)."""
WALL_TOLERANCE = 1e-10
"""Relative tolerance of a wall's crossing of the unit circle (Brent's method: 6 to 13
spectral radii a line, 8 at the median); the wall reported is the first of 2, 20, ..., 2e4
times this below it that is tested stable, out of the crossing's rounding doubt."""
METHOD = (
    "the SEA and each environment ZOH-sampled together, the discrete controller with its "
    "computation delay, stable when the spectral radius plus its rounding bound is below 1 "
    "(within it: in doubt, counted unstable); sampled on the class's "
    "(mass, damping) grid and a log stiffness grid, the crossing of the unit circle in each "
    "line's first unstable grid interval solved (Brent's method on the spectral radius)"
)
CERTIFIED = (
    "; every stiffness of each line up to its certified end proven stable by a Lyapunov "
    "function per stiffness interval (sea_hinf/analysis/stiffness_certificate.py)"
)


@dataclass(frozen=True)
class RateCoupling:
    """The discrete loop against an environment class, at one rate and delay.

    Attributes
    ----------
    stable
        True when every sampled environment gives a spectral radius below 1 by more than
        its rounding bound.
    rate_hz, delay
        The loop rate and the computation delay in samples.
    environments, unstable
        How many environments were sampled, and how many of them were unstable.
    worst, radius
        The environment of the largest spectral radius found, and that radius (for an
        environment in rounding doubt, the radius plus its bound: at least 1).
    walls
        Per (mass, damping) line: ``(mass, damping, stiffest stable wall)`` (``inf`` when no
        stiffness of the class destabilizes it, ``0`` when the line is unstable at 0); empty
        when the caller asked for no walls.
    certified
        With ``certify``: per line of ``walls``, the stiffness up to which every stiffness of
        the line is proven stable: just below its wall, ``inf`` when proven up to the class's
        stiffest; empty without.
    method
        How the verdict was reached.
    """

    stable: bool
    rate_hz: float
    delay: int
    environments: int
    unstable: int
    worst: Environment
    radius: float
    walls: tuple[tuple[float, float, float], ...]
    certified: tuple[float, ...] = ()
    method: str = METHOD

    @property
    def unproven(self) -> tuple[tuple[float, float, float], ...]:
        """``(mass, damping, proven up to)`` of each line that no stiffness of the class
        destabilizes on the grid but whose certificate stops short: the verdict's doubt
        (none when an environment of the class is unstable: that verdict is not in doubt)."""
        if not self.certified or self.unstable:
            return ()
        return tuple((mass, damping, end)
                     for (mass, damping, wall), end in zip(self.walls, self.certified, strict=True)
                     if math.isinf(wall) and not math.isinf(end))  # fmt: skip

    def describe_doubt(self, units: Units) -> str:
        """The doubt as a clause for a message, in the actuator's units ('' without one)."""
        if not self.unproven:
            return ""
        mass, damping, end = self.unproven[0]
        return (f"not proven between the sampled stiffnesses on {len(self.unproven)} line(s) of "
                f"constant mass and damping (first {units.environment(mass, damping, end)}: "
                "proven up to that stiffness)")  # fmt: skip


def assess_rate_coupling(
    spec: Spec,
    controller: Lti,
    sample_time: float,
    delay: int,
    environment: EnvironmentClass,
    walls: bool = True,
    certify: bool = False,
) -> RateCoupling:
    """Decide whether the discrete ``controller`` stays stable against the class at its rate.

    Parameters
    ----------
    spec
        The SEA and the controller's sensors (for the baseline: the spec with the
        baseline's sensors, :meth:`sea_hinf.spec.Spec.with_sensors`).
    controller
        ``u[k] = C x[k] + D y[k]``, ``x[k+1] = A x[k] + B y[k]`` on the measurements
        (``y_<sensor>``), run every ``sample_time`` s, ``u[k]`` applied ``delay`` samples late.
        A static controller (order 0, e.g. the passivity-based baseline's gains) is its own
        discrete form.
    walls
        Solve each line's stiffest stable wall (a quarter to a half of the time on the
        paper's sampled designs; ``walls`` is empty without it). The verdict, the count and
        the worst environment come from the grid either way: a caller that shows no walls
        (``schedule.md``) skips the crossings.
    certify
        Prove every stiffness between the grid points, up to each line's wall or the
        class's stiffest (:mod:`sea_hinf.analysis.stiffness_certificate`; implies
        ``walls``). A line that no stiffness of the class destabilizes on the grid but whose
        proof stops short leaves the verdict in doubt: not stable. It costs seconds, not
        the grid's fraction of one (measured in ``make bench``).
    """
    plant = build_physical_loop_plant(spec)
    columns = [plant.inputs.index(CONTROL), plant.inputs.index("F_ext")]
    Cy = plant.C[[plant.outputs.index(name) for name in controller.inputs]]
    link_mass = spec.sea.link_mass
    q, v = STATE_NAMES.index("link_position"), STATE_NAMES.index("link_velocity")
    n = plant.A.shape[0]

    def transitions(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
        """``[[A T, B T], [0, 0]]`` of the SEA with each environment (one per entry), the
        motor force then F_ext held."""
        A = np.repeat(plant.A[None], len(stiffness), axis=0)
        B = np.repeat(plant.B[None][:, :, columns], len(stiffness), axis=0)
        share = link_mass / (link_mass + mass)  # the link's equation over its new mass
        A[:, v] *= share[:, None]
        B[:, v] *= share[:, None]
        A[:, v, q] -= stiffness / (link_mass + mass)
        A[:, v, v] -= damping / (link_mass + mass)
        block = np.zeros((len(stiffness), n + 2, n + 2))
        block[:, :n, :n], block[:, :n, n:] = A * sample_time, B * sample_time
        return block

    def loops(held: np.ndarray) -> np.ndarray:
        """The loop matrices of held transitions ``[Phi, Gamma]`` (any leading dimensions)."""
        sea = SampledSea(held[..., :n], held[..., n:], Cy, sample_time, delay)
        return sampled_loop_matrices(sea, controller)[0]

    def radius(mass: float, damping: float, stiffness: np.ndarray) -> np.ndarray:
        """Spectral radii of the loop with one mass and damping, for each stiffness."""
        stiffness = np.atleast_1d(np.asarray(stiffness, dtype=float))
        count = len(stiffness)
        flow = linalg.expm(transitions(np.full(count, mass), np.full(count, damping), stiffness))
        return bound_spectral_radii(loops(flow[:, :n]))  # one batched ZOH for the line

    k_low, k_high = environment.stiffness
    low = max(k_high * 1e-6, 1.0) if k_low == 0 else k_low
    grid = np.unique(np.concatenate([[k_low, k_high], np.geomspace(low, k_high, STIFFNESS_POINTS)]))
    count = unstable = 0
    worst, largest = Environment(0.0, 0.0, 0.0), -math.inf
    lines = []
    for mass, damping in itertools.product(environment.masses(), environment.dampings()):
        radii = radius(mass, damping, grid)
        count += len(grid)
        unstable += int(np.sum(radii >= 1.0))
        best = int(np.argmax(radii))
        if radii[best] > largest:
            largest, worst = float(radii[best]), Environment(float(mass), float(damping),
                                                             float(grid[best]))  # fmt: skip
        if walls or certify:
            lines.append((float(mass), float(damping), _wall(radius, mass, damping, grid, radii)))
    certified: tuple[float, ...] = ()
    if certify:
        ends = [k_high if math.isinf(wall) else wall for _, _, wall in lines]
        grids = [np.unique(np.append(grid[grid < end], end)) for end in ends]
        masses = np.array([mass for mass, _, _ in lines])
        dampings = np.array([damping for _, damping, _ in lines])
        held = _held_inputs(loops, n)
        ones, zeros = np.ones(len(lines)), np.zeros(len(lines))
        # the change per unit of stiffness, read off the transition (which is affine in it)
        directions = transitions(masses, dampings, ones) - transitions(masses, dampings, zeros)

        def certify_batch(line: np.ndarray, centre: np.ndarray, half: np.ndarray) -> np.ndarray:
            X = transitions(masses[line], dampings[line], centre)[:, : n + 1, : n + 1]
            N = directions[line][:, : n + 1, : n + 1]
            return certify_intervals(X, N, half, lambda S: loops(_with_force(S)), held)

        ends = cover_lines(certify_batch, grids)
        certified = tuple(math.inf if end >= k_high else float(end) for end in ends)
    return RateCoupling(
        stable=unstable == 0 and all(math.isinf(end) for end in certified),
        rate_hz=1.0 / sample_time,
        delay=delay,
        environments=count,
        unstable=unstable,
        worst=worst,
        radius=largest,
        walls=tuple(lines),
        certified=certified,
        method=METHOD + CERTIFIED if certify else METHOD,
    )


def _with_force(held: np.ndarray) -> np.ndarray:
    """``[Phi, Gamma_u]`` with a zero F_ext column appended (the certificate leaves F_ext
    out: it does not enter the loop matrix)."""
    return np.concatenate([held, np.zeros((*held.shape[:-1], 1))], axis=-1)


def _held_inputs(loops: Callable[[np.ndarray], np.ndarray], n: int) -> np.ndarray:
    """``W``: the SEA's state and the force the hold applies, ``[x; u_applied] = W x``, for
    the loop's state ``x`` (the SEA's first; the force: the oldest delay state, or the
    controller's command itself without delay), read off the loop's affine map."""
    probe = np.zeros((n, n + 2))
    probe[:, n] = 1.0  # Gamma_u of ones: the loop's rows then carry u_applied's row
    base = loops(np.zeros((n, n + 2)))
    force = (loops(probe) - base)[0]
    W = np.zeros((n + 1, base.shape[-1]))
    W[:n, :n] = np.eye(n)
    W[n] = force
    return W


def _wall(
    radius: Callable[[float, float, np.ndarray], np.ndarray],
    mass: float,
    damping: float,
    grid: np.ndarray,
    radii: np.ndarray,
) -> float:
    """The stiffest stable wall of a line: in its first unstable grid interval, a
    stiffness at which the spectral radius reaches 1 (:data:`WALL_TOLERANCE`; a narrower
    unstable band inside the interval is what stays sampled), on its stable side: the
    first stiffness 2e-10, 2e-9, ... 2e-6 below it that is stable and not in
    rounding doubt (the interval's stable end if none is)."""
    bad = np.flatnonzero(radii >= 1.0)
    if not bad.size:
        return math.inf
    first = int(bad[0])
    if first == 0:
        return 0.0
    good, poor = float(grid[first - 1]), float(grid[first])

    def excess(stiffness: float) -> float:
        return float(radius(mass, damping, np.array([stiffness]))[0]) - 1.0

    crossing = optimize.brentq(excess, good, poor, xtol=1e-300, rtol=WALL_TOLERANCE)
    for step in 2.0 * WALL_TOLERANCE * 10.0 ** np.arange(5):  # out of the crossing's doubt
        below = crossing * (1.0 - step)
        if below <= good:
            break
        if excess(below) < 0.0:
            return below
    return good
