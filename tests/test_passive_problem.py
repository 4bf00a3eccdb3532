"""The cone solve behind the passive designs: what it accepts from Clarabel."""

from __future__ import annotations

from types import SimpleNamespace

import clarabel
import numpy as np
import pytest

from sea_hinf.errors import InfeasibleError
from sea_hinf.passive_problem import solve_cones

# minimize t subject to x <= 2, -x <= -1 (x >= 1) and ||x|| <= t: x = 1, t = 1
BLOCKS = [(np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([2.0, -1.0]))]
CONES = [(np.array([[0.0, -1.0], [-1.0, 0.0]]), np.zeros(2), 1, 2)]


def test_a_solved_problem_gives_its_optimum():
    coefficients, seconds = solve_cones(BLOCKS, CONES)
    assert coefficients == pytest.approx([1.0], abs=1e-7)
    assert seconds >= 0.0


def _stopped_with(monkeypatch: pytest.MonkeyPatch, status: object, finite: bool = True) -> None:
    """Let Clarabel solve, then report ``status`` (with a NaN iterate unless ``finite``)."""
    solver_class = clarabel.DefaultSolver

    class Stopped:
        def __init__(self, *arguments):
            self.solver = solver_class(*arguments)

        def solve(self):
            solution = self.solver.solve()
            x = np.asarray(solution.x) if finite else np.full(len(solution.x), np.nan)
            return SimpleNamespace(x=x, status=status, solve_time=solution.solve_time)

    monkeypatch.setattr(clarabel, "DefaultSolver", Stopped)


@pytest.mark.parametrize(
    ("status", "finite", "stalled", "accepted"),
    [
        (clarabel.SolverStatus.AlmostSolved, True, False, True),
        (clarabel.SolverStatus.InsufficientProgress, True, False, False),
        (clarabel.SolverStatus.InsufficientProgress, True, True, True),
        # the rotary joint's weighted passive design stopped so (failed by it on some kernels)
        (clarabel.SolverStatus.NumericalError, True, False, False),
        (clarabel.SolverStatus.NumericalError, True, True, True),
        (clarabel.SolverStatus.NumericalError, False, True, False),
        (clarabel.SolverStatus.PrimalInfeasible, True, True, False),
        (clarabel.SolverStatus.MaxIterations, True, True, False),
    ],
)
def test_a_stopped_iterate_is_kept_only_for_callers_that_verify_it(
    monkeypatch, status, finite, stalled, accepted
):
    """``stalled``: the passive design's rounds, whose result the exact tests decide."""
    _stopped_with(monkeypatch, status, finite)
    if accepted:
        coefficients, _ = solve_cones(BLOCKS, CONES, stalled=stalled)
        assert coefficients == pytest.approx([1.0], abs=1e-7)
    else:
        with pytest.raises(InfeasibleError, match=f"not solved \\({status}\\)"):
            solve_cones(BLOCKS, CONES, stalled=stalled)
