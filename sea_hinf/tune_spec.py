"""The spec's optional ``tune:`` section: what ``seahinf tune`` minimizes and which knobs it turns.

The requirements of the spec are the constraints (:mod:`sea_hinf.tuning`); this section only
names the objective and the knobs with their ranges. Without it the objective is the step's
max tracking error and the knobs are the three weights the paper picked by hand.
"""

from __future__ import annotations

import copy
from typing import Literal

from pydantic import Field, model_validator

from sea_hinf.spec_fields import Positive, StrictModel

KNOBS = {
    "weights.control": ("W_u, 1/N", (0.002, 0.2)),
    "weights.error.dc_gain_factor": ("W_error's DC gain over k_des", (10.0, 1000.0)),
    "weights.error.cutoff": ("W_error's corner, rad/s", (1.0, 100.0)),
    "weights.external": ("W_ext", (0.1, 10.0)),
    "synthesis.sensor_noise": ("sensor noise of every sensor, m", (1e-8, 1e-4)),
}
"""The fields a tune may turn: what each is, and the default range (log-spaced) when asked for
without one. The first three are the default knobs (the paper's hand-picked 1/22, 100, 10 sit
inside their ranges)."""
DEFAULT_KNOBS = ("weights.control", "weights.error.dc_gain_factor", "weights.error.cutoff")
OBJECTIVES = ("max_tracking_error", "peak_force", "force_noise", "gamma")


class Knob(StrictModel):
    """One field turned by the tune, over ``[low, high]`` (log-scaled unless ``log: false``)."""

    field: Literal[tuple(KNOBS)] = Field(description="The spec field turned (see KNOBS).")
    low: Positive | None = Field(None, description="Lowest value tried; default per field.")
    high: Positive | None = Field(None, description="Highest value tried; default per field.")
    log: bool = Field(True, description="Sample log-uniformly (the weights span decades).")

    @model_validator(mode="after")
    def _fill_range(self) -> Knob:
        low, high = KNOBS[self.field][1]
        object.__setattr__(self, "low", self.low if self.low is not None else low)
        object.__setattr__(self, "high", self.high if self.high is not None else high)
        if self.low >= self.high:
            raise ValueError(f"low ({self.low:g}) must be below high ({self.high:g})")
        return self


class Tune(StrictModel):
    """What ``seahinf tune`` minimizes, over which knobs; the requirements are the limits."""

    objective: Literal[OBJECTIVES] = Field(
        "max_tracking_error",
        description="Minimized over the designs that meet every requirement: the step's max "
        "tracking error, its peak motor force, the encoders' RMS force noise (needs "
        "implementation.encoder_resolution and control_rate_hz) or the verified gamma.",
    )
    knobs: list[Knob] = Field(
        default_factory=lambda: [Knob(field=name) for name in DEFAULT_KNOBS],
        min_length=1,
        description="The fields turned, with their ranges; default the three weights the "
        "paper picked by hand (weights.control, weights.error.dc_gain_factor and cutoff).",
    )

    @model_validator(mode="after")
    def _distinct(self) -> Tune:
        fields = [k.field for k in self.knobs]
        if len(set(fields)) < len(fields):
            raise ValueError("each field may be a knob once")
        return self


def tuned_data(data: dict, knobs: dict[str, float]) -> dict:
    """The spec data with each knob's field set (nested: ``weights.error.cutoff``)."""
    tuned = copy.deepcopy(data)
    for field, value in knobs.items():
        *path, last = field.split(".")
        node = tuned
        for part in path:
            node = node.setdefault(part, {})
        node[last] = float(value)
    return tuned
