"""Stability over a box of actuators as linear rows in the Youla coefficients.

A safe design is stable not only on the nominal SEA but on every actuator of a box (the
spec's ``uncertainty``, else +-10 % on the masses and the spring). In the Youla form the
map ``M`` from a signal added to the measurements to the motor force is affine in the
coefficients ``q``. A perturbed actuator's plant ``P_0 + dP`` (motor force to sensors)
closes the loop ``u = M dP u``; with ``M`` and ``dP`` stable, the perturbed closed loop is
stable when ``1 - M(jw) dP(jw)`` does not encircle the origin (the Nyquist criterion), which

    Re( M(jw) dP(jw) ) <= 1 - ROBUST_MARGIN   at every frequency

guarantees: one linear row per frequency and per actuator, the same kind of row as the
positive-real constraint (the circle criterion's half plane in place of its small-gain
disc, so less conservative than a bound on ``|M dP|``). ``dP`` is analytic at ``s = 0``
when the rigid-body mode's residue ``1 / (b_m + b_L)`` does not change, which holds for
perturbed masses and spring; the rows are a sufficient condition on grid frequencies only,
so the eigenvalues of every perturbed closed loop decide (:meth:`BoxRows.unstable`), and
the frequencies where the rows are broken become cutting planes, as for passivity.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from sea_hinf.analysis.uncertainty import perturbed_spec
from sea_hinf.loop import close_physical_loop
from sea_hinf.lti import Lti, lower_lft
from sea_hinf.plant import CONTROL, build_physical_loop_plant
from sea_hinf.spec import Spec
from sea_hinf.youla import AffineMaps, Observer, build_affine_maps

ROBUST_MARGIN = 0.05
"""The rows ask ``Re(M dP) <= 1 - ROBUST_MARGIN``: distance kept from the critical point."""
GRID = (1e-1, 1e5, 12)
"""An actuator's first rows: lowest, highest rad/s and points (log-spaced)."""
SCAN = (1e-2, 1e6, 3001)
"""Dense scan of ``Re(M dP)`` of an actuator found unstable, for its cutting planes."""
NEIGHBOURS = (0.98, 1.0, 1.02)
"""Each broken frequency is added with these multiples of it."""
WIDE_SCAN = (1e-3, 1e8, 4401)
"""The scan of an actuator whose crossings :data:`SCAN` finds only where rows already are."""
BAND = tuple(np.geomspace(0.97, 1.03, 7))
"""Multiples of an interpolated crossing added on :data:`WIDE_SCAN` (a band: with three
points the rotary harmonic-drive design's crossing stayed between them)."""


def box_factors(tolerances: dict[str, float]) -> list[dict[str, float]]:
    """Every point of ``{1 - t, 1, 1 + t}`` per parameter but the nominal one."""
    names = list(tolerances)
    levels = itertools.product((-1.0, 0.0, 1.0), repeat=len(names))
    points = [{n: 1 + s * tolerances[n] for n, s in zip(names, signs, strict=True)}
              for signs in levels]  # fmt: skip
    return [p for p in points if any(f != 1.0 for f in p.values())]


@dataclass
class BoxRows:
    """The injection map ``M`` affine in ``q``, and the plant differences of the box.

    The rows are cutting planes: none until the design is found unstable on an actuator of
    the box, then a coarse grid for every actuator, and the frequencies where an unstable
    one's rows were broken (rows for all 26 actuators of a 3-level box on 160 frequencies
    from the start tripled Clarabel's time per round at k_des 3000 N/m).

    Attributes
    ----------
    spec
        The nominal spec (its sensors).
    injection
        Affine maps of the SEA with inputs ``d_<sensor>`` added to the measurements;
        the output ``u``.
    factors
        The box's actuators (parameter -> multiplier), nominal excluded.
    nominal, perturbed
        Motor force -> sensors of the nominal SEA and of each actuator.
    active
        Actuator index -> the frequencies of its rows so far.
    cache
        Each actuator's rows on its current frequencies (computed once per cut).
    """

    spec: Spec
    injection: AffineMaps
    factors: list[dict[str, float]]
    nominal: Lti
    perturbed: list[Lti]
    active: dict[int, np.ndarray] = field(default_factory=dict)
    cache: dict = field(default_factory=dict)

    @classmethod
    def build(
        cls, spec: Spec, observer: Observer, basis: tuple[Lti, ...], tolerances: dict[str, float]
    ) -> BoxRows:
        """The rows' maps for ``spec``'s sensors over the box ``tolerances``."""
        sensors = spec.weights.sense_names()
        measured = [f"y_{s}" for s in sensors]
        plant = build_physical_loop_plant(spec, sensors)
        injection = build_affine_maps(_with_injection(plant, measured), observer, basis)
        factors = box_factors(tolerances)

        def motor_to_sensors(variant: Spec) -> Lti:
            return build_physical_loop_plant(variant, sensors).select(measured, [CONTROL])

        return cls(
            spec,
            injection,
            factors,
            motor_to_sensors(spec),
            [motor_to_sensors(perturbed_spec(spec, f)) for f in factors],
        )

    def rows(self, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(A, b)`` with ``A (q / scale) <= b``: the half-plane rows of the active actuators."""
        rows, bounds = [np.zeros((0, len(scale)))], [np.zeros(0)]
        for i, omega in self.active.items():
            key = (i, omega.tobytes())
            if key not in self.cache:  # an actuator's rows change only when it is cut
                self.cache[key] = self._rows(i, omega)
            loop, offset = self.cache[key]
            rows.append(loop * scale)
            bounds.append(1.0 - ROBUST_MARGIN - offset)
        return np.vstack(rows), np.concatenate(bounds)

    def _rows(self, i: int, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``Re(M_k dP_i)`` per coefficient (w, n_q) and ``Re(M_0 dP_i)`` on ``omega``."""
        names = [f"d_{s}" for s in self.spec.weights.sense_names()]
        offset, terms = self.injection.freqresp(omega, [CONTROL], names)  # M: 1 x n_y
        delta = self.perturbed[i].freqresp(omega) - self.nominal.freqresp(omega)
        return (terms @ delta)[:, :, 0, 0].real.T, (offset @ delta)[:, 0, 0].real

    def unstable(self, controller: Lti) -> list[int]:
        """Indices of the box's actuators on which ``controller``'s loop is unstable."""
        return [
            i
            for i, f in enumerate(self.factors)
            if not close_physical_loop(perturbed_spec(self.spec, f), controller).is_stable()
        ]

    def cut(self, controller: Lti, unstable: list[int]) -> bool:
        """Add rows where ``Re(M dP) > 1 - ROBUST_MARGIN`` for these actuators.

        At the crossings found on :data:`SCAN`; for an actuator whose crossings there all
        have rows already, at those of :data:`WIDE_SCAN`, interpolated. Returns False when
        no new row is found (the rows then cannot see the instability: the sufficient
        condition's premises fail, e.g. ``dP`` has a pole on the axis).
        """
        gain = _injection_loop(self.spec, controller)
        scans: dict[tuple, tuple] = {}  # per scan, once: its frequencies, M and the nominal P

        def sampled(scan: tuple[float, float, int]) -> tuple:
            if scan not in scans:
                omega = np.geomspace(*scan[:2], scan[2])
                scans[scan] = (omega, gain.scan_response(omega)[:, 0, :],
                               self.nominal.scan_response(omega)[:, :, 0])  # fmt: skip
            return scans[scan]

        added = False
        for i in unstable:
            old = self.active.get(i, np.zeros(0))
            new = np.setdiff1d(self._crossings(i, *sampled(SCAN), False), old)
            if not new.size:  # the crossing lies between fixed scan points already in rows
                new = np.setdiff1d(self._crossings(i, *sampled(WIDE_SCAN), True), old)
            added |= bool(new.size)
            self.active[i] = np.union1d(old, new)
        return added

    def _crossings(
        self, i: int, omega: np.ndarray, gain: np.ndarray, base: np.ndarray, interpolated: bool
    ) -> np.ndarray:
        """Frequencies where the Nyquist curve of ``M dP_i`` crosses the real axis beyond
        the critical point on the scan ``omega`` (``gain`` is M there, ``base`` the nominal
        plant): the scan points with :data:`NEIGHBOURS`, or (``interpolated``) each crossing
        interpolated between its points with :data:`BAND` (a point the next round would not
        find again)."""
        delta = self.perturbed[i].scan_response(omega)[:, :, 0] - base
        loop = np.sum(gain * delta, axis=1)
        crossing = np.flatnonzero((np.sign(loop.imag[:-1]) != np.sign(loop.imag[1:]))
                                  & (np.maximum(loop.real[:-1], loop.real[1:])
                                     > 1.0 - ROBUST_MARGIN))  # fmt: skip
        if not interpolated:
            return np.concatenate([omega[crossing] * f for f in NEIGHBOURS])
        low, high = loop.imag[crossing], loop.imag[crossing + 1]
        at = omega[crossing] * (omega[crossing + 1] / omega[crossing]) ** (low / (low - high))
        return np.concatenate([at * f for f in BAND])


def _with_injection(plant: Lti, measured: list[str]) -> Lti:
    """``plant`` with inputs ``d_<sensor>`` added to its measurement outputs."""
    D = np.zeros((plant.C.shape[0], len(measured)))
    for j, name in enumerate(measured):
        D[plant.outputs.index(name), j] = 1.0
    inputs = (*plant.inputs, *(f"d_{n[2:]}" for n in measured))
    B = np.hstack([plant.B, np.zeros((plant.order, len(measured)))])
    return Lti(plant.A, B, plant.C, np.hstack([plant.D, D]), inputs, plant.outputs, plant.states)


def _injection_loop(spec: Spec, controller: Lti) -> Lti:
    """The nominal loop closed by ``controller``: ``d_<sensor>`` -> ``u`` (``M``)."""
    sensors = spec.weights.sense_names()
    measured = [f"y_{s}" for s in sensors]
    plant = _with_injection(build_physical_loop_plant(spec, sensors), measured)
    return lower_lft(plant, controller).select([CONTROL], [f"d_{s}" for s in sensors])
