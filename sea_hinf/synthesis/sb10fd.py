"""SLICOT SB10FD (continuous H-infinity controller at a fixed gamma), called as slycot does.

Its own module so that :mod:`sea_hinf.synthesis.search` stays about the search.
"""

from __future__ import annotations

import numpy as np
from slycot import _wrapper
from slycot.exceptions import SlycotArithmeticError, SlycotParameterError


def call_sb10fd(
    n: int, m: int, p: int, ncon: int, nmeas: int, gamma: float, *matrices: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Return ``(Ak, Bk, Ck, Dk, rcond)`` of SLICOT SB10FD, as ``slycot.sb10fd`` does.

    SB10FD: P. Hr. Petkov, D.-W. Gu, M. M. Konstantinov, "Fortran 77 routines for Hinf and
    H2 design of continuous-time linear control systems", Rep. 98-14, Department of
    Engineering, Leicester University, 1998 (the formulas of K. Glover, J. C. Doyle, Systems &
    Control Letters 11:167-172, 1988). The same compiled routine, arguments and workspace
    (slycot's default size, tolerance 0) as ``slycot.sb10fd``, hence the same bits; only the
    refusal is cheaper: ``slycot.sb10fd`` parses its whole docstring to word the exception of
    every refused gamma, and about half the gammas of a search are refused. Go back to
    ``slycot.sb10fd`` if a slycot release changes its wrapper's signature.

    Raises
    ------
    slycot.exceptions.SlycotArithmeticError
        SB10FD refused (``info`` > 0; its meaning: ``search._SB10FD_INFO``).
    slycot.exceptions.SlycotParameterError
        An argument was illegal (``info`` < 0): a bug here, not a refusal.
    """
    q = max(m - ncon, ncon, p - nmeas, nmeas)  # slycot's default ("good performance") size
    ldwork = 2 * q * (3 * q + 2 * n) + max(
        1, (n + q) * (n + q + 6), q * (1 + max(n, q, 5) + 1),
        2 * n * (n + 2 * q) + max(
            1, 4 * q * q + max(2 * q, 3 * n * n + max(2 * n * q, 10 * n * n + 12 * n + 5)),
            q * (3 * n + 3 * q + max(2 * n, 4 * q + max(n, q))),
        ),
    )  # fmt: skip
    *out, info = _wrapper.sb10fd(n, m, p, ncon, nmeas, gamma, *matrices, 0.0, ldwork)
    if info > 0:
        raise SlycotArithmeticError(f"SB10FD refused: INFO={info}", info)
    if info < 0:
        raise SlycotParameterError(f"SB10FD: argument {-info} had an illegal value", info)
    return tuple(out)
