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
4. design the final controller ``backoff`` above the best verified gamma and verify it
   the same way.

This is the only module that calls slycot.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import slycot

from sea_hinf.errors import AssumptionError, InfeasibleError
from sea_hinf.lti import Lti, lower_lft
from sea_hinf.plant import GeneralizedPlant
from sea_hinf.spec import Synthesis

RCOND_NAMES = ("control_transformation", "measurement_transformation", "x_riccati", "y_riccati")
"""SB10FD's reciprocal condition estimates, in its order."""

STEP = 4.0
"""Factor between gammas while the optimum is not yet bracketed."""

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


@dataclass(frozen=True)
class Attempt:
    """One SB10FD call at a fixed gamma and its independent verification."""

    gamma: float
    verdict: str  # "achieved", or why not
    norm: float | None = None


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
        Bracket of the optimal gamma: ``upper`` was achieved and verified, ``lower`` was
        not achievable (0 when even ``gamma_min`` was achieved).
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

    Checked: (A, B2) stabilizable (the motor force can act on every unstable or marginal
    mode), (C2, A) detectable (the sensors see every such mode), D12 full column rank
    (the control effort is penalized), D21 full row rank (every sensor is noisy).
    """
    sys = plant.system
    n_w, n_u, n_z = plant.n_exogenous, plant.n_control, plant.n_performance
    B2, C2 = sys.B[:, n_w:], sys.C[n_z:]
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
    for pole in np.linalg.eigvals(sys.A):
        if pole.real < -1e-9 * max(1.0, abs(pole)):
            continue
        mode = _mode_label(sys, pole)
        pencil = sys.A - pole * np.eye(sys.order)
        if _rank(np.hstack([pencil, B2])) < sys.order:
            raise AssumptionError(
                f"the motor force cannot stabilize the mode at s = {_fmt(pole)} ({mode})",
                "the actuator model or target contains a mode the control cannot reach",
            )
        if _rank(np.vstack([pencil, C2])) < sys.order:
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
    best = search.bracket()
    while search.upper - search.lower > settings.gamma_tolerance * search.upper:
        gamma = float(np.sqrt(search.lower * search.upper)) if search.lower else search.upper / 2
        outcome = search.attempt(gamma)
        if outcome is None:
            search.lower = gamma
        else:
            search.upper, best = gamma, outcome
    final = search.attempt(search.upper * (1.0 + settings.backoff)) or best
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
    )


_Design = tuple[Lti, Lti, float, np.ndarray, float]


class _Search:
    """State of the gamma search: the bracket and every attempt made."""

    def __init__(self, plant: GeneralizedPlant, settings: Synthesis) -> None:
        self.plant = plant
        self.scaled = plant.system.similar(np.diag(balance_states(plant.system)))
        self.settings = settings
        self.attempts: list[Attempt] = []
        self.lower = 0.0
        self.upper = np.inf

    def bracket(self) -> _Design:
        """Find gammas ``lower`` (not achieved) and ``upper`` (achieved), return upper's design."""
        lo, hi = self.settings.gamma_min, self.settings.gamma_max
        gamma = float(np.clip(1.0, lo, hi))
        outcome = self.attempt(gamma)
        while outcome is None:
            self.lower = gamma
            if gamma >= hi:
                raise self._infeasible()
            gamma = min(gamma * STEP, hi)
            outcome = self.attempt(gamma)
        self.upper, best = gamma, outcome
        while not self.lower:
            gamma = self.upper / STEP
            if gamma < lo:
                break
            outcome = self.attempt(gamma)
            if outcome is None:
                self.lower = gamma
            else:
                self.upper, best = gamma, outcome
        return best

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
            self.attempts.append(Attempt(gamma, f"SB10FD: {_SB10FD_INFO.get(info, str(exc))}"))
            return None
        states = tuple(f"xk{i}" for i in range(Ak.shape[0]))
        inputs = sys.outputs[plant.n_performance :]
        controller = Lti(Ak, Bk, Ck, Dk, inputs, ("u",), states)
        closed_loop = lower_lft(sys, controller, plant.n_control, plant.n_measurements)
        if not closed_loop.is_stable():
            self.attempts.append(Attempt(gamma, "closed loop unstable"))
            return None
        norm = hinf_norm(closed_loop)
        if not norm <= gamma:
            self.attempts.append(Attempt(gamma, f"verified norm {norm:.6g} exceeds gamma", norm))
            return None
        self.attempts.append(Attempt(gamma, "achieved", norm))
        return controller, closed_loop, norm, rcond, gamma

    def _infeasible(self) -> InfeasibleError:
        reasons = Counter(a.verdict for a in self.attempts if a.verdict != "achieved")
        common = reasons.most_common(1)[0][0] if reasons else "no attempt"
        return InfeasibleError(
            f"no controller achieves gamma <= {self.settings.gamma_max:g} "
            f"(most common failure: {common})",
            "soften the target (lower stiffness or slower dynamics), lower W_error "
            "(weights.error.dc_gain_factor or cutoff), lower weights.control, or raise "
            "synthesis.gamma_max",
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


def _rank(matrix: np.ndarray) -> int:
    sv = np.linalg.svd(matrix, compute_uv=False)
    return int(np.sum(sv > 1e-9 * max(1.0, sv[0])))


def _mode_label(system: Lti, pole: complex) -> str:
    _, vectors = np.linalg.eig(system.A)
    index = int(np.argmin(np.abs(np.linalg.eigvals(system.A) - pole)))
    weights = np.abs(vectors[:, index])
    return "mostly " + ", ".join(
        system.states[i] for i in np.argsort(weights)[::-1][:2] if weights[i] > 1e-6
    )


def _fmt(value: complex) -> str:
    if abs(value.imag) < 1e-9:
        return f"{value.real:.3g}"
    return f"{value.real:.3g}{value.imag:+.3g}j"
