"""Online redesign: a new member at an off-grid target, fast, near its own sampled optimum.

The new member shares the schedule's realization (its loop has the cascade's eigenvalues,
so it may be switched to at any time) and its verified discrete norm is within the stated
cost of the target's own SB10DD design.
"""

from __future__ import annotations

import numpy as np

from sea_hinf.online_redesign import prepare_redesign, redesign_member, swept
from sea_hinf.sampled_plant import sampled_loop_matrices
from sea_hinf.sampled_schedule import verify_sampled
from sea_hinf.switching import (
    member_controllers,
)
from tests.test_switching import OFF_GRID, SAMPLED, own_sampled_optimum, sampled_of, sea_of

MAX_REDESIGN_COST_RATIO = 1.02
"""The stated cost of a redesigned member: within 2 % of the target's own sampled optimum
(measured 1.0007 at 3130 N/m, 1.003 at 4000; 1.085 at 700 N/m, where the cone program on
the same basis reaches 1.074: the basis, not the fast solver, limits it there)."""


def test_redesigned_member_matches_its_own_optimum_and_joins_the_cascade():
    schedule = sampled_of(SAMPLED)
    C, D, _ = redesign_member(prepare_redesign(schedule), OFF_GRID)
    K = schedule.controller(C, D)
    norm = verify_sampled(swept(schedule, OFF_GRID), K, schedule.sample_time, schedule.delay)
    assert norm <= MAX_REDESIGN_COST_RATIO * own_sampled_optimum(OFF_GRID)
    sea = sea_of(schedule)
    member = sampled_loop_matrices(sea, member_controllers(schedule, [0])[0])[0]
    new = sampled_loop_matrices(sea, K)[0]
    expected = np.sort_complex(np.linalg.eigvals(member))
    assert np.allclose(np.sort_complex(np.linalg.eigvals(new)), expected, rtol=1e-6, atol=1e-6)
