"""SB10FD through slycot's compiled entry: slycot.sb10fd's bits and refusal codes."""

from __future__ import annotations

import numpy as np
import pytest
import slycot

from sea_hinf.plant import build_generalized_plant
from sea_hinf.synthesis import sb10fd
from sea_hinf.synthesis.formulations import build_formulations
from tests.conftest import paper_spec


@pytest.mark.parametrize("gamma", [0.05, 0.2, 1.0, 4.0])  # refused and achieved on k3000
def test_sb10fd_entry_gives_slycots_bits_and_refusal_codes(gamma):
    """sb10fd.call_sb10fd (slycot's compiled entry) against slycot.sb10fd: the same arrays
    bit for bit, or the same INFO code when SB10FD refuses the gamma."""
    plant = build_generalized_plant(paper_spec(3000))
    for _, scaled, _ in build_formulations(plant):
        args = (scaled.order, scaled.B.shape[1], scaled.C.shape[0], plant.n_control,
                plant.n_measurements, gamma, scaled.A, scaled.B, scaled.C, scaled.D)  # fmt: skip
        try:
            expected = slycot.sb10fd(*args)
        except slycot.exceptions.SlycotError as exc:
            with pytest.raises(slycot.exceptions.SlycotArithmeticError) as refused:
                sb10fd.call_sb10fd(*args)
            assert refused.value.info == exc.info
            continue
        for mine, theirs in zip(sb10fd.call_sb10fd(*args), expected, strict=True):
            assert np.array_equal(mine, theirs)
