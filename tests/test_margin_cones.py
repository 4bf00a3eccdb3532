"""Margins by construction: the bounds the requirements map to, and a design that meets them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sea_hinf.analysis.margins import assess_margins
from sea_hinf.loading import load_spec
from sea_hinf.margin_cones import margin_bounds
from sea_hinf.passive_design import design_passive
from sea_hinf.plant import build_physical_loop_plant
from sea_hinf.settings import Requirements
from tests.conftest import SPECS
from tests.test_uncertainty import hand_loop


@pytest.mark.parametrize(
    ("fields", "peak", "delay"),
    [
        ({}, math.inf, 0.0),
        ({"min_gain_margin": 20 * math.log10(2)}, 2.0, 0.0),  # GM 2 <- |S| <= 2
        ({"min_phase_margin": 60.0}, 1.0, 0.0),  # 2 arcsin(1 / 2) = 60 deg
        ({"min_phase_margin": 45.0}, 1 / (2 * math.sin(math.radians(22.5))), 0.0),
        ({"min_gain_margin": 6.0, "min_phase_margin": 60.0}, 1.0, 0.0),  # the tighter one
        ({"min_delay_margin": 1e-3}, math.inf, 1e-3),
    ],
)
def test_requirements_map_to_a_sensitivity_peak_and_a_delay(fields, peak, delay):
    found_peak, found_delay = margin_bounds(Requirements(**fields))
    assert found_peak == pytest.approx(peak, rel=1e-12) and found_delay == delay


def test_a_passive_design_meets_margin_requirements_by_construction():
    """Issue 26: the shipped k3000 passive design had 1 dB and 6 degrees; asked for 6 dB,
    45 degrees and 0.5 ms it is designed to meet them: the exact margins agree, and the loop
    closed by hand stays stable with the controller's gain doubled and halved (6 dB either
    side), on every actuator of the box."""
    spec = load_spec(SPECS / "k3000-passive.yaml")
    asked = {"min_gain_margin": 6.0, "min_phase_margin": 45.0, "min_delay_margin": 5e-4}
    spec = spec.model_copy(update={"requirements": spec.requirements.model_copy(update=asked)})
    design = design_passive(spec, objective="step")
    assert design.verified and design.passivity.passive and design.box.stable == 27
    margins = assess_margins(build_physical_loop_plant(spec), design.controller)
    assert margins.closed_loop_stable
    assert min(margins.gain_margin_db, -margins.lower_gain_margin_db) >= 6.0
    assert abs(margins.phase_margin) >= 45.0 and margins.delay_margin >= 5e-4
    nominal = spec.actuator.model_dump()
    for factor in (0.5, 2.0):
        scaled = design.controller
        scaled = type(scaled)(scaled.A, scaled.B, factor * scaled.C, factor * scaled.D,
                              scaled.inputs, scaled.outputs)  # fmt: skip
        growth = np.linalg.eigvals(hand_loop(nominal, scaled)[0]).real.max()
        assert growth < 0.0, factor
    assert design.evaluation.metrics.max_tracking_error < 0.50  # the price: none at 49 %
