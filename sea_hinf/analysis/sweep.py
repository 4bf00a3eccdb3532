"""Limits of the actuator: sweep target parameters and see where each controller fails.

The paper claims that H-infinity model matching renders stiffness on the order of, or
above, the spring's own, where the passivity-based controller cannot go (its stiffness
gain ``K_theta = k_des k / (k - k_des)`` does not exist for ``k_des >= k``). A sweep designs
both controllers for a grid of targets (one or several of the stiffness, damping and mass
of the Eq. (3) model, each over a linear or log-spaced range), keeping the spec's weights
and requirements, and reports gamma, tracking error and peak force at every grid point, and
the largest value of the first swept parameter each controller *renders* at each setting of
the others:

- H-infinity renders a target when a verified controller exists, the spec's requirements
  are met, and the step's max tracking error is at most ``max_error``;
- the baseline renders it when it exists for the target, its loop is stable, the tracking
  error is at most ``max_error`` and the peak force within the spec's force limit;
- with ``synthesis.passive`` in the spec, the passive design is a third controller: it
  renders a target when it was found and verified by its exact test (positive real, or
  stable for the environment class), its loop is stable, the tracking error is at most
  ``max_error`` and the peak force within the limit (the price of passivity against the
  swept value).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from sea_hinf.errors import SpecError, SpecIssue
from sea_hinf.loading import spec_from_data
from sea_hinf.loop import Evaluation
from sea_hinf.spec import MAX_NAME_LENGTH, Spec

PARAMETERS = {
    "stiffness": ("target", "stiffness"),
    "damping": ("target", "damping"),
    "mass": ("target", "mass"),
    "spring_damping": ("actuator", "damping"),
}
"""Fields a sweep can vary: parameter -> (spec section, its quantity in ``spec.units``); the
damper parallel to the spring shows what a physical damper buys."""
ZERO_ALLOWED = ("stiffness", "spring_damping")
"""Parameters whose sweep may start at 0 (a zero-stiffness target, an undamped spring)."""
Setting = tuple[tuple[str, float], ...]
"""One grid point: ``(parameter, value)`` pairs in the order the parameters were given."""
DEFAULT_MAX_ERROR = 0.15
"""Default tracking bound of "renders" (the bound issue 2 sets at k_des 4500 N/m)."""


@dataclass(frozen=True)
class ControllerPoint:
    """One controller at one swept value.

    Attributes
    ----------
    available
        False when the controller could not be built (``reason`` says why).
    stable
        Physical closed loop stable.
    gamma
        Verified closed-loop norm of the weighted loop (None for the baseline).
    max_tracking_error, peak_force, overshoot
        Step metrics (None when unavailable).
    requirements_met
        The spec's requirements (H-infinity; None for the baseline).
    renders
        Whether this controller renders the target (see the module docstring).
    reason
        Why it is unavailable, or None.
    """

    available: bool
    stable: bool = False
    gamma: float | None = None
    max_tracking_error: float | None = None
    peak_force: float | None = None
    overshoot: float | None = None
    requirements_met: bool | None = None
    renders: bool = False
    reason: str | None = None


@dataclass(frozen=True)
class SweepPoint:
    """The controllers at one grid point (``passive``: None unless the spec asks for it)."""

    setting: Setting
    hinf: ControllerPoint
    baseline: ControllerPoint
    passive: ControllerPoint | None = None

    @property
    def value(self) -> float:
        """The first swept parameter's value (the x axis of plots and tables)."""
        return self.setting[0][1]

    @property
    def others(self) -> Setting:
        """The values of the other swept parameters (empty for a 1-D sweep)."""
        return self.setting[1:]


@dataclass(frozen=True)
class RenderLimit:
    """The largest first-parameter value each controller renders at one setting of the others.

    ``others`` is empty for a 1-D sweep; ``hinf``/``baseline``/``passive`` are None when no
    value is rendered (``passive`` also when the sweep has no passive design).
    """

    others: Setting
    hinf: float | None
    baseline: float | None
    passive: float | None = None


@dataclass(frozen=True)
class SweepResult:
    """A sweep's points and the largest value each controller renders.

    Attributes
    ----------
    spec
        The swept spec (its target's other fields stay fixed).
    parameters
        The swept target fields, in the order given; the first is the plots' x axis.
    max_error
        Tracking bound used by "renders", 1.
    points
        One :class:`SweepPoint` per grid point, ascending in the first parameter within
        each setting of the others.
    limits
        One :class:`RenderLimit` per setting of the other parameters.
    """

    spec: Spec
    parameters: tuple[str, ...]
    max_error: float
    points: tuple[SweepPoint, ...]
    limits: tuple[RenderLimit, ...]

    @property
    def parameter(self) -> str:
        """The first swept parameter."""
        return self.parameters[0]

    @property
    def has_passive(self) -> bool:
        """True when the points hold the passive design (the spec sets ``synthesis.passive``)."""
        return any(point.passive is not None for point in self.points)

    def unit(self, parameter: str) -> str:
        """Return a swept parameter's unit for this spec's actuator kind."""
        return getattr(self.spec.units, PARAMETERS[parameter][1]).unit


MAX_POINTS = 1000
"""Most designs of one sweep (the product of its ranges): each point designs both
controllers, a second or more with plots; 1000 take about half an hour on two cores."""


def check_grid_size(grid: Mapping[str, Sequence[float]]) -> None:
    """Raise ``ValueError`` when the product of the ranges exceeds :data:`MAX_POINTS`."""
    points = int(np.prod([len(values) for values in grid.values()]))
    if points > MAX_POINTS:
        sizes = " x ".join(str(len(values)) for values in grid.values())
        raise ValueError(f"{sizes} = {points} designs; a sweep designs at most {MAX_POINTS}")


def parse_range(text: str, parameter: str = "stiffness") -> np.ndarray:
    """Return the values of ``START:STOP:N`` (N evenly spaced values, ends included).

    ``START:STOP:N:log`` spaces them evenly on a log scale (a ratio apart), for ranges
    over decades such as a mass from 1e-3 to 1 kg.

    Raises
    ------
    ValueError
        Not three fields (or four, the last ``log``), non-numbers, N < 1, values below 0
        (0 itself for parameters outside :data:`ZERO_ALLOWED`, and for log spacing),
        N > 1 equal values, or N = 1 with STOP other than START.
    """
    parts = text.split(":")
    spacing = parts.pop() if len(parts) == 4 else "lin"
    if len(parts) != 3 or spacing not in ("lin", "log"):
        raise ValueError(f"expected START:STOP:N or START:STOP:N:log, got '{text}'")
    try:
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ValueError(f"expected numbers in START:STOP:N, got '{text}'") from None
    if count < 1 or count > 1000:
        raise ValueError(f"N must be between 1 and 1000, got {count}")
    if not (np.isfinite(start) and np.isfinite(stop)):
        raise ValueError(f"START and STOP must be finite numbers, got '{text}'")
    if parameter in ZERO_ALLOWED and spacing == "lin" and min(start, stop) < 0:
        raise ValueError(f"START and STOP must be >= 0 for {parameter}, got '{text}'")
    if (parameter not in ZERO_ALLOWED or spacing == "log") and not (start > 0 and stop > 0):
        raise ValueError(f"START and STOP must be positive for {parameter}, got '{text}'")
    if count > 1 and start == stop:
        raise ValueError(f"START and STOP must differ when N > 1 (N equal values), got '{text}'")
    if count == 1 and start != stop:  # linspace would keep START and drop STOP unsaid
        raise ValueError(f"N = 1 is START alone: write START:START:1, or N >= 2, got '{text}'")
    return (np.geomspace if spacing == "log" else np.linspace)(start, stop, count)


def swept_spec(spec: Spec, setting: Setting) -> Spec:
    """Return ``spec`` with each parameter of ``setting`` set (``target.<parameter>``, or
    ``actuator.spring_damping``).

    Only the fields the spec sets are carried over (``exclude_unset``), so that defaults
    are filled again rather than written beside the choices they exclude (e.g. the default
    ``dc_gain_factor`` beside an explicit error weight).

    Raises
    ------
    SpecError
        See :func:`check_sweepable`; or a swept value out of the field's bounds (the
        loader's message, naming the field, never pydantic's raw text).
    """
    check_sweepable(spec, [parameter for parameter, _ in setting])
    data = spec.model_dump(exclude_unset=True)
    data["name"] = swept_name(spec.name, setting)
    for parameter, value in setting:
        data[PARAMETERS[parameter][0]][parameter] = float(value)
    return spec_from_data(data, source=spec.name)


def check_sweepable(spec: Spec, parameters: Sequence[str]) -> None:
    """Check that ``spec``'s target has every one of ``parameters`` to vary.

    Raises
    ------
    SpecError
        At ``target``: a parameter is not sweepable, or the target is a general transfer
        function (it has no stiffness, damping or mass to vary).
    """
    unknown = [p for p in parameters if p not in PARAMETERS]
    if unknown:
        message = f"cannot sweep '{unknown[0]}'; choose from {', '.join(PARAMETERS)}"
    elif not spec.target.is_mass_spring_damper and any(
        PARAMETERS[p][0] == "target" for p in parameters
    ):
        message = (
            "the target is a general transfer function; sweeps vary the stiffness, damping "
            "or mass of a mass-spring-damper target"
        )
    else:
        return
    raise SpecError([SpecIssue("target", message)], spec.name)


def swept_name(name: str, setting: Setting) -> str:
    """Return ``<name>-<parameter><value>...``, a valid spec name (no '+', at most 100 chars).

    Values keep 10 significant digits (distinct points of a sweep keep distinct names);
    a long ``name`` is cut to make room for the suffix.
    """
    suffix = "".join(f"-{p}{v:.10g}".replace("e+", "e") for p, v in setting)
    return name[: MAX_NAME_LENGTH - len(suffix)] + suffix


def run_sweep(
    spec: Spec,
    grid: Mapping[str, Sequence[float]],
    evaluate: Callable[[Spec], tuple[ControllerPoint, ControllerPoint, ControllerPoint | None]],
    max_error: float = DEFAULT_MAX_ERROR,
) -> SweepResult:
    """Evaluate both controllers at every point of ``grid`` and find the largest rendered.

    ``grid`` maps each swept parameter to its values (the first is the x axis; the grid
    is their product). ``evaluate(spec)`` returns the H-infinity, the baseline and the
    passive design's :class:`ControllerPoint` (None: not asked for) of one swept spec (the
    pipeline designs them; passed in to keep the layers apart).

    Raises
    ------
    SpecError
        See :func:`check_sweepable` (checked before anything is designed).
    """
    names = tuple(grid)
    check_sweepable(spec, names)
    axes = [np.unique(np.asarray(grid[name], dtype=float)) for name in names]
    points, limits = [], []
    for others in itertools.product(*axes[1:]):
        row = []
        for value in axes[0]:
            setting = tuple(zip(names, (float(value), *map(float, others)), strict=True))
            row.append(SweepPoint(setting, *evaluate(swept_spec(spec, setting))))
        sides = (_largest(row, side) for side in ("hinf", "baseline", "passive"))
        limits.append(RenderLimit(row[0].others, *sides))
        points += row
    return SweepResult(spec, names, max_error, tuple(points), tuple(limits))


def measure_point(
    evaluation: Evaluation,
    max_error: float,
    within_limits: bool,
    gamma: float | None = None,
    requirements_met: bool | None = None,
) -> ControllerPoint:
    """Return the point of a controller that exists, from its step (see "renders" above).

    ``within_limits``: what the controller must meet besides the tracking bound (the
    spec's requirements, the force limit, the passive design's exact test).
    """
    m = evaluation.metrics
    stable = evaluation.loop.is_stable()
    return ControllerPoint(
        available=True,
        stable=stable,
        gamma=gamma,
        max_tracking_error=m.max_tracking_error,
        peak_force=m.peak_force,
        overshoot=m.overshoot,
        requirements_met=requirements_met,
        renders=bool(stable and within_limits and m.max_tracking_error <= max_error),
    )


def _largest(points: list[SweepPoint], side: str) -> float | None:
    rendered = [p.value for p in points if getattr(p, side) and getattr(p, side).renders]
    return max(rendered) if rendered else None
