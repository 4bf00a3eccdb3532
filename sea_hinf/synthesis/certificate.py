"""A lower bound on the optimal gamma from the Riccati conditions themselves, not a refusal.

SB10FD's refusals are not proofs: at 1e-8 m sensor noise it refused gamma 0.424456 on the
paper's k_des 3000 N/m case with three sensors, where the central controller of the two
Riccati equations stabilizes the plant with norm 0.42422. So a refusal bounds the optimum
from below only when the conditions of the output-feedback problem, checked directly here,
say that gamma cannot be achieved (K. Glover, J. C. Doyle, "State-space formulae for all
stabilizing controllers that satisfy an H-infinity norm bound and relations to risk
sensitivity", Systems & Control Letters 11, 167-172, 1988; K. Zhou, J. C. Doyle, K. Glover,
*Robust and Optimal Control*, Prentice Hall, 1996, Theorem 17.1 and Section 17.2).

With ``D11 = 0`` and the control and measurement channels normalized (``D12' D12 = I``,
``D21 D21' = I``, which changes no feasibility), gamma is achievable exactly when the
Hamiltonians of ``X`` and ``Y`` have stabilizing solutions ``X >= 0``, ``Y >= 0`` and
``rho(X Y) < gamma^2``. The certificate is one of those conditions failing by a clear
margin with both solutions computed and verified (Riccati residuals): ``X`` or ``Y`` with a
negative eigenvalue, or ``rho(X Y) >= gamma^2``. Since feasibility is monotone in gamma, a
certified gamma is a lower bound. Where a Hamiltonian has no clean stable subspace (a
near-axis eigenvalue, an ill-conditioned basis) nothing is certified: the verdict is
"undecided", never "infeasible" on a doubt.

"A clear margin" is measured against each solution's forward error, not only against its
own size. A small relative residual does not make a solution accurate: with 1e-8 m sensor
noise the normalized measurement term ``C2' C2`` of the ``Y`` equation is near 1e15, its
stabilizing solution is near 1e-3, and the computed one carried eigenvalues of -6.6e-8
where a verified controller achieved gamma (seeded plants with three sensors). The first-order
error bound ``||residual|| / sep(A_cl', -A_cl)`` (the residual, or its rounding, over the
least singular value of the closed-loop Lyapunov operator) was near 10 there: such a
solution decides nothing. A condition certifies only when it fails by more than that bound
(Weyl's inequality for the eigenvalues; for ``rho(X Y)``, which equals the largest
eigenvalue of ``X^1/2 Y X^1/2``, by ``eX ||Y|| + eY ||X|| + eX eY``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from sea_hinf.plant import GeneralizedPlant
from sea_hinf.synthesis.norms import balance_states

MARGIN = 1e-6
"""Share by which a condition must fail to certify (``rho(XY) >= gamma^2 (1 + MARGIN)``, an
eigenvalue of X below ``-MARGIN`` times its largest)."""
CERTIFIED_TRIES = 12
"""Failed gammas, from the largest down, tested for the lower end (each test is two ordered
Schur forms of the plant's size and two Lyapunov operators' SVDs: about 2 ms)."""
REFINE_STEPS = 4
"""Bisections of the lower end between a certified gamma and the undecided one above it
(to 1/16 of their gap; about 1.5 ms each on these plants)."""
RESIDUAL = 1e-8
"""Largest relative Riccati residual of a solution used as evidence."""
CONDITION = 1e12
"""Largest condition number of the stable subspace's basis block that is inverted."""
ROUNDING = np.finfo(float).eps
"""Unit roundoff of the residual's rounding bound (:func:`_rounding`)."""
ACCURACY = 1e-2
"""Largest error bound, as a share of the solution's norm, of a solution used as evidence:
the bound is first order, and a larger one says the solution is not known."""


@dataclass(frozen=True)
class RiccatiVerdict:
    """What the two Riccati conditions say about one gamma.

    Attributes
    ----------
    status
        ``"infeasible"`` (a certificate: no controller achieves gamma), ``"feasible"`` (the
        conditions hold: the central controller achieves it) or ``"undecided"``.
    reason
        The condition that decided, or why none could.
    """

    status: str
    reason: str


def check_gamma(plant: GeneralizedPlant, gamma: float) -> RiccatiVerdict:
    """Decide from the Riccati conditions whether ``gamma`` is achievable on ``plant``."""
    sys = plant.system
    n_w, n_z = plant.n_exogenous, plant.n_performance
    scales = balance_states(sys)
    A = sys.A * scales[None, :] / scales[:, None]
    B, C, D = sys.B / scales[:, None], sys.C * scales[None, :], sys.D
    B1, B2, C1, C2 = B[:, :n_w], B[:, n_w:], C[:n_z], C[n_z:]
    D11, D12, D21 = D[:n_z, :n_w], D[:n_z, n_w:], D[n_z:, :n_w]
    if np.any(D11):
        return RiccatiVerdict("undecided", "D11 != 0 (the general formulae are not checked)")
    # Normalize u and y (R1 = R2 = I): a change of the controller's units only.
    r1 = linalg.inv(linalg.sqrtm(D12.T @ D12).real)
    r2 = linalg.inv(linalg.sqrtm(D21 @ D21.T).real)
    B2, D12 = B2 @ r1, D12 @ r1
    C2, D21 = r2 @ C2, r2 @ D21
    inv_g2 = 1.0 / gamma**2
    Ax = A - B2 @ D12.T @ C1
    Qx = C1.T @ (np.eye(n_z) - D12 @ D12.T) @ C1
    Rx = B2 @ B2.T - inv_g2 * B1 @ B1.T
    Ay = A - B1 @ D21.T @ C2
    Qy = B1 @ (np.eye(n_w) - D21.T @ D21) @ B1.T
    Ry = C2.T @ C2 - inv_g2 * C1.T @ C1
    solutions = []
    for name, equation in (("X", (Ax, Rx, Qx)), ("Y", (Ay.T, Ry, Qy))):
        solution, why, error = _stabilizing(*equation)
        if solution is None:
            return RiccatiVerdict("undecided", f"{name}: {why}")
        eig = np.linalg.eigvalsh(solution)
        if eig[0] < -max(MARGIN * max(abs(eig[-1]), abs(eig[0])), error):
            return RiccatiVerdict("infeasible", f"{name} is not positive semidefinite (eigen"
                                  f"value {eig[0]:.3g}, error bound {error:.3g})")  # fmt: skip
        if eig[0] < 0 and error > MARGIN * eig[-1]:
            return RiccatiVerdict("undecided", f"{name}'s least eigenvalue {eig[0]:.3g} is "
                                  f"within its error bound {error:.3g}")  # fmt: skip
        solutions.append((solution, error))
    (X, x_error), (Y, y_error) = solutions
    # X Y in balanced coordinates is similar to the original (T^-1 X Y T): the same rho.
    rho = float(np.max(np.abs(np.linalg.eigvals(X @ Y))))
    x_size, y_size = np.linalg.norm(X, 2), np.linalg.norm(Y, 2)
    spread = x_error * y_size + y_error * x_size + x_error * y_error
    if rho - spread >= gamma**2 * (1.0 + MARGIN):
        return RiccatiVerdict("infeasible", f"rho(X Y) = {rho:.6g} >= gamma^2 = {gamma**2:.6g}")
    if rho + spread < gamma**2 * (1.0 - MARGIN):
        return RiccatiVerdict("feasible", f"X, Y >= 0 and rho(X Y) = {rho:.6g} < gamma^2")
    return RiccatiVerdict("undecided", f"rho(X Y) = {rho:.6g} within its error bound "
                          f"({spread:.3g}) or rounding of gamma^2")  # fmt: skip


def _stabilizing(
    A: np.ndarray, R: np.ndarray, Q: np.ndarray
) -> tuple[np.ndarray | None, str, float]:
    """The stabilizing solution of ``A'X + XA - X R X + Q = 0`` and its error bound, or None
    and why not.

    From the ordered real Schur form of the Hamiltonian ``[[A, -R], [-Q, -A']]``: its ``n``
    stable eigenvalues must be clear of the imaginary axis, the basis block invertible, the
    solution must satisfy the equation to :data:`RESIDUAL`, and after one Newton step its
    error bound (:func:`_error_bound`) must be at most :data:`ACCURACY` of its size: beyond
    that a first-order bound is no bound.
    """
    n = A.shape[0]
    H = np.block([[A, -R], [-Q, -A.T]])
    try:
        T, U, stable = linalg.schur(H, sort="lhp")
    except (np.linalg.LinAlgError, ValueError) as exc:  # LAPACK could not order it
        return None, f"the Hamiltonian's ordered Schur form failed ({exc})", np.inf
    if stable != n:
        return None, f"{stable} of {2 * n} Hamiltonian eigenvalues are stable, not {n}", np.inf
    eigenvalues = np.linalg.eigvals(T)
    if np.min(np.abs(eigenvalues.real)) <= 1e-9 * np.max(np.abs(eigenvalues)):
        return None, "a Hamiltonian eigenvalue within rounding of the imaginary axis", np.inf
    U11, U21 = U[:n, :n], U[n:, :n]
    if np.linalg.cond(U11) > CONDITION:
        return None, "the stable subspace is not a graph (ill-conditioned basis)", np.inf
    try:
        X = linalg.solve(U11.T, U21.T).T
    except (np.linalg.LinAlgError, ValueError):
        return None, "the stable subspace is not a graph (singular basis)", np.inf
    X = (X + X.T) / 2.0
    residual = _residual(A, R, Q, X)
    size = (np.linalg.norm(A) * np.linalg.norm(X) * 2 + np.linalg.norm(X) ** 2
            * np.linalg.norm(R) + np.linalg.norm(Q))  # fmt: skip
    if np.linalg.norm(residual) > RESIDUAL * size:
        return None, "the Riccati residual is above rounding", np.inf
    lyapunov = _lyapunov(A - R @ X)
    try:
        step = np.linalg.solve(lyapunov, -residual.ravel(order="F")).reshape((n, n), order="F")
    except np.linalg.LinAlgError:
        return None, "the closed loop's Lyapunov operator is singular", np.inf
    refined = X + (step + step.T) / 2.0
    after = _residual(A, R, Q, refined)
    if np.linalg.norm(after) < np.linalg.norm(residual):
        X, residual, lyapunov = refined, after, _lyapunov(A - R @ refined)
    error = _error_bound(lyapunov, float(np.linalg.norm(residual)), _rounding(A, R, Q, X))
    if error > ACCURACY * np.linalg.norm(X):
        return (
            None,
            f"the solution's error bound is {error / np.linalg.norm(X):.2g} of its size",
            error,
        )
    return X, "", error


def _residual(A: np.ndarray, R: np.ndarray, Q: np.ndarray, X: np.ndarray) -> np.ndarray:
    """The Riccati residual ``A'X + XA - X R X + Q``."""
    return A.T @ X + X @ A - X @ R @ X + Q


def _lyapunov(closed: np.ndarray) -> np.ndarray:
    """The Kronecker form of ``E -> closed' E + E closed`` on column-major ``vec(E)``
    (``n^2`` square: the plants here have 6 to 8 states)."""
    n = closed.shape[0]
    eye = np.eye(n)
    # (I kron M)[i n + a, j n + b] = d_ij M_ab and (M kron I)[i n + a, j n + b] = M_ij d_ab
    left = np.einsum("ij,ab->iajb", eye, closed.T)
    right = np.einsum("ij,ab->iajb", closed.T, eye)
    return (left + right).reshape(n * n, n * n)


def _rounding(A: np.ndarray, R: np.ndarray, Q: np.ndarray, X: np.ndarray) -> float:
    """Bound on the rounding of a computed Riccati residual (Frobenius): ``n eps`` times the
    componentwise sizes of its terms (Higham, *Accuracy and Stability of Numerical
    Algorithms*, 2002, Section 3.5)."""
    magnitude = np.abs(X)
    terms = np.abs(A.T) @ magnitude + magnitude @ np.abs(A)
    terms += magnitude @ np.abs(R) @ magnitude + np.abs(Q)
    return float(A.shape[0] * ROUNDING * np.linalg.norm(terms))


def _error_bound(lyapunov: np.ndarray, residual: float, rounding: float) -> float:
    """First-order bound on the Frobenius error of a Riccati solution.

    The error ``E`` of a solution with residual ``res`` satisfies ``A_cl' E + E A_cl = res``
    to first order, so ``||E|| <= ||res|| / sep`` with ``sep`` the least singular value of
    the closed loop's ``lyapunov`` operator. The residual counts at least its own
    ``rounding``.
    """
    sep = np.linalg.svd(lyapunov, compute_uv=False)[-1]
    if sep == 0.0:
        return np.inf
    return max(residual, rounding) / sep


def certify_lower(plant: GeneralizedPlant, failed: list[float], routine: str) -> tuple[float, str]:
    """The largest gamma certified infeasible among the ``failed`` ones, refined, and what
    it rests on.

    Tried from the largest down, at most :data:`CERTIFIED_TRIES`; 0 when none is certified
    (a refusal of ``routine`` alone is no certificate), with the reason. A certified gamma
    below an undecided one is then moved up by :data:`REFINE_STEPS` bisections between the
    two: any gamma the conditions certify is a lower bound, tried by the search or not.
    """
    feasible, reasons, above = 0, [], None
    for gamma in sorted(set(failed), reverse=True)[:CERTIFIED_TRIES]:
        verdict = check_gamma(plant, gamma)
        if verdict.status == "infeasible":
            note = (
                f"; {feasible} failed gamma(s) above it feasible by the same conditions "
                "(numerical failures of the solver)"
                if feasible
                else ""
            )
            if above is not None:
                gamma, verdict = _refine(plant, gamma, verdict, above)
            return gamma, f"Riccati conditions at gamma={gamma:.6g}: {verdict.reason}{note}"
        feasible += verdict.status == "feasible"
        reasons.append(verdict.reason)
        above = gamma
    why = reasons[0] if reasons else "no gamma below the upper end failed"
    return 0.0, (
        f"no gamma certified infeasible by the Riccati conditions ({len(reasons)} tried; "
        f"the largest: {why}); {routine} refusals are no certificate"
    )


def _refine(
    plant: GeneralizedPlant, certified: float, verdict: RiccatiVerdict, above: float
) -> tuple[float, RiccatiVerdict]:
    """Bisect between a ``certified`` gamma and the uncertified one ``above`` it
    (feasibility is monotone in gamma), keeping the largest certified and its verdict."""
    for _ in range(REFINE_STEPS):
        middle = (certified + above) / 2.0
        trial = check_gamma(plant, middle)
        if trial.status == "infeasible":
            certified, verdict = middle, trial
        else:
            above = middle
    return certified, verdict
