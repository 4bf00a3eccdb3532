"""Units and words by actuator kind: a rotary SEA's outputs say torque, inertia, max_torque."""

from __future__ import annotations

import pytest

from sea_hinf.quantities import units_for

ROTARY_TEXT = [
    ("Motor force during the step", "Motor torque during the step"),
    ("peak force 7.3 N", "peak torque 7.3 N"),  # units are the table's, not the words'
    ("clipped at max_force", "clipped at max_torque"),
    ("misses max_force_noise_rms", "misses max_force_noise_rms"),  # a requirement's key
    ("misses max_peak_force", "misses max_peak_force"),
    ("a force history draws energy, worst force at 10 rad/s",
     "a torque history draws energy, worst torque at 10 rad/s"),
    ("force noise (N m RMS)", "torque noise (N m RMS)"),
    ("stiffest wall against environment mass", "stiffest wall against environment inertia"),
    ("the force sensor", "the force sensor"),  # no rule: left alone
]  # fmt: skip


@pytest.mark.parametrize(("linear", "rotary"), ROTARY_TEXT)
def test_rotary_words_replace_whole_words(linear, rotary):
    assert units_for("rotary").words(linear) == rotary
    assert units_for("linear").words(linear) == linear


def test_every_kind_has_every_quantity_unit():
    for kind in ("linear", "rotary"):
        units = units_for(kind).as_map()
        assert {"force", "stiffness", "damping", "mass", "admittance", "frequency"} <= set(units)
    assert units_for("rotary").admittance.unit == "(rad/s)/(N m)"
