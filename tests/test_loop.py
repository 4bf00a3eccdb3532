"""Closing the physical loop and stepping it (sea_hinf.loop)."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from sea_hinf.loop import evaluate_controller
from tests.conftest import paper_design


def test_an_unstable_loop_is_stepped_without_numpy_warnings():
    """The step of a loop the caller will refuse overflows silently (a passive design's
    round printed numpy's overflow warnings, found by random specs); a stable one is the
    design's own."""
    d = paper_design(3000)
    flipped = dataclasses.replace(d.controller, C=-4000 * d.controller.C, D=-4000 * d.controller.D)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        evaluation = evaluate_controller(d.spec, flipped)
        stable = evaluate_controller(d.spec, d.controller)
    assert not evaluation.loop.is_stable()
    assert not np.all(np.isfinite(evaluation.response.outputs))  # it did diverge
    assert stable.metrics.max_tracking_error == d.evaluation.metrics.max_tracking_error
