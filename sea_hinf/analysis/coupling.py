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
        return self._base(mass, damping)[:2]

    def _base(self, mass: float, damping: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if (mass, damping) not in self._bases:
            self._prepare([(mass, damping)])
        return self._bases[mass, damping]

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

        One ``eigvals`` call for every matrix of every line (the same eigenvalue routine per
        matrix as line by line, so the same values), without a Python round trip per line.
        """
        self._prepare([(mass, damping) for mass, damping, _ in lines])
        stacks = []
        for mass, damping, stiffness in lines:
            A0, _, direction = self._base(mass, damping)
            stacks.append(A0[None] - stiffness[:, None, None] * direction[None])
        rates = np.max(np.linalg.eigvals(np.concatenate(stacks)).real, axis=1)
        return np.split(rates, np.cumsum([len(stack) for stack in stacks])[:-1])

    def stiffness_lines(
        self, pairs: Sequence[tuple[float, float]], cap: float
    ) -> list[StiffnessLine]:
        """The exact stable stiffness set at each (mass, damping), crossings up to ``cap``."""
        candidates, at_lines, shifted, rhs = {}, [], [], []
        eye = np.eye(len(self.b))
        self._prepare(pairs)
        for mass, damping in pairs:
            A0, g = self.base(mass, damping)
            key = damping if self.mass_free else (mass, damping)
            if key not in candidates:
                compliance = Lti(A0, g[:, None], self.c_q[None], np.zeros((1, 1)))
                candidates[key] = np.concatenate([[0.0], real_axis_crossings(compliance)])
            frequencies = candidates[key]
            at_lines.append(frequencies)
            shifted.append(1j * frequencies[:, None, None] * eye[None] - A0[None])
            rhs.append(g)
        # One LAPACK batch for every line's solves (the same routine per matrix: the same bits).
        sizes = [len(at) for at in at_lines]
        inputs = np.repeat(np.array(rhs)[:, :, None], sizes, axis=0)
        solved = np.split(np.linalg.solve(np.concatenate(shifted), inputs), np.cumsum(sizes)[:-1])
        found = []
        for (mass, damping), frequencies, line_solved in zip(pairs, at_lines, solved, strict=True):
            values = line_solved[:, :, 0] @ self.c_q
            with np.errstate(divide="ignore"):
                stiffness = -np.real(1.0 / values)
            keep = np.isfinite(stiffness) & (stiffness > 0) & (stiffness <= cap)
            order = np.argsort(stiffness[keep])
            crossings, at = stiffness[keep][order], frequencies[keep][order]
            edges = np.concatenate([[0.0], crossings, [math.inf]])
            probes = np.array(
                [probe_between(lo, hi) for lo, hi in itertools.pairwise(edges.tolist())]
            )
            found.append((mass, damping, crossings, at, edges, probes))
        rates = self.growth_rates_of([(m, b, probes) for m, b, *_, probes in found])
        return [
            _line(mass, damping, crossings, at, edges, line_rates < 0)
            for (mass, damping, crossings, at, edges, _), line_rates in zip(
                found, rates, strict=True
            )
        ]


def _line(
    mass: float,
    damping: float,
    crossings: np.ndarray,
    at: np.ndarray,
    edges: np.ndarray,
    stable: np.ndarray,
) -> StiffnessLine:
    """The line's result from its crossings and the stability of each interval between them."""
    intervals = _merge(edges, stable)
    if stable[0]:
        limit = intervals[0][1]
        frequency = float(at[np.searchsorted(crossings, limit)]) if limit < math.inf else math.nan
    else:
        limit, frequency = 0.0, math.nan
    return StiffnessLine(mass, damping, float(limit), frequency, intervals)


def probe_between(low: float, high: float) -> float:
    """A stiffness inside ``(low, high)``: geometric middle, or a step off an open end."""
    if math.isinf(high):
        return 2.0 * low if low > 0 else 1.0
    return math.sqrt(low * high) if low > 0 else high / 2.0


def _merge(edges: np.ndarray, stable: np.ndarray) -> tuple[tuple[float, float], ...]:
    """The stable intervals between ``edges``, adjacent ones joined (spurious crossings)."""
    intervals: list[tuple[float, float]] = []
    pairs = itertools.pairwise(edges.tolist())  # Python floats: the same values, faster
    for (low, high), ok in zip(pairs, stable.tolist(), strict=True):
        if not ok:
            continue
        if intervals and intervals[-1][1] == low:
            intervals[-1] = (intervals[-1][0], float(high))
        else:
            intervals.append((float(low), float(high)))
    return tuple(intervals)
