"""Typed design specs (pydantic v2): actuator, desired impedance, weights, sensors.

One spec describes one synthesis problem of the paper's Fig. 4. Every quantity is in SI
units; the field descriptions say which. Defaults reproduce the paper's Section III.
Specs are read from YAML by :mod:`sea_hinf.loading`, the only place that loads them.

Signal conventions (the paper's Section III-A): the SEA state is
``x = [theta, theta_dot, q, q_dot]`` = motor position and velocity, link position and
velocity. ``W_out`` and ``W_sense`` pick among these (plus the spring deflection
``theta - q``), by name or as the paper's 0/1 vectors.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
from pydantic import (
    Field,
    field_validator,
    model_validator,
)

from sea_hinf.actuators import Actuator, SeaParameters
from sea_hinf.quantities import Units, units_for
from sea_hinf.settings import (
    UNCERTAIN_PARAMETERS,
    Baseline,
    EnvironmentRange,
    Implementation,
    Requirements,
    Simulation,
    Synthesis,
    Uncertainty,
)
from sea_hinf.spec_fields import ADMITTANCE_OUTPUT, SIGNAL_ROWS, FieldError, StrictModel
from sea_hinf.targets import Target
from sea_hinf.tune_spec import Tune
from sea_hinf.weights import Weights

SAMPLED_UNSUPPORTED = ("min_sample_rate",)
"""Requirements whose checks assume a continuous controller (not yet for design: sampled)."""
SAFE_SAMPLED_MARGINS = {"min_gain_margin": 6.0, "min_phase_margin": 45.0}
"""The margins a sampled design sold as safe (``passive: environment``) holds at its rate
unless the spec sets them, with a delay margin of one sample (issue 29): floors an engineer
accepts for hardware (the unconstrained sampled designs have 2.6 to 5.7 dB at 1 kHz)."""
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$(?!\n)")
"""A spec name, which names its output folder; the JSON Schema carries the same pattern.

Written to mean the same under Python's ``re.search`` (the loader, the jsonschema package)
and ECMA-262 (editors): Python's ``$`` also matches before a final newline, which the
``(?!\n)`` refuses, so ``"abc\n"`` cannot name a folder ``abc`` + newline.
"""


MAX_NAME_LENGTH = 100


class Spec(StrictModel):
    """A complete design spec: one SEA, one desired impedance, one synthesis problem."""

    name: str = Field(
        description="Design name; also the output folder's name (letters, digits, . _ -)."
    )
    description: str = Field("", description="Free text for the report.")
    actuator: Actuator
    target: Target
    weights: Weights = Field(default_factory=Weights)
    synthesis: Synthesis = Field(default_factory=Synthesis)
    simulation: Simulation = Field(default_factory=Simulation)
    implementation: Implementation = Field(
        default_factory=Implementation,
        description="Reduction, discretization and C export; by default none of them.",
    )
    uncertainty: Uncertainty | None = Field(
        None, description="Actuator parameter tolerances; absent: no robustness check."
    )
    environment: EnvironmentRange = Field(
        default_factory=EnvironmentRange,
        description="Passive environments the coupled-stability analysis checks.",
    )
    requirements: Requirements = Field(
        default_factory=Requirements, description="Limits checked on the result."
    )
    baseline: Baseline = Field(
        default_factory=Baseline, description="The passivity-based controller of compare."
    )
    tune: Tune | None = Field(
        None, description="What seahinf tune minimizes and turns; absent: the defaults."
    )

    @field_validator("name")
    @classmethod
    def _check_name(cls, value: str) -> str:
        if not NAME_PATTERN.search(value) or len(value) > MAX_NAME_LENGTH:
            raise ValueError(
                "must start with a letter or digit and contain only letters, digits, '.', '_' "
                "and '-' (at most 100 characters): it names the output folder"
            )
        return value

    @model_validator(mode="after")
    def _resolve(self) -> Spec:
        n_sensors = self.weights.sense_matrix().shape[0]
        self.synthesis.noise_levels(n_sensors)  # raises on a length mismatch
        self.implementation.resolutions(n_sensors)  # (the same)
        if self.uncertainty is not None:
            allowed = UNCERTAIN_PARAMETERS[self.actuator.kind]
            foreign = [n for n in self.uncertainty.tolerances() if n not in allowed]
            if foreign:
                raise ValueError(
                    f"uncertainty: a {self.actuator.kind} actuator has no "
                    + ", ".join(foreign)
                    + "; tolerances apply to "
                    + ", ".join(allowed)
                )
        if self.target.matches_admittance:
            self._match_velocity()
        self._check_sampled_combinations()
        if (
            self.tune is not None
            and self.tune.objective == "force_noise"
            and (
                self.implementation.encoder_resolution is None
                or self.implementation.control_rate_hz is None
            )
        ):
            raise FieldError(("tune", "objective"), "force_noise needs implementation."
                             "encoder_resolution and implementation.control_rate_hz")  # fmt: skip
        impl = self.implementation
        if self.requirements.max_force_noise_rms is not None and (
            impl.encoder_resolution is None or impl.control_rate_hz is None
        ):
            raise FieldError(
                ("requirements", "max_force_noise_rms"),
                "needs implementation.encoder_resolution and implementation.control_rate_hz: "
                "it bounds the encoders' quantization noise in the loop that runs",
            )
        self._encoder_noise(n_sensors)
        max_force = self.sea.max_force
        if self.weights.control is None:
            # Fill the documented default so that the spec echo shows the value used.
            weights = self.weights.model_copy(update={"control": 1.0 / max_force})
            object.__setattr__(self, "weights", weights)
        if self.requirements.max_peak_force is None:
            update = {"max_peak_force": max_force}
            requirements = self.requirements.model_copy(update=update)
            object.__setattr__(self, "requirements", requirements)
        self._safe_sampled_margins()
        return self

    def _safe_sampled_margins(self) -> None:
        """Fill :data:`SAFE_SAMPLED_MARGINS` and one sample of delay margin for a sampled design
        sold as safe, each unless the spec sets it (0 dB or 0 deg waives the gain or phase
        floor); the report lists them with the other requirements, held on the loop that
        runs."""
        impl = self.implementation
        if impl.design != "sampled" or self.synthesis.passive != "environment":
            return
        floors = {**SAFE_SAMPLED_MARGINS, "min_delay_margin": 1.0 / impl.control_rate_hz}
        req = self.requirements
        update = {name: value for name, value in floors.items() if getattr(req, name) is None}
        requirements = req.model_copy(update=update)
        requirements.__pydantic_fields_set__.difference_update(update)  # defaults, not choices
        object.__setattr__(self, "requirements", requirements)

    def _check_sampled_combinations(self) -> None:
        """Refuse, all in one message, what ``design: sampled`` does not yet do.

        Every refused field is named at once (a user fixing them one run at a time met the
        next only on the next run).
        """
        if self.implementation.design != "sampled":
            return
        impl = self.implementation
        refused = [f"requirements.{name}" for name in SAMPLED_UNSUPPORTED
                   if getattr(self.requirements, name)]  # fmt: skip
        if self.synthesis.passive is True:
            refused.append("synthesis.passive: true")
        if impl.anti_windup:
            refused.append("implementation.anti_windup")
        accepted = ("; synthesis.passive: environment is accepted with design: sampled, and "
                    "requirements.passive: true holds its loop to passivity at the rate"
                    if self.synthesis.passive is True else "")  # fmt: skip
        if refused:
            raise FieldError(
                ("implementation", "design"),
                "sampled cannot yet be combined with " + ", ".join(refused) + " (each "
                f"assumes a continuous controller; use design: discretize for them{accepted})",
            )

    def _encoder_noise(self, n_sensors: int) -> None:
        """Fill the sensor noise from the encoders' quantization, q/sqrt(12), when not given."""
        q = self.implementation.resolutions(n_sensors)
        if q is None or "sensor_noise" in self.synthesis.model_fields_set:
            return
        noise = [float(v) for v in q / np.sqrt(12.0)]
        synthesis = self.synthesis.model_copy(update={"sensor_noise": noise})
        synthesis.__pydantic_fields_set__.discard("sensor_noise")  # derived, not a choice
        object.__setattr__(self, "synthesis", synthesis)

    def _match_velocity(self) -> None:
        """Default W_out to link_velocity for a zero-stiffness target; refuse another."""
        velocity = SIGNAL_ROWS[ADMITTANCE_OUTPUT]
        if "output" not in self.weights.model_fields_set:
            weights = self.weights.model_copy(update={"output": ADMITTANCE_OUTPUT})
            weights.__pydantic_fields_set__.discard("output")  # a default, not a choice
            object.__setattr__(self, "weights", weights)
        elif tuple(self.weights.output_row()[0]) != velocity:
            raise FieldError(
                ("weights", "output"),
                "a zero-stiffness target is matched as an admittance, F_ext -> link "
                "velocity: output must be link_velocity (or left out)",
            )

    @property
    def sea(self) -> SeaParameters:
        """The actuator as the model sees it (see :class:`SeaParameters`), any kind."""
        return self.actuator.parameters()

    @property
    def units(self) -> Units:
        """Units and labels of every physical quantity for this spec's actuator kind."""
        return units_for(self.actuator.kind)

    def echo(self) -> dict:
        """Return the resolved spec, defaults included, as plain data for reports."""
        return self.model_dump(mode="json")

    def with_sensors(self, sensors: Sequence[str]) -> Spec:
        """The same spec measuring other signals (e.g. the baseline's, for a fair comparison).

        A per-sensor ``synthesis.sensor_noise`` list no longer fits: the smallest is kept.
        """
        data = self.model_dump()
        data["weights"]["sense"] = list(sensors)
        noise = data["synthesis"]["sensor_noise"]
        if isinstance(noise, list):
            data["synthesis"]["sensor_noise"] = min(noise)
        return Spec.model_validate(data)
