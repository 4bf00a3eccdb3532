"""The verified gamma search on SLICOT SB10FD: bracket, bisection, certificates, final design.

See :mod:`sea_hinf.synthesis` for the route and its reasons.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace
from functools import cached_property

import numpy as np
import slycot

from sea_hinf.errors import InfeasibleError
from sea_hinf.lti import Lti
from sea_hinf.plant import GeneralizedPlant
from sea_hinf.settings import Synthesis
from sea_hinf.synthesis.assumptions import check_assumptions
from sea_hinf.synthesis.certificate import certify_lower
from sea_hinf.synthesis.formulations import (
    build_formulations,
    find_position_sensors,
    pad_controller,
    select_sensors,
)
from sea_hinf.synthesis.norms import hinf_norm
from sea_hinf.synthesis.records import Attempt, Candidate, CrossCheck, SynthesisResult, Verdict
from sea_hinf.synthesis.sb10fd import call_sb10fd

RCOND_NAMES = ("control_transformation", "measurement_transformation", "x_riccati", "y_riccati")
"""SB10FD's reciprocal condition estimates, in its order."""

STEP = 4.0
"""Factor between gammas while the optimum is not yet bracketed."""

CROSS_CHECK_NOISE = 10.0
"""Noise factor of the problem whose controller tests the lower bound (:class:`CrossCheck`)."""

RETRY_GAP = 0.01
"""How far (relative) the bisection may stop above the certified lower end before
:meth:`_Search.retry` bisects again with every formulation. The shipped specs stop within
0.5 % of it (paper k_des 300 N/m: 0.48 %, where retrying found nothing lower at 57 % more
SB10FD calls); an ill-conditioned problem (four sensors at 1e-8 m) stopped 3.6 % to 20 %
above it on three of five OpenBLAS kernels."""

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
        No gamma up to ``settings.gamma_max`` gave a stabilizing controller, and no
        certificate (position sensors alone, noisier sensors) stabilized this plant.
    """
    check_assumptions(plant)
    return run_search(_Search(plant, settings))


def run_search(search: _Search) -> SynthesisResult:
    """Bracket, bisect, cross-check, retry and back off: the verified search, any solver."""
    settings = search.settings
    search.bracket()
    if search.best is None:
        search.certify()
        if search.best is None:
            raise search.infeasible()
        search.bracket()
    search.bisect()
    check = search.cross_check()
    search.retry()
    final = search.attempt(search.upper * (1.0 + settings.backoff))
    delivered = final if final is not None and final.achieved else search.best
    closed_loop = delivered.closed_loop  # the bracket is read after the last attempt:
    noise_free = closed_loop.select(outputs=list(closed_loop.outputs), inputs=["w_ext"])
    lower, lower_evidence = search.certified_lower()
    return SynthesisResult(
        controller=delivered.controller,
        closed_loop=closed_loop,
        gamma_lower=lower,
        gamma_upper=search.upper,
        gamma_design=max(delivered.gamma, delivered.norm),
        norm=delivered.norm,
        noise_free_norm=search.norm(noise_free),
        rcond=delivered.rcond,
        lower_evidence=lower_evidence,
        upper_evidence=f"verified norm (AB13DD) of a stabilizing controller: {search.best.source}",
        source=delivered.source,
        attempts=search.attempts,
        cross_check=check,
    )


class _Search:
    """State of the gamma search: the certificates, the refusals and every attempt made.

    ``upper`` is the least verified norm of any stabilizing controller found, whatever
    gamma it was designed at: one achieving it exists, so the optimum is at most ``upper``.
    ``lower`` is the largest gamma below ``upper`` at which SB10FD refused (in every
    formulation tried). A refusal is evidence, not proof; one at or above a verified norm
    is contradicted, hence numerical (SB10FD must succeed above the optimum), and is never
    a bound: this happens at very small sensor noise, where the Riccati equations are
    nearly singular. An attempt where SB10FD returned a controller that does not stabilize
    the plant or misses its gamma is no bound either (it says nothing certain about
    feasibility): the bisection only moves past it, so its working lower end ``probe``
    (the largest failed gamma below ``upper``) can lie above ``lower``, which then rests
    on an earlier refusal or is 0.

    The solver call (:meth:`solve`), the stability test and the norm (:meth:`norm`) are
    the continuous ones here; :mod:`sea_hinf.synthesis.discrete` overrides them.
    """

    routine = "SB10FD"
    info_text = _SB10FD_INFO
    hints = _SB10FD_HINTS

    def __init__(self, plant: GeneralizedPlant, settings: Synthesis) -> None:
        self.plant = plant
        self.settings = settings
        self.formulations = build_formulations(plant)
        self.attempts: list[Attempt] = []
        self.certificates: list[Candidate] = []
        self._best: Candidate | None = None  # the first of least norm in ``certificates``
        self.probes: list[float] = []  # gammas SB10FD did not achieve
        self.refusals: list[Attempt] = []
        self.tried: list[str] = []  # certificates tried before calling it infeasible
        self._floor, self._since, self._every = 0.0, 0, False  # set by :meth:`retry`
        self._certified: tuple[float, str] = (0.0, "")  # the lower end before the retry
        self._lower: tuple[float, str] = (0.0, "")
        self._lower_key: tuple[int, float] | None = None

    @property
    def best(self) -> Candidate | None:
        """The stabilizing controller of least verified norm found (None before any)."""
        return self._best

    @property
    def upper(self) -> float:
        """The least verified closed-loop norm found (inf before the first one)."""
        return self.best.norm if self.best is not None else np.inf

    @property
    def lower(self) -> float:
        """The largest refusal below ``upper`` (0 when there is none)."""
        return max((a.gamma for a in self.refusals if a.gamma < self.upper), default=0.0)

    @property
    def probe(self) -> float:
        """The bisection's working lower end: the largest failed gamma below ``upper``
        (since :meth:`retry`, of its attempts, and at least the certified lower end)."""
        recent = self.probes[self._since :]
        return max((g for g in recent if g < self.upper), default=self._floor)

    def bracket(self) -> None:
        """Find a stabilizing controller (``upper``), then a refusal below it (``lower``)."""
        lo, hi = self.settings.gamma_min, self.settings.gamma_max
        gamma = float(np.clip(1.0, lo, hi))
        while self.best is None:
            self.attempt(gamma)
            if gamma >= hi:
                return
            gamma = min(gamma * STEP, hi)
        gamma = self.upper
        while not self.lower and gamma / STEP >= lo:
            gamma = min(gamma, self.upper) / STEP
            self.attempt(gamma)

    def bisect(self) -> None:
        """Shrink ``[probe, upper]`` geometrically down to the relative tolerance."""
        while self.upper - self.probe > self.settings.gamma_tolerance * self.upper:
            gamma = float(np.sqrt(self.probe * self.upper)) if self.probe else self.upper / 2
            if gamma < self.settings.gamma_min:
                return
            self.attempt(gamma)

    def cross_check(self) -> CrossCheck | None:
        """Test ``lower`` with a certificate: the controller of a noisier problem.

        SB10FD's refusals are not proofs of infeasibility. The controller designed for
        sensors :data:`CROSS_CHECK_NOISE` times noisier is a valid controller here too,
        and its verified norm on this plant is at most its own gamma (less noise can only
        lower the closed loop's gain). Its norm on this plant is an upper bound on the
        optimum: if it lies below ``lower``, the refusals were numerical (measured at
        sensor noise 1e-9 m), the bracket's ends move and the bracket is searched again.
        """
        noisier = self._noisier
        if noisier.best is None:
            return None
        found = self.lower
        certificate = self.verify(noisier.best, f"controller of the {CROSS_CHECK_NOISE:g}x "
                                  "noisier problem")  # fmt: skip
        if certificate is None:
            return CrossCheck(CROSS_CHECK_NOISE, None, False)
        self.bisect()
        return CrossCheck(CROSS_CHECK_NOISE, certificate.norm, certificate.norm >= found)

    def retry(self) -> None:
        """Bisect again, every formulation tried at each gamma, when the bisection stopped
        more than :data:`RETRY_GAP` above the certified lower end.

        The bisection moves past a gamma where the first formulation gave an unstable loop
        (:meth:`attempt`). On an ill-conditioned problem it does so far above the optimum,
        on some OpenBLAS kernels and not others: the paper's k_des 3000 N/m case with all
        four sensors at 1e-8 m stopped at 0.5023 on the Sandybridge kernels, 20 % above the
        Riccati conditions' lower end (0.4191), and at 0.4259 on SkylakeX. Bisecting the
        certified bracket again, retrying after unstable loops, the five kernels measured
        (SkylakeX, Haswell, Sandybridge, Nehalem, Prescott) end at 0.4245 to 0.4259. Where
        nothing is certified (the largest failed gammas all feasible by the Riccati
        conditions: numerical failures), the retry starts at the largest refusal; with no
        refusal either, or a bracket within the gap already, there is no retry.
        """
        certified = self.certified_lower()
        lower = certified[0] or self.lower
        if not lower or self.upper <= lower * (1.0 + RETRY_GAP):
            return
        self._floor, self._since, self._every = lower, len(self.probes), True
        self._certified = certified
        self.bisect()

    def certify(self) -> None:
        """Verify here the controllers of nearby problems that did solve.

        Before the problem is called infeasible: the controller designed on the position
        sensors alone (velocities ignored, so padded with zero gains), and that of the
        noisier problem of :meth:`cross_check`. Either, if it stabilizes this plant, is a
        certificate that the optimum is at most its norm.
        """
        keep = find_position_sensors(self.plant)
        others: list[tuple[str, _Search, list[int] | None]] = []
        if 0 < len(keep) < self.plant.n_measurements:
            names = ", ".join(self.plant.sensors[i] for i in keep)
            sub = self.derived(select_sensors(self.plant, keep))
            sub.bracket()
            if sub.best is not None:
                sub.bisect()
            others.append((f"controller of the position sensors alone ({names})", sub, keep))
        label = f"controller of the {CROSS_CHECK_NOISE:g}x noisier problem"
        others.append((label, self._noisier, None))
        for label, other, subset in others:
            if other.best is None:
                self.tried.append(f"{label}: that problem had no stabilizing controller")
                continue
            best = other.best
            if subset is not None:
                best = replace(best, controller=pad_controller(best.controller, subset, self.plant))
            found = self.verify(best, label)
            outcome = "did not stabilize this plant" if found is None else f"norm {found.norm:.6g}"
            self.tried.append(f"{label}: {outcome}")

    @cached_property
    def _noisier(self) -> _Search:
        noisier = self.derived(self.plant.with_noise(self.plant.noise * CROSS_CHECK_NOISE))
        noisier.bracket()
        if noisier.best is not None:
            noisier.bisect()
        return noisier

    def derived(self, plant: GeneralizedPlant) -> _Search:
        """Return a search of the same kind on a nearby plant (for certificates)."""
        return type(self)(plant, self.settings)

    def solve(self, gamma: float, scaled: Lti) -> tuple[np.ndarray, ...]:
        """Return ``(Ak, Bk, Ck, Dk, rcond)`` of SB10FD at ``gamma`` (raises SlycotError)."""
        plant = self.plant
        n, m, p = scaled.order, scaled.B.shape[1], scaled.C.shape[0]
        Ak, Bk, Ck, Dk, rcond = call_sb10fd(
            n, m, p, plant.n_control, plant.n_measurements, gamma,
            scaled.A, scaled.B, scaled.C, scaled.D,
        )  # fmt: skip
        return Ak, Bk, Ck, Dk, dict(zip(RCOND_NAMES, (float(r) for r in rcond), strict=True))

    def is_stable(self, loop: Lti) -> bool:
        """True when the closed loop is stable (here: poles in the left half-plane)."""
        return loop.is_stable()

    def norm(self, loop: Lti) -> float:
        """Return the verified H-infinity norm of a stable loop (AB13DD)."""
        return hinf_norm(loop)

    def attempt(self, gamma: float) -> Candidate | None:
        """Design at ``gamma`` in each formulation until one is achieved; record each call.

        The next formulation is tried after a refusal or a norm above gamma, and after an
        unstable loop only in :meth:`retry` (on the paper's cases, both formulations then
        gave unstable loops: retrying every time only doubled the calls near the optimum).

        Returns the best stabilizing controller SB10FD gave at this gamma (None if
        none); every one found is kept as a certificate. A refusal in any formulation
        counts as a refusal (a bound unless a certificate contradicts it).
        """
        plant, sys = self.plant, self.plant.system
        inputs = sys.outputs[plant.n_performance :]
        found: list[Candidate] = []
        for label, scaled, scale in self.formulations:
            try:
                Ak, Bk, Ck, Dk, rconds = self.solve(gamma, scaled)
            except slycot.exceptions.SlycotError as exc:
                info = getattr(exc, "info", None)
                detail = f"{label}: INFO={info}, {self.info_text.get(info, str(exc))}"
                self.refusals.append(Attempt(gamma, Verdict.REFUSED, detail, code=info))
                self.attempts.append(self.refusals[-1])
                continue
            states = tuple(f"xk{i}" for i in range(Ak.shape[0]))
            controller = Lti(Ak, Bk * scale, Ck, Dk * scale, inputs, ("u",), states)
            source = f"{self.routine} at gamma={gamma:.6g} ({label})"
            candidate = self._close(Candidate(controller, sys, np.inf, rconds, gamma, source))
            if candidate is None:
                self.attempts.append(Attempt(gamma, Verdict.UNSTABLE, label))
                if self._every:
                    continue
                break
            found.append(candidate)
            if candidate.achieved:
                self.attempts.append(Attempt(gamma, Verdict.ACHIEVED, label, candidate.norm))
                return candidate
            self.attempts.append(Attempt(gamma, Verdict.NORM_ABOVE_GAMMA, label, candidate.norm))
        self.probes.append(gamma)
        return min(found, key=lambda c: c.norm, default=None)

    def verify(self, other: Candidate, source: str) -> Candidate | None:
        """Verify another problem's controller on this plant; keep it if it stabilizes."""
        candidate = self._close(replace(other, source=source))
        if candidate is None:
            self.attempts.append(Attempt(other.gamma, Verdict.UNSTABLE, source))
        else:
            verdict = Verdict.ACHIEVED if candidate.achieved else Verdict.NORM_ABOVE_GAMMA
            self.attempts.append(Attempt(other.gamma, verdict, source, candidate.norm))
        return candidate

    def _close(self, candidate: Candidate) -> Candidate | None:
        """Close the loop on the unscaled plant; a stabilizing, finite-norm one is kept."""
        closed_loop = self.plant.close(candidate.controller)
        if not self.is_stable(closed_loop):
            return None
        candidate = replace(candidate, closed_loop=closed_loop, norm=self.norm(closed_loop))
        if np.isfinite(candidate.norm):
            self.certificates.append(candidate)
            if self._best is None or candidate.norm < self._best.norm:
                self._best = candidate
        return candidate

    def certified_lower(self) -> tuple[float, str]:
        """The bracket's lower end and what it rests on: the largest failed gamma below
        ``upper`` that the Riccati conditions certify (:func:`certify_lower`), or the one they
        certified before :meth:`retry`, if larger (the retry's failed gammas fill the
        :data:`~sea_hinf.synthesis.certificate.CERTIFIED_TRIES` with undecided ones: the
        transparent damper's end had fallen from 0.1326 to 0)."""
        key = (len(self.probes), self.upper)  # what it reads (read twice, by the retry first)
        if self._lower_key != key:
            failed = [g for g in self.probes if g < self.upper]
            found = certify_lower(self.plant, failed, self.routine)
            self._lower = found if found[0] >= self._certified[0] else self._certified
            self._lower_key = key
        return self._lower

    def lower_evidence(self) -> str:
        """Say what ``lower`` rests on, and which refusals were discarded."""
        upper, lower = self.upper, self.lower
        discarded = sum(a.gamma >= upper for a in self.refusals)
        note = (f"; {discarded} refusal(s) at or above a verified norm discarded as numerical"
                if discarded else "")  # fmt: skip
        if self.probe > lower:
            note += (f"; up to gamma={self.probe:.6g} {self.routine} gave controllers that were "
                     "unstable or above gamma (where the bisection stopped; no bound)")  # fmt: skip
        if not lower:
            low = min((a.gamma for a in self.attempts), default=self.settings.gamma_min)
            return f"no uncontradicted {self.routine} refusal (tried down to gamma={low:.6g}){note}"
        refusal = max((a for a in self.refusals if a.gamma < upper), key=lambda a: a.gamma)
        return (
            f"{self.routine} refusal at gamma={lower:.6g} ({refusal.detail}), uncontradicted by "
            f"{len(self.certificates)} verified stabilizing controllers{note}"
        )

    def infeasible(self) -> InfeasibleError:
        """The error for a search that found nothing, with its evidence."""
        reasons = Counter(
            f"{self.routine}: {self.info_text.get(a.code, a.detail)}" if a.code else a.verdict.value
            for a in self.attempts
        )
        common = reasons.most_common(1)[0][0] if reasons else "no attempt"
        codes = Counter(a.code for a in self.refusals)
        code = codes.most_common(1)[0][0] if codes else None
        numerical = max((a.gamma for a in self.attempts), default=0.0) >= NUMERICAL_GAMMA
        gammas = [a.gamma for a in self.attempts]
        evidence = "; ".join(self.tried) or "no certificate"
        return InfeasibleError(
            f"no controller achieves gamma <= {self.settings.gamma_max:g} "
            f"(most common failure: {common}; {len(self.refusals)} of {len(gammas)} gammas "
            f"from {min(gammas):g} to {max(gammas):g} refused by {self.routine} in every "
            f"formulation; certificates tried: {evidence})",
            self.hints.get(code, _NUMERICAL_HINT) if numerical else _INFEASIBLE_HINT,
        )
