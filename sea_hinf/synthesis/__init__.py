"""H-infinity synthesis by a verified gamma bisection on SLICOT's SB10FD.

Why not ``control.hinfsyn``: it starts SLICOT's SB10AD at gamma = 1e100, can run for
minutes on this problem, and returns SB10AD's gamma estimate rather than the norm of the
loop it returns, which was up to 14 % above the optimum (docs/design-note.md, "Gamma
search").

What this module does instead (docs/design-note.md, "Regularization", "Gamma search" and
"Lower-bound certificate"):

1. check the standard assumptions (stabilizable, detectable, D12/D21 rank) and say
   which one fails and why, before any numerics;
2. balance the plant's states (powers of two, so the scaling is exact); when SB10FD
   fails on that plant, try again with the measurements scaled to unit noise (velocity
   noise given in m/s next to position noise in m left the Y-Riccati equation
   ill-conditioned, which no state scaling touches);
3. bisect gamma on SB10FD (one fixed gamma per call) and verify every controller it
   returns on the *unscaled* plant: closed-loop stability, and the H-infinity norm by
   SLICOT's AB13DD on an equilibrated realization;
4. keep the bracket honest: ``upper`` is the least verified norm of any stabilizing
   controller found, ``lower`` the largest SB10FD refusal below it (see :class:`_Search`);
5. before calling a problem infeasible, try the certificates at hand (the controller of
   the position sensors alone, that of a noisier problem);
6. design the final controller ``backoff`` above ``upper``, then read the bracket.

SLICOT routines SB10FD (H-infinity controller for a fixed gamma, by Riccati equations)
and AB13DD (L-infinity norm by the Bruinsma-Steinbuch / Boyd-Balakrishnan algorithm) are
from: P. Benner, V. Mehrmann, V. Sima, S. Van Huffel, A. Varga, "SLICOT - A subroutine
library in systems and control theory", Applied and Computational Control, Signals, and
Circuits, vol. 1, Birkhauser, 1999 (SLICOT library, Niconet e.V.), called through slycot.

This package is the only caller of slycot's synthesis routines: ``search`` (the gamma
search), ``formulations`` (the realizations it hands the solver, the sensor subsets of its
certificates), ``discrete`` (the same search in discrete time on SB10DD, for
``implementation.design: sampled``), ``records`` (its results), ``assumptions`` (checked
first), ``norms`` (AB13DD, the verification, continuous or discrete).
"""

from sea_hinf.synthesis.assumptions import check_assumptions
from sea_hinf.synthesis.norms import balance_states, hinf_norm, peak_gain
from sea_hinf.synthesis.records import Attempt, Candidate, CrossCheck, SynthesisResult, Verdict
from sea_hinf.synthesis.search import synthesize

__all__ = [
    "Attempt",
    "Candidate",
    "CrossCheck",
    "SynthesisResult",
    "Verdict",
    "balance_states",
    "check_assumptions",
    "hinf_norm",
    "peak_gain",
    "synthesize",
]
