"""The optional spec sections: synthesis, simulation, baseline, requirements,
implementation, environment and uncertainty."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import (
    Field,
    field_validator,
    model_validator,
)

from sea_hinf.spec_fields import (
    MAX_MAGNITUDE,
    MAX_PHASE_MARGIN,
    MAX_RATE_HZ,
    MIN_RATE_HZ,
    YAML_BOOLEANS,
    FieldError,
    NonNegative,
    Positive,
    StrictModel,
)


class Synthesis(StrictModel):
    """Settings of the gamma iteration (docs/design-note.md, section "Gamma search")."""

    sensor_noise: Positive | list[Positive] = Field(
        1e-6,
        description="Sensor-noise amplitude per measured signal (m for positions, m/s for "
        "velocities), one value or one per sensor. It regularizes the otherwise singular "
        "problem and is physical: smaller noise gives closer matching and faster controller "
        "poles. Default 1e-6 m, a good position encoder.",
    )
    gamma_tolerance: float = Field(
        1e-4,
        gt=1e-9,
        lt=0.5,
        description="Relative width of the final bracket [lower, upper] of the optimal gamma.",
    )
    backoff: float = Field(
        0.01,
        ge=0,
        le=1,
        description="The final controller is designed at (1 + backoff) * upper; a little "
        "above the optimum gives a better-conditioned, slower controller (k_des 3000 N/m: "
        "0.5 % puts the fastest pole at 5.5e4 rad/s, 1 % at 2.8e4, 2 % at 1.4e4). Lower it "
        "for a norm closer to the optimum, raise it for a slower control loop.",
    )
    passive: bool | Literal["environment"] = Field(
        False,
        description="Deliver a controller that is safe to touch instead of the unconstrained "
        "H-infinity optimum (which is still computed, for the report's price of passivity). "
        "true: the rendered admittance F_ext -> link velocity is positive real, stable "
        "against every passive environment (sea_hinf.passive_design). environment: stable "
        "against the spec's environment class only, checked exactly in stiffness; choose it "
        "when full passivity costs too much tracking (targets near the spring's stiffness). "
        "With implementation.design: sampled only environment is accepted, and it verifies "
        "rather than constrains: the sampled design is delivered when its loop at the rate "
        "meets the class, else the design fails with the stiffest wall, rate and contact "
        "damping it is certified for. false: the H-infinity optimum of the gamma search.",
    )
    passive_objective: Literal["step", "weighted"] = Field(
        "step",
        description="What the passive design minimizes. step (default): the force step's "
        "max |q - q_des|, the figure the passivity-based baseline is judged by and the one "
        "the weighted norm tracks badly near the spring's stiffness. weighted: the Fig. 4 "
        "weighted matching norm, the H-infinity objective; choose it to compare with the "
        "unconstrained design on its own terms, or when the step objective does not "
        "converge.",
    )
    gamma_min: Positive = Field(1e-6, description="Smallest gamma searched.")
    gamma_max: Positive = Field(1e8, description="Largest gamma searched before giving up.")

    @field_validator("passive", mode="before")
    @classmethod
    def _check_passive(cls, value: object) -> object:
        if value is True or value is False or value == "environment":
            return value
        quoted = isinstance(value, str) and value.lower() in YAML_BOOLEANS
        note = " (a quoted value is text: write it without quotes)" if quoted else ""
        raise ValueError(f"must be true, false or environment, got {value!r}{note}")

    @model_validator(mode="after")
    def _check_range(self) -> Synthesis:
        if self.gamma_min >= self.gamma_max:
            raise ValueError("gamma_min must be smaller than gamma_max")
        return self

    def noise_levels(self, n_sensors: int) -> np.ndarray:
        """Return one noise amplitude per sensor."""
        if isinstance(self.sensor_noise, list):
            if len(self.sensor_noise) != n_sensors:
                raise FieldError(
                    ("synthesis", "sensor_noise"),
                    f"has {len(self.sensor_noise)} values for {n_sensors} sensors; give one "
                    "value, or one per signal of weights.sense",
                )
            return np.array(self.sensor_noise)
        return np.full(n_sensors, self.sensor_noise)


class Simulation(StrictModel):
    """The closed-loop test: a step in F_ext, as in the paper's Figs. 5 to 8."""

    step: Positive = Field(1.0, description="Step amplitude of F_ext, N.")
    duration: float = Field(
        0.3,
        ge=1e-6,
        le=1000,
        description="Simulated time, s; at least a microsecond (the fastest controller "
        "poles are near 1e5 rad/s, so a shorter step shows nothing).",
    )
    samples: int = Field(3001, ge=101, le=1_000_000, description="Time points, 1.")
    settling_band: float = Field(
        0.02, gt=0, lt=1, description="Relative band around the final value for settling time."
    )


class Baseline(StrictModel):
    """The passivity-based impedance controller the paper compares against ([17]).

    Used by ``seahinf compare`` (see :mod:`sea_hinf.baseline`). Its stiffness gain follows
    from the target and the spring; only the apparent motor inertia is a free choice
    (the paper gives no rule for it).
    """

    inertia_ratio: float = Field(
        0.1,
        gt=0,
        le=1,
        description="B_theta / m_m, 1: apparent motor inertia that the torque feedback "
        "leaves, as a fraction of the motor mass. Smaller values make the motor lighter "
        "(closer to a second-order impedance) but need a larger torque-feedback gain "
        "m_m/B_theta and faster loops. Default 0.1, a round tenfold reduction close to the "
        "best for the paper's softest target (about 0.12 there; larger ratios leave the "
        "motor's inertia visible as overshoot, smaller ones lose accuracy again), the only "
        "paper case where it matters: on stiffer targets the motor-side PD dominates.",
    )
    damping_gain: NonNegative | None = Field(
        None,
        description="D_theta, N/(m/s): motor-side damping gain. Default (null): chosen so "
        "that the rendered impedance's low-frequency damping equals the target's, passive "
        "motor and link damping included. Set it to trade overshoot for sluggishness.",
    )


class Requirements(StrictModel):
    """Pass/fail limits on a finished design, checked by ``synth`` and ``batch``.

    Checked after synthesis and simulation (see :mod:`sea_hinf.requirements`); a missed one
    makes the run exit with code 1, so CI fails when a design no longer meets its limits.
    Every field is optional and a field left out is not checked, except ``max_peak_force``,
    which defaults to the actuator's ``max_force`` (raise it to accept saturating designs).
    """

    max_gamma: Positive | None = Field(
        None,
        description="Largest accepted verified closed-loop H-infinity norm (the achieved "
        "gamma of the weighted loop), 1. Bounds the weighted matching error for any F_ext.",
    )
    max_tracking_error: Positive | None = Field(
        None,
        description="Largest accepted max |q - q_des| during the step, relative to the "
        "desired static deflection, 1 (0.1 = 10 %).",
    )
    max_overshoot: NonNegative | None = Field(
        None, description="Largest accepted step overshoot of q, relative, 1 (0.05 = 5 %)."
    )
    max_settling_time: Positive | None = Field(
        None,
        description="Latest accepted settling time of q into simulation.settling_band, s; a "
        "step that does not settle within simulation.duration misses it.",
    )
    max_peak_force: Positive | None = Field(
        None,
        description="Largest accepted peak motor force |u| during the step, N. Default: the "
        "actuator's max_force, so a design that would saturate the motor fails.",
    )
    max_force_noise_rms: Positive | None = Field(
        None,
        description="Largest accepted RMS motor-force noise from the encoders' quantization "
        "in the loop that runs, N (needs implementation.encoder_resolution and "
        "control_rate_hz). A fine encoder and a high-gain controller can make the motor "
        "buzz: the report warns above a tenth of max_force.",
    )
    passive: bool = Field(
        False,
        description="Require a passive rendered impedance (the loop as seen from F_ext is "
        "positive real), so the actuator stays stable against any passive environment.",
    )
    coupled_stable: bool = Field(
        False,
        description="Require stability against every passive environment of the spec's "
        "environment class (the whole class by a frequency sweep; with design: sampled, at "
        "the loop rate with its delay, on a sampled grid of the class).",
    )
    min_gain_margin: NonNegative | None = Field(
        None,
        description="Smallest accepted gain margin of the loop broken at the motor force, dB "
        "(6 is a common floor): how much motor-force gain error the loop tolerates. A "
        "synthesis.passive design is designed to meet it (a bound on the sensitivity).",
    )
    min_phase_margin: Annotated[float, Field(ge=0, le=MAX_PHASE_MARGIN)] | None = Field(
        None,
        description="Smallest accepted phase margin at the motor force, degrees (45 is a "
        "common floor), over every gain crossover. A synthesis.passive design is designed "
        "to meet it.",
    )
    min_delay_margin: Positive | None = Field(
        None,
        description="Smallest accepted delay margin at the motor force, s: the loop delay "
        "(sampling, computation, amplifier) it must survive; several samples of the loop rate. "
        "A synthesis.passive design is designed to meet it.",
    )
    min_sample_rate: Annotated[float, Field(ge=MIN_RATE_HZ, le=MAX_MAGNITUDE)] | None = Field(
        None,
        description="Loop rate the controller must still work at, Hz: sampled at this rate "
        "the closed loop must stay stable. Set it to the rate of the target hardware. At "
        "least 10 Hz: no slower loop controls an actuator's spring-mass mode.",
    )


class Implementation(StrictModel):
    """How the controller is to run on hardware: order reduction, loop rate, C export.

    By default no reduction and no discretization are analyzed. When a reduction
    is asked for, the discretization and the C header use the reduced controller.
    """

    control_rate_hz: Annotated[float, Field(ge=MIN_RATE_HZ, le=MAX_RATE_HZ)] | None = Field(
        None,
        description="Control loop rate of the target hardware, Hz. Given: the controller is "
        "discretized at this rate and checked in a sampled loop (stability, force step), "
        "with a warning when the rate is too slow for its fastest pole. At least 10 Hz: no "
        "slower loop controls an actuator's spring-mass mode.",
    )
    discretization: Literal["tustin", "zoh"] = Field(
        "tustin",
        description="Tustin (bilinear: keeps the controller's stability and DC gain) or zoh "
        "(zero-order hold on the measurements: about half a sample of extra delay).",
    )
    reduce_to: Annotated[int, Field(ge=1, le=1000)] | None = Field(
        None,
        description="Reduce the controller to this many states by balanced truncation. "
        "Lower orders are cheaper and slower (lower loop rate) but cost matching.",
    )
    reduction_tolerance: Annotated[float, Field(ge=1, le=1e6)] | None = Field(
        None,
        description="Or: reduce to the smallest order whose verified closed-loop norm is at "
        "most this ratio times the full-order norm (1.05 = 5 % worse), 1.",
    )
    c_header: bool = Field(
        False,
        description="Write the discrete controller as controller.h (needs control_rate_hz).",
    )
    design: Literal["discretize", "sampled"] = Field(
        "discretize",
        description="discretize: design in continuous time, then discretize at "
        "control_rate_hz (the paper's route). sampled: design in discrete time for the SEA "
        "ZOH-sampled at control_rate_hz with computation_delay samples of delay (needs "
        "control_rate_hz); choose it for slow loops (1 to 5 kHz), where the discretized "
        "continuous design loses accuracy or stability.",
    )
    encoder_resolution: Positive | list[Positive] | None = Field(
        None,
        description="Resolution of each measurement per count (m per count for a position "
        "encoder, as synthesis.sensor_noise: one value or one per signal of weights.sense). "
        "Given: the design takes the quantization's standard deviation q/sqrt(12) as the "
        "sensor noise unless synthesis.sensor_noise is given, and with control_rate_hz the "
        "report shows the motor-force noise it causes (RMS and the force step per count).",
    )
    computation_delay: Annotated[int, Field(ge=0, le=10)] = Field(
        1,
        description="Samples between reading the sensors and applying the force computed "
        "from them (design: sampled). 1: the force computed from sample k is applied at "
        "k + 1 (computation takes most of a period); 0: applied within the sample.",
    )
    anti_windup: bool = Field(
        False,
        description="Realize the controller in observer form driven by the applied (clipped) "
        "force, and show the clipped force step with it. Turn it on when the report's "
        "saturation section shows the force clipping on the step you care about: the "
        "controller's state then stops winding up while the motor is at its limit. With "
        "c_header, seahinf_step takes the applied force as an argument.",
    )

    @model_validator(mode="after")
    def _check_combination(self) -> Implementation:
        if self.reduce_to is not None and self.reduction_tolerance is not None:
            raise ValueError("give either reduce_to or reduction_tolerance, not both")
        if self.design == "sampled" and self.control_rate_hz is None:
            raise ValueError("design: sampled needs control_rate_hz: the rate it designs at")
        if self.anti_windup and self.c_header and self.discretization == "zoh":
            raise ValueError("anti_windup with c_header needs discretization: tustin")
        if self.c_header and self.control_rate_hz is None:
            raise ValueError(
                "c_header needs control_rate_hz: the header holds a discrete controller"
            )
        return self

    def resolutions(self, n_sensors: int) -> np.ndarray | None:
        """Return the encoder resolution per sensor (None when not given)."""
        q = self.encoder_resolution
        if q is None:
            return None
        if isinstance(q, list):
            if len(q) != n_sensors:
                raise FieldError(
                    ("implementation", "encoder_resolution"),
                    f"has {len(q)} values for {n_sensors} sensors; give one value, or one "
                    "per signal of weights.sense",
                )
            return np.array(q)
        return np.full(n_sensors, q)

    @property
    def reduces(self) -> bool:
        """True when an order reduction is asked for."""
        return self.reduce_to is not None or self.reduction_tolerance is not None


Range = Annotated[list[NonNegative], Field(min_length=2, max_length=2)]


class EnvironmentRange(StrictModel):
    """The passive environments a design must be stable against: ``m s^2 + b s + k`` at the link.

    Each parameter is a ``[low, high]`` range in the actuator's units (kg, N s/m, N/m; for
    a rotary SEA kg m^2, N m s/rad, N m/rad). The defaults span light to heavy contact, up
    to a 1e6 N/m wall; widen ``stiffness`` for metal-on-metal contact, narrow ``mass`` when
    the actuator only ever touches light objects. Stiffness is checked exactly on every
    sampled (mass, damping) pair; more points resolve the sampled axes at a linear cost
    in analysis time. At the loop rate the stiffness is sampled too, unless
    ``certify_stiffness`` proves the stiffnesses between the samples.
    """

    mass: Range = Field([0.0, 20.0], description="Environment mass range [low, high].")
    damping: Range = Field([0.0, 100.0], description="Environment damping range [low, high].")
    stiffness: Range = Field(
        [0.0, 1e6], description="Environment stiffness range [low, high] (a wall up to high)."
    )
    mass_points: int = Field(21, ge=2, le=200, description="Masses sampled, ends included.")
    damping_points: int = Field(5, ge=2, le=50, description="Dampings sampled, ends included.")
    certify_stiffness: bool = Field(
        False,
        description="At the loop rate, prove every stiffness between the sampled ones stable "
        "(a Lyapunov function per stiffness interval) instead of sampling them: seconds more "
        "CPU per controller that runs; set it for a controller that goes on hardware.",
    )

    @model_validator(mode="after")
    def _check_ranges(self) -> EnvironmentRange:
        for name in ("mass", "damping", "stiffness"):
            low, high = getattr(self, name)
            if low > high:
                raise FieldError((name,), f"the range [{low:g}, {high:g}] is empty (low > high)")
        return self


UNCERTAIN_PARAMETERS = {
    "linear": ("spring_stiffness", "link_mass", "motor_mass", "link_damping", "motor_damping",
               "spring_damping"),
    "rotary": ("spring_stiffness", "link_inertia", "motor_inertia", "gear_ratio",
               "link_damping", "motor_damping", "spring_damping"),
}  # fmt: skip
"""Actuator parameters that may carry a tolerance in ``uncertainty``, by actuator kind."""


Tolerance = Annotated[float, Field(ge=0, lt=1)]


class Uncertainty(StrictModel):
    """Relative tolerances of the actuator's parameters, for a robustness check.

    The fixed controller is evaluated on every corner of the box ``nominal * (1 +- tol)``
    and on ``samples`` uniform draws inside it (seeded, so reports are reproducible).
    A tolerance on a parameter whose nominal value is 0 (Table I's link damping) changes
    nothing: tolerances are relative.
    """

    spring_stiffness: Tolerance = Field(0.0, description="Relative tolerance of k, 1.")
    link_mass: Tolerance = Field(0.0, description="Relative tolerance of m_L (linear), 1.")
    motor_mass: Tolerance = Field(0.0, description="Relative tolerance of m_m (linear), 1.")
    link_inertia: Tolerance = Field(0.0, description="Relative tolerance of J_L (rotary), 1.")
    motor_inertia: Tolerance = Field(0.0, description="Relative tolerance of J_m (rotary), 1.")
    gear_ratio: Tolerance = Field(0.0, description="Relative tolerance of N (rotary), 1.")
    link_damping: Tolerance = Field(0.0, description="Relative tolerance of b_L, 1.")
    motor_damping: Tolerance = Field(0.0, description="Relative tolerance of b_m, 1.")
    spring_damping: Tolerance = Field(0.0, description="Relative tolerance of b_s, 1.")
    samples: int = Field(
        50, ge=0, le=10_000, description="Random actuators drawn besides the box's corners."
    )
    seed: int = Field(0, ge=0, description="Seed of the random draws.")

    def tolerances(self) -> dict[str, float]:
        """Return the nonzero tolerances by parameter name."""
        names = dict.fromkeys(n for kind in UNCERTAIN_PARAMETERS.values() for n in kind)
        values = {name: getattr(self, name) for name in names}
        return {name: value for name, value in values.items() if value > 0}
