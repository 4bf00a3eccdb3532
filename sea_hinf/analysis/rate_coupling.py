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
closed by hand on a stiffness grid 2.5 times finer and on random environments).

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
from sea_hinf.lti import Lti
from sea_hinf.plant import CONTROL, build_physical_loop_plant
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
    method: str = METHOD


def assess_rate_coupling(
    spec: Spec,
    controller: Lti,
    sample_time: float,
    delay: int,
    environment: EnvironmentClass,
    walls: bool = True,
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
    """
    plant = build_physical_loop_plant(spec)
    columns = [plant.inputs.index(CONTROL), plant.inputs.index("F_ext")]
    Cy = plant.C[[plant.outputs.index(name) for name in controller.inputs]]
    link_mass = spec.sea.link_mass
    q, v = STATE_NAMES.index("link_position"), STATE_NAMES.index("link_velocity")

    def radius(mass: float, damping: float, stiffness: np.ndarray) -> np.ndarray:
        """Spectral radii of the loop with one mass and damping, for each stiffness."""
        stiffness = np.atleast_1d(np.asarray(stiffness, dtype=float))
        A = np.repeat(plant.A[None], len(stiffness), axis=0)
        B = plant.B[:, columns].copy()
        share = link_mass / (link_mass + mass)  # the link's equation over its new mass
        A[:, v] *= share
        B[v] *= share
        A[:, v, q] -= stiffness / (link_mass + mass)
        A[:, v, v] -= damping / (link_mass + mass)
        n, m = A.shape[-1], B.shape[1]
        block = np.zeros((len(stiffness), n + m, n + m))  # one batched ZOH for the line
        block[:, :n, :n], block[:, :n, n:] = A * sample_time, B * sample_time
        flow = linalg.expm(block)
        sea = SampledSea(flow[:, :n, :n], flow[:, :n, n:], Cy, sample_time, delay)
        loops = sampled_loop_matrices(sea, controller)[0]
        return bound_spectral_radii(loops)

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
        if walls:
            lines.append((float(mass), float(damping), _wall(radius, mass, damping, grid, radii)))
    return RateCoupling(
        stable=unstable == 0,
        rate_hz=1.0 / sample_time,
        delay=delay,
        environments=count,
        unstable=unstable,
        worst=worst,
        radius=largest,
        walls=tuple(lines),
    )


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
