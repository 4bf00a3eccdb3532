"""The closed loop coupled to one mass-damper-spring environment at the link, line by line.

The mechanics behind :mod:`sea_hinf.analysis.coupled` (which states the method, the
references and what is proven): the environment ``m s^2 + b s + k`` as rank-one state
feedback on the loop ``x' = A x + b F_ext``, the coupled poles' growth rates, and the exact
stable stiffness set on a line of constant mass and damping, from the frequencies where the
coupled compliance is real (:func:`sea_hinf.analysis.margins.real_axis_crossings`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from sea_hinf.analysis.margins import real_axis_crossings
from sea_hinf.lti import Lti


@dataclass(frozen=True)
class StiffnessLine:
    """The exact stable stiffnesses for one environment mass and damping.

    Attributes
    ----------
    mass, damping
        The line's fixed parameters, kg and N s/m.
    limit
        The stiffest wall the loop survives: the smallest ``k_e >= 0`` at which a coupled
        pole reaches the imaginary axis, N/m (``inf``: none up to the cap,
        :data:`sea_hinf.analysis.coupled.STIFFNESS_CAP` times the class's largest
        stiffness; ``0``: the loop is unstable with this mass and damping already).
    frequency
        Frequency of the imaginary-axis pole at ``limit``, rad/s (``nan`` if none).
    stable_intervals
        The stiffness intervals ``(low, high)`` where the coupled loop is stable, N/m, in
        ``[0, inf]`` (crossings sought up to the cap); the loop may become stable again above
        ``limit``.
    """

    mass: float
    damping: float
    limit: float
    frequency: float
    stable_intervals: tuple[tuple[float, float], ...] = field(default=())


@dataclass(frozen=True)
class Coupling:
    """The loop's ``A``, F_ext column ``b`` and link rows ``c_q``, ``c_v``."""

    A: np.ndarray
    b: np.ndarray
    c_q: np.ndarray
    c_v: np.ndarray

    @classmethod
    def of(cls, loop: Lti) -> Coupling:
        """The coupling of a loop with F_ext first and ``link_position``, ``link_velocity``.

        Raises
        ------
        ValueError
            The loop lacks those outputs, feeds F_ext through to them, or F_ext does not
            accelerate the link.
        """
        rows = []
        for name in ("link_position", "link_velocity"):
            if name not in loop.outputs:
                raise ValueError(f"the loop has no {name} output")
            i = loop.outputs.index(name)
            if loop.D[i, 0] != 0:
                raise ValueError(f"the loop feeds F_ext through to {name}")
            rows.append(loop.C[i])
        coupling = cls(loop.A, loop.B[:, 0], *rows)
        if not coupling.c_v @ coupling.b > 0:  # 1 + m_e c_v b > 0 for every m_e >= 0
            raise ValueError("F_ext does not accelerate the link (c_v b <= 0): ill posed")
        return coupling

    @cached_property
    def _link(self) -> tuple[float, np.ndarray]:
        """``(c_v b, c_v A)``, the same for every environment: computed once per loop."""
        return self.c_v @ self.b, self.c_v @ self.A

    @cached_property
    def mass_free(self) -> bool:
        """True when the crossing frequencies of a line do not depend on its mass.

        When ``c_v = c_q A`` and ``c_q b = 0`` (the link's position and velocity are states,
        as in every loop seahinf closes), ``1/G(jw) = 1/G_q(jw) - m_e w^2 + j b_e w``
        (Sherman-Morrison on the rank-one coupling): the mass moves only the real part, so
        one pencil per damping finds the candidate crossings of all its lines (the
        stiffness at each is still computed on its line). The pencils were most of the
        analysis' time; the limits agree with one pencil per line to 2e-11, relative.
        """
        return bool(self.c_q @ self.b == 0 and np.array_equal(self.c_q @ self.A, self.c_v))

    @cached_property
    def _bases(self) -> dict[tuple[float, float], tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """:meth:`base` and the stiffness direction ``g c_q`` per (mass, damping), once each."""
        return {}

    def base(self, mass: float, damping: float) -> tuple[np.ndarray, np.ndarray]:
        """``(A_0, g)``: the loop coupled to mass and damping, and its stiffness input."""
        self._prepare([(mass, damping)])
        return self._bases[mass, damping][:2]

    def _stacked(self, pairs: Sequence[tuple[float, float]], *parts: int) -> tuple[np.ndarray, ...]:
        """The bases' ``parts`` (0: ``A_0``, 1: ``g``, 2: ``g c_q``) of ``pairs``, stacked."""
        self._prepare(pairs)
        built = [self._bases[pair] for pair in pairs]
        return tuple(np.array([base[part] for base in built]) for part in parts)

    def _prepare(self, pairs: Sequence[tuple[float, float]]) -> None:
        """Build the bases of every pair not built yet, all in one broadcast.

        ``g = b / (1 + m c_v b)``, ``A_0 = A - g (m c_v A + b_e c_v)`` and the direction
        ``g c_q``: per pair the same elementwise operations (hence bits) as one pair at a
        time, without a Python round trip for each of a class's hundred lines.
        """
        new = [pair for pair in dict.fromkeys(pairs) if pair not in self._bases]
        if not new:
            return
        cv_b, cv_A = self._link
        masses, dampings = (np.array(column, dtype=float)[:, None] for column in np.transpose(new))
        g = self.b[None] / (1.0 + masses * cv_b)
        feedback = masses * cv_A[None] + dampings * self.c_v[None]
        bases = self.A[None] - g[:, :, None] * feedback[:, None, :]
        directions = g[:, :, None] * self.c_q[None, None, :]
        for pair, A0, line_g, direction in zip(new, bases, g, directions, strict=True):
            self._bases[pair] = (A0, line_g, direction)

    def growth_rates(self, mass: float, damping: float, stiffness: np.ndarray) -> np.ndarray:
        """Largest real part of the coupled poles for each stiffness, 1/s."""
        return self.growth_rates_of([(mass, damping, stiffness)])[0]

    def growth_rates_of(self, lines: Sequence[tuple[float, float, np.ndarray]]) -> list[np.ndarray]:
        """:meth:`growth_rates` of several ``(mass, damping, stiffnesses)`` in one LAPACK batch.

        Every matrix of every line built in one broadcast and one ``eigvals`` call for all
        (the same elementwise operations and eigenvalue routine per matrix as line by line,
        so the same values), without a Python round trip per line.
        """
        sizes = [len(stiffness) for *_, stiffness in lines]
        line = np.repeat(np.arange(len(lines)), sizes)
        bases, directions = self._stacked([(mass, damping) for mass, damping, _ in lines], 0, 2)
        stiffness = np.concatenate([stiffness for *_, stiffness in lines])
        matrices = bases[line] - stiffness[:, None, None] * directions[line]
        return _segments(np.max(np.linalg.eigvals(matrices).real, axis=1), sizes)

    def stiffness_lines(
        self, pairs: Sequence[tuple[float, float]], cap: float
    ) -> list[StiffnessLine]:
        """The exact stable stiffness set at each (mass, damping), crossings up to ``cap``.

        Every line's candidate crossings are handled together: one batched solve, then the
        crossing stiffnesses, their order per line and a probe inside every interval between
        them as whole-array operations (elementwise, hence the same values as line by line).
        """
        self._prepare(pairs)
        candidates: dict = {}
        at_lines = []
        for mass, damping in pairs:
            key = damping if self.mass_free else (mass, damping)
            if key not in candidates:
                A0, g = self.base(mass, damping)
                compliance = Lti(A0, g[:, None], self.c_q[None], np.zeros((1, 1)))
                candidates[key] = np.concatenate([[0.0], real_axis_crossings(compliance)])
            at_lines.append(candidates[key])
        sizes = [len(at) for at in at_lines]
        line = np.repeat(np.arange(len(pairs)), sizes)
        frequencies = np.concatenate(at_lines)
        bases, gains = self._stacked(pairs, 0, 1)
        shifted = 1j * frequencies[:, None, None] * np.eye(len(self.b))[None] - bases[line]
        solved = np.linalg.solve(shifted, gains[line][:, :, None])[:, :, 0]
        # One product per line, as before: a BLAS product's rounding can depend on its shape.
        values = np.concatenate([part @ self.c_q for part in _segments(solved, sizes)])
        with np.errstate(divide="ignore"):
            stiffness = -np.real(1.0 / values)
        keep = np.isfinite(stiffness) & (stiffness > 0) & (stiffness <= cap)
        order = np.lexsort((stiffness[keep], line[keep]))  # by line, then stiffness (stable)
        crossings, at, owner = stiffness[keep][order], frequencies[keep][order], line[keep][order]
        counts = np.bincount(owner, minlength=len(pairs))
        ends = np.cumsum(counts)
        starts = ends - counts
        # Each line's intervals (0, c_1), (c_1, c_2), ..., (c_last, inf), lines one after another.
        lows = np.insert(crossings, starts, 0.0)
        highs = np.insert(crossings, ends, math.inf)
        probes = _segments(probe_between(lows, highs), (counts + 1).tolist())
        rates = self.growth_rates_of([(m, b, p) for (m, b), p in zip(pairs, probes, strict=True)])
        kept = counts.tolist()  # crossings per line
        found = zip(pairs, _segments(crossings, kept), _segments(at, kept), rates, strict=True)
        return [_line(m, b, c, w, line_rates < 0) for (m, b), c, w, line_rates in found]


def _segments(array: np.ndarray, sizes: Sequence[int]) -> list[np.ndarray]:
    """Consecutive pieces of ``array`` of the given sizes, as views.

    ``np.split`` without its per-piece overhead: a class has a hundred lines.
    """
    ends = list(itertools.accumulate(sizes))
    return [array[end - size : end] for size, end in zip(sizes, ends, strict=True)]


def _line(
    mass: float, damping: float, crossings: np.ndarray, at: np.ndarray, stable: np.ndarray
) -> StiffnessLine:
    """The line's result from its crossings and the stability of each interval between them."""
    edges = [0.0, *crossings.tolist(), math.inf]  # Python floats: the same values, faster
    intervals = _merge(edges, stable)
    if stable[0]:
        limit = intervals[0][1]
        frequency = float(at[np.searchsorted(crossings, limit)]) if limit < math.inf else math.nan
    else:
        limit, frequency = 0.0, math.nan
    return StiffnessLine(mass, damping, float(limit), frequency, intervals)


def probe_between(low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """A stiffness inside each ``(low, high)``: geometric middle, or a step off an open end.

    Elementwise over arrays (or scalars): ``2 low`` (1 from 0) when ``high`` is infinite,
    else ``sqrt(low high)`` (``high / 2`` from 0).
    """
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    with np.errstate(invalid="ignore"):  # inf * 0 in the branches not taken
        return np.where(
            np.isinf(high),
            np.where(low > 0, 2.0 * low, 1.0),
            np.where(low > 0, np.sqrt(low * high), high / 2.0),
        )


def _merge(edges: list[float], stable: np.ndarray) -> tuple[tuple[float, float], ...]:
    """The stable intervals between ``edges``, adjacent ones joined (spurious crossings)."""
    intervals: list[tuple[float, float]] = []
    for (low, high), ok in zip(itertools.pairwise(edges), stable.tolist(), strict=True):
        if not ok:
            continue
        if intervals and intervals[-1][1] == low:
            intervals[-1] = (intervals[-1][0], float(high))
        else:
            intervals.append((float(low), float(high)))
    return tuple(intervals)
