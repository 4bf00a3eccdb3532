"""H-infinity synthesis by a verified gamma bisection on SLICOT's SB10FD.

Why not ``control.hinfsyn`` (numerics.md, section 2): it starts SLICOT's SB10AD at
gamma = 1e100, can run for minutes on this problem, and returns SB10AD's gamma estimate
rather than the norm of the loop it returns, which was up to 14 % above the optimum.

What this module does instead (numerics.md, section 3):

1. check the standard assumptions (stabilizable, detectable, D12/D21 rank) and say
   which one fails and why, before any numerics;
2. balance the plant's states (powers of two, so the scaling is exact);
3. bisect gamma on SB10FD (one fixed gamma per call); a gamma counts as achieved only
   if SB10FD succeeds, the closed loop is stable and its H-infinity norm, computed
   independently by SLICOT's AB13DD on the *unscaled* plant, is at most gamma;
4. keep as upper bound the least verified norm found: a refusal above a verified norm is
   numerical and never taken as a lower bound;
5. design the final controller ``backoff`` above that norm and verify it the same way.

This is the only module that calls slycot.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import slycot
from scipy import linalg

from sea_hinf.errors import AssumptionError, InfeasibleError
from sea_hinf.lti import Lti, lower_lft
from sea_hinf.plant import GeneralizedPlant
from sea_hinf.spec import STATE_NAMES, Synthesis

RCOND_NAMES = ("control_transformation", "measurement_transformation", "x_riccati", "y_riccati")
"""SB10FD's reciprocal condition estimates, in its order."""

STEP = 4.0
"""Factor between gammas while the optimum is not yet bracketed."""

CROSS_CHECK_NOISE = 10.0
"""Noise factor of the problem whose controller tests the lower bound (:class:`CrossCheck`)."""

"""Factor between gammas while the optimum is not yet bracketed."""

PBH_TOLERANCE = 1e-7
"""A marginal or unstable mode counts as reachable (observable) when the input (sensor)
matrix acts on its unit eigenvector with at least this share of its norm. Measured on the
balanced plant: sensor sets that truly cannot see the position gave 1e-10 or less; the
paper's actuator, and the same with both masses scaled down to 1e-11 kg, 3e-5 or more."""

_UNITS_HINT = (
    "check the spec's units (SI: kg, N/m, N/(m/s), rad/s); a mass or stiffness many "
    "orders of magnitude from the others is usually a unit slip"
)

_SB10FD_INFO = {
    1: "[A - jwI, B2; C1, D12] loses column rank on the imaginary axis (A3)",
    2: "[A - jwI, B1; C2, D21] loses row rank on the imaginary axis (A4)",
    3: "D12 is not of full column rank",
    4: "D21 is not of full row rank",
    5: "an SVD did not converge",
    6: "the controller is not admissible (gamma too small)",
    7: "the X-Riccati equation could not be solved (gamma too small or ill-conditioned)",
    8: "the Y-Riccati equation could not be solved (gamma too small or ill-conditioned)",
    9: "a singular matrix in the controller formulas",
}


NUMERICAL_GAMMA = 1e4
"""SB10FD refusing gammas this large is numerical trouble, not "gamma too small": the
paper's optimum is 0.1 to 0.7 with its weights, so the hint then names the numerical cause."""

_INFEASIBLE_HINT = (
    "soften the target (lower stiffness or slower dynamics), lower W_error "
    "(weights.error.dc_gain_factor or cutoff), lower weights.control, or raise "
    "synthesis.gamma_max"
)
_SB10FD_HINTS = {
    1: "the motor force loses its effect at some frequency: raise weights.control (W_u), "
    "or check the spec's units",
    2: "the sensors lose a mode at some frequency: raise synthesis.sensor_noise (levels far "
    "below the motion make the problem numerically singular), or check the spec's units",
    7: "raise weights.control (W_u): a tiny control weight leaves the X-Riccati equation "
    "ill-conditioned; or check the spec's units",
    8: "raise synthesis.sensor_noise (the paper's cases solve well from 1e-8 to 1e-4 m; "
    "smaller levels leave the Y-Riccati equation ill-conditioned), lower it if it is larger "
    "than the motion itself, or check the spec's units",
}
"""What to change when SB10FD refused every gamma for this reason (its INFO code)."""
_NUMERICAL_HINT = (
    "the problem is ill-conditioned: raise synthesis.sensor_noise (1e-8 m or more for the "
    "paper's actuator), or check the spec's units"
)


@dataclass(frozen=True)
class Attempt:
    """One SB10FD call at a fixed gamma and its independent verification."""

    gamma: float
    verdict: str  # "achieved", or why not
    norm: float | None = None
    code: int | None = None  # SB10FD's INFO when it refused

    @property
    def achieved(self) -> bool:
        """True when the gamma was achieved by a verified controller."""
        return self.verdict.startswith("achieved")


@dataclass(frozen=True)
class CrossCheck:
    """Evidence for the lower bound, independent of SB10FD's refusals.

    Attributes
    ----------
    noise_factor
        The controller tested was designed for sensors this many times noisier.
    norm
        Its verified closed-loop norm on this plant (None if it did not stabilize it).
    consistent
        ``norm >= gamma_lower`` as first found; False means SB10FD's refusals were
        numerical and the bracket was searched again below this controller.
    """

    noise_factor: float
    norm: float | None
    consistent: bool


@dataclass(frozen=True)
class SynthesisResult:
    """A verified H-infinity controller and the evidence for it.

    Attributes
    ----------
    controller
        ``u = K y`` with inputs the measurements and output ``u``.
    closed_loop
        The full generalized closed loop ``w -> z`` (external force and sensor noise).
    gamma_lower, gamma_upper
        Bracket of the optimal gamma: ``upper`` is the least verified closed-loop norm
        found (a controller achieving it exists); ``lower`` is the largest gamma below it
        that SB10FD refused (0 when even ``gamma_min`` was achieved).
    gamma_design
        Gamma at which the returned controller was designed.
    norm
        H-infinity norm of ``closed_loop``, computed by AB13DD; ``<= gamma_design``.
    noise_free_norm
        Norm of the channel from F_ext alone to z, the paper's own objective.
    rcond
        SB10FD's reciprocal condition estimates of the final design.
    attempts
        Every gamma tried, in order, with its verdict.
    cross_check
        The lower bound's test by a noisier problem's controller (None if that problem
        had no solution in the searched range).
    """

    controller: Lti
    closed_loop: Lti
    gamma_lower: float
    gamma_upper: float
    gamma_design: float
    norm: float
    noise_free_norm: float
    rcond: dict[str, float]
    attempts: list[Attempt] = field(default_factory=list)
    cross_check: CrossCheck | None = None


def hinf_norm(system: Lti) -> float:
    """Return the H-infinity norm of a stable continuous-time system (SLICOT AB13DD).

    Raises
    ------
    ValueError
        The system is not stable (its H-infinity norm is infinite).
    """
    if not system.is_stable():
        raise ValueError("the H-infinity norm of an unstable system is infinite")
    n, m, p = system.order, system.B.shape[1], system.C.shape[0]
    if n == 0:
        return float(np.linalg.norm(system.D, 2))
    gpeak, _ = slycot.ab13dd(
        "C", "I", "N", "D", n, m, p, system.A, np.eye(n), system.B, system.C, system.D
    )
    return float(gpeak)


def check_assumptions(plant: GeneralizedPlant) -> None:
    """Raise :class:`AssumptionError` naming the first violated synthesis assumption.

    Checked: finite matrices (also once balanced), D12 full column rank (the control
    effort is penalized), D21 full row rank (every sensor is noisy), (A, B2) stabilizable
    (the motor force can act on every unstable or marginal mode) and (C2, A) detectable
    (the sensors see every such mode). The last two are eigenvector (PBH) tests on the
    state-balanced plant, so that they do not depend on the units: a rank test on the
    raw matrices called a 10 mg actuator uncontrollable.
    """
    sys = plant.system
    n_w, n_u, n_z = plant.n_exogenous, plant.n_control, plant.n_performance
    _check_finite(sys)
    D12, D21 = sys.D[:n_z, n_w:], sys.D[n_z:, :n_w]
    if np.linalg.matrix_rank(D12) < n_u:
        raise AssumptionError(
            "the control effort is not penalized (D12 has no full column rank)",
            "give weights.control (W_u) a positive value",
        )
    if np.linalg.matrix_rank(D21) < plant.n_measurements:
        raise AssumptionError(
            "some measurement carries no noise (D21 has no full row rank)",
            "give every sensor a positive synthesis.sensor_noise",
        )
    with np.errstate(all="ignore"):  # overflow is checked right below
        scales = balance_states(sys)
        balanced = sys.similar(np.diag(scales))
    _check_finite(balanced)
    poles, left, right = linalg.eig(balanced.A, left=True, right=True)
    B2, C2 = balanced.B[:, n_w:], balanced.C[n_z:]
    for i, pole in enumerate(poles):
        if pole.real < -1e-9 * max(1.0, abs(pole)):
            continue
        vector = scales * right[:, i]
        mode = _mode_label(sys.states, vector)
        dominant = sys.states[int(np.argmax(np.abs(vector)))]
        if (
            dominant not in STATE_NAMES
            and min(_coupling(left[:, i], B2), _coupling(right[:, i], C2.T)) < PBH_TOLERANCE
        ):
            raise AssumptionError(
                f"the mode at s = {_fmt(pole)} ({mode}) belongs to a weight or the target, "
                "not to the actuator, and is not stable: control cannot act on it",
                "give the target and the weights poles clearly in the left half-plane "
                "(e.g. weights.error.cutoff of at least 1e-3 rad/s)",
            )
        if _coupling(left[:, i], B2) < PBH_TOLERANCE:
            raise AssumptionError(
                f"the motor force cannot stabilize the mode at s = {_fmt(pole)} ({mode})",
                "a mode the motor force cannot reach must be stable by itself: add damping "
                "(actuator.link_damping, actuator.motor_damping), or " + _UNITS_HINT,
            )
        if _coupling(right[:, i], C2.T) < PBH_TOLERANCE:
            raise AssumptionError(
                f"the sensors cannot see the mode at s = {_fmt(pole)} ({mode}); "
                "no controller can stabilize it from these measurements",
                "measure a position (motor_position, link_position or both) in "
                "weights.sense; velocities and spring deflection alone do not fix the "
                "actuator's position",
            )


def synthesize(plant: GeneralizedPlant, settings: Synthesis) -> SynthesisResult:
    """Find the optimal gamma by verified bisection and design the final controller.

    Parameters
    ----------
    plant
        The generalized plant of Fig. 4, with noise inputs (regularized).
    settings
        Tolerance, back-off and search range; see :class:`sea_hinf.spec.Synthesis`.

    Raises
    ------
    AssumptionError
        The problem violates a synthesis assumption (see :func:`check_assumptions`).
    InfeasibleError
        No gamma up to ``settings.gamma_max`` gave a verified controller.
    """
    check_assumptions(plant)
    search = _Search(plant, settings)
    search.bracket()
    search.bisect()
    check = search.cross_check()
    final = search.attempt(search.upper * (1.0 + settings.backoff)) or search.best
    controller, closed_loop, norm, rcond, gamma_design = final
    noise_free = closed_loop.select(outputs=list(closed_loop.outputs), inputs=["w_ext"])
    return SynthesisResult(
        controller=controller,
        closed_loop=closed_loop,
        gamma_lower=search.lower,
        gamma_upper=search.upper,
        gamma_design=gamma_design,
        norm=norm,
        noise_free_norm=hinf_norm(noise_free),
        rcond=dict(zip(RCOND_NAMES, (float(r) for r in rcond), strict=True)),
        attempts=search.attempts,
        cross_check=check,
    )


_Design = tuple[Lti, Lti, float, np.ndarray, float]


class _Search:
    """State of the gamma search: the bracket, the best design and every attempt made.

    ``upper`` is the least verified closed-loop norm found: a controller achieving it
    exists, so the optimum is at most ``upper``. ``lower`` is the largest gamma below
    ``upper`` that SB10FD refused. A refusal above a verified norm is known to be
    numerical (SB10FD must succeed for every gamma above the optimum) and is never used
    as a bound: this happens at very small sensor noise, where gammas near the optimum
    make the Riccati equations nearly singular.
    """

    def __init__(self, plant: GeneralizedPlant, settings: Synthesis) -> None:
        self.plant = plant
        self.scaled = plant.system.similar(np.diag(balance_states(plant.system)))
        self.settings = settings
        self.attempts: list[Attempt] = []
        self.lower = 0.0
        self.best: _Design | None = None  # the achieved design of least verified norm

    @property
    def upper(self) -> float:
        """The least verified closed-loop norm found (inf before the first success)."""
        return self.best[2] if self.best is not None else np.inf

    def bracket(self) -> None:
        """Find a verified design (``upper``), then a refused gamma below it (``lower``)."""
        lo, hi = self.settings.gamma_min, self.settings.gamma_max
        gamma = float(np.clip(1.0, lo, hi))
        while self.attempt(gamma) is None:
            if gamma >= hi:
                raise self._infeasible()
            gamma = min(gamma * STEP, hi)
        refused = [a.gamma for a in self.attempts if not a.achieved]
        self.lower = max((g for g in refused if g < self.upper), default=0.0)
        while not self.lower:
            gamma = self.upper / STEP
            if gamma < lo:
                break
            if self.attempt(gamma) is None:
                self.lower = gamma

    def bisect(self) -> None:
        """Shrink ``[lower, upper]`` geometrically down to the relative tolerance."""
        while self.upper - self.lower > self.settings.gamma_tolerance * self.upper:
            gamma = float(np.sqrt(self.lower * self.upper)) if self.lower else self.upper / 2
            if self.attempt(gamma) is None:
                self.lower = gamma

    def cross_check(self) -> CrossCheck | None:
        """Test ``lower`` with a certificate: the controller of a noisier problem.

        SB10FD's refusals are not proofs of infeasibility. The controller designed for
        sensors :data:`CROSS_CHECK_NOISE` times noisier is a valid controller here too,
        and its verified norm on this plant is at most its own gamma (less noise can only
        lower the closed loop's gain). If that norm lies below ``lower``, the refusals
        were numerical (measured at sensor noise 1e-9 m): the controller becomes the best
        design and the bracket is searched again below it.
        """
        noisier = _Search(
            self.plant.with_noise(self.plant.noise * CROSS_CHECK_NOISE), self.settings
        )
        try:
            noisier.bracket()
            noisier.bisect()
        except InfeasibleError:
            return None
        label = f"controller of the {CROSS_CHECK_NOISE:g}x noisier problem"
        design = self.verify(noisier.best[0], noisier.best[4], noisier.best[3], label)
        if design is None:
            return CrossCheck(CROSS_CHECK_NOISE, None, False)
        consistent = design[2] >= self.lower
        if not consistent:
            refused = [a.gamma for a in self.attempts if not a.achieved]
            self.lower = max((g for g in refused if g < self.upper), default=0.0)
            self.bisect()
        return CrossCheck(CROSS_CHECK_NOISE, design[2], consistent)

    def attempt(self, gamma: float) -> _Design | None:
        """Design at ``gamma`` and verify; return the design or None (recorded either way)."""
        plant, scaled = self.plant, self.scaled
        sys = plant.system
        n, m, p = sys.order, sys.B.shape[1], sys.C.shape[0]
        try:
            Ak, Bk, Ck, Dk, rcond = slycot.sb10fd(
                n, m, p, plant.n_control, plant.n_measurements, gamma,
                scaled.A, scaled.B, scaled.C, scaled.D,
            )  # fmt: skip
        except slycot.exceptions.SlycotError as exc:
            info = getattr(exc, "info", None)
            verdict = f"SB10FD: {_SB10FD_INFO.get(info, str(exc))}"
            self.attempts.append(Attempt(gamma, verdict, code=info))
            return None
        states = tuple(f"xk{i}" for i in range(Ak.shape[0]))
        inputs = sys.outputs[plant.n_performance :]
        return self.verify(Lti(Ak, Bk, Ck, Dk, inputs, ("u",), states), gamma, rcond)

    def verify(
        self, controller: Lti, gamma: float, rcond: np.ndarray, source: str = ""
    ) -> _Design | None:
        """Close the loop on the unscaled plant; keep the design if stable with norm <= gamma."""
        plant = self.plant
        closed_loop = lower_lft(plant.system, controller, plant.n_control, plant.n_measurements)
        suffix = f" ({source})" if source else ""
        if not closed_loop.is_stable():
            self.attempts.append(Attempt(gamma, "closed loop unstable" + suffix))
            return None
        norm = hinf_norm(closed_loop)
        if not norm <= gamma:
            verdict = f"verified norm {norm:.6g} exceeds gamma{suffix}"
            self.attempts.append(Attempt(gamma, verdict, norm))
            # gamma is not achieved, but this stabilizing controller proves the optimum is
            # at most its norm: keep it if it is the best so far (its gamma is its norm).
            if norm < self.upper:
                self.best = controller, closed_loop, norm, rcond, norm
            return None
        self.attempts.append(Attempt(gamma, "achieved" + suffix, norm))
        design = controller, closed_loop, norm, rcond, gamma
        if norm < self.upper:
            self.best = design
        return design

    def _infeasible(self) -> InfeasibleError:
        reasons = Counter((a.verdict, a.code) for a in self.attempts if not a.achieved)
        (common, code), _ = reasons.most_common(1)[0] if reasons else (("no attempt", None), 0)
        numerical = max(a.gamma for a in self.attempts) >= NUMERICAL_GAMMA
        return InfeasibleError(
            f"no controller achieves gamma <= {self.settings.gamma_max:g} "
            f"(most common failure: {common})",
            _SB10FD_HINTS.get(code, _NUMERICAL_HINT) if numerical else _INFEASIBLE_HINT,
        )


def balance_states(system: Lti, sweeps: int = 50) -> np.ndarray:
    """Return state scalings s (powers of two) that balance ``[A B; C 0]``.

    In coordinates ``x = diag(s) xt``, every state's row norm (in A and B) and column norm
    (in A and C) are within a factor of about two, as in MATLAB's ``ssbal``. This matters:
    the SEA's positions are 1e-3 m while the error weight's state is of order 1e2, and
    SB10FD returned unstable controllers at achievable gammas on the unscaled plant.
    """
    A, B, C = system.A, system.B, system.C
    s = np.ones(system.order)
    for _ in range(sweeps):
        changed = False
        for i in range(system.order):
            As = A * s[None, :] / s[:, None]
            col = np.hypot(np.linalg.norm(np.delete(As[:, i], i)), np.linalg.norm(C[:, i] * s[i]))
            row = np.hypot(np.linalg.norm(np.delete(As[i, :], i)), np.linalg.norm(B[i, :] / s[i]))
            if col == 0 or row == 0:
                continue
            factor = 2.0 ** np.round(0.5 * np.log2(row / col))
            if factor != 1.0:
                s[i] *= factor
                changed = True
        if not changed:
            break
    return s


def _coupling(vector: np.ndarray, matrix: np.ndarray) -> float:
    """Return how strongly ``matrix``'s columns act on a mode, relative to their size."""
    size = np.linalg.norm(vector) * np.linalg.norm(matrix)
    return float(np.linalg.norm(vector.conj() @ matrix) / size) if size else 0.0


def _check_finite(system: Lti) -> None:
    if not all(np.all(np.isfinite(m)) for m in (system.A, system.B, system.C, system.D)):
        raise AssumptionError(
            "the plant's matrices overflow: a parameter is too small or too large for the "
            "others (a mass near zero?)",
            _UNITS_HINT,
        )


def _mode_label(states: tuple[str, ...], vector: np.ndarray) -> str:
    weights = np.abs(vector) / max(float(np.max(np.abs(vector))), 1e-300)
    return "mostly " + ", ".join(
        states[i] for i in np.argsort(weights)[::-1][:2] if weights[i] > 1e-6
    )


def _fmt(value: complex) -> str:
    if abs(value.imag) < 1e-9:
        return f"{value.real:.3g}"
    return f"{value.real:.3g}{value.imag:+.3g}j"
