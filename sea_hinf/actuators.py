"""The actuator of a spec: a linear SEA (the paper's Fig. 1 and Table I) or a rotary one."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

from pydantic import (
    Discriminator,
    Field,
    Tag,
)

from sea_hinf.spec_fields import NonNegative, Positive, StrictModel


@dataclass(frozen=True)
class SeaParameters:
    """The SEA of Fig. 1 in the coordinates the model uses, whatever the actuator's kind.

    For a linear actuator these are its own parameters (SI: N/m, kg, N s/m, N). For a rotary
    one every quantity is referred to the output side of the gear: positions are angles
    (rad), ``motor_mass`` and ``link_mass`` are inertias (kg m^2; the motor's reflected
    through the gear, times the ratio squared), dampings are rotational (N m s/rad, the
    motor's also times the ratio squared), the spring is N m/rad and ``max_force`` is the
    largest output torque (N m). The equations of motion are then the same.
    """

    spring_stiffness: float
    motor_mass: float
    link_mass: float
    motor_damping: float
    link_damping: float
    spring_damping: float
    max_force: float


COUNTERPARTS = {
    "link_mass": "link_inertia", "motor_mass": "motor_inertia", "max_force": "max_torque",
    "link_inertia": "link_mass", "motor_inertia": "motor_mass", "max_torque": "max_force",
}  # fmt: skip
"""A field of one actuator kind and the field of the other kind that plays its part."""


class LinearActuator(StrictModel):
    """A linear series elastic actuator: the paper's Fig. 1 and Table I (SI units)."""

    kind: Literal["linear"] = Field("linear", description="A linear actuator (the default).")
    spring_stiffness: Positive = Field(description="Series spring rate k, N/m.")
    link_damping: NonNegative = Field(description="Output viscous damping b_L, N/(m/s).")
    motor_damping: NonNegative = Field(description="Motor viscous damping b_m, N/(m/s).")
    link_mass: Positive = Field(description="Output mass m_L, kg.")
    motor_mass: Positive = Field(description="Motor (reflected) mass m_m, kg.")
    max_force: Positive = Field(description="Maximum actuator force, N; sets the default W_u.")
    spring_damping: NonNegative = Field(
        0.0,
        description="Viscous damper parallel to the spring b_s, N/(m/s) (a series damped "
        "elastic actuator); default 0, the paper's pure spring. A physical damper lets "
        "the actuator render stiff targets with less control effort.",
    )

    def parameters(self) -> SeaParameters:
        """Return the model's parameters (the actuator's own, SI)."""
        return SeaParameters(
            self.spring_stiffness,
            self.motor_mass,
            self.link_mass,
            self.motor_damping,
            self.link_damping,
            self.spring_damping,
            self.max_force,
        )


class RotaryActuator(StrictModel):
    """A rotary SEA: motor, gear of ratio N, torsion spring, output link (SI units).

    The model refers the motor side through the gear to the output: its inertia and damping
    count N^2 times, the measured "motor position" is the motor angle divided by N, and the
    controller's output u is the torque the gear applies to the spring (N times the motor
    shaft torque). Then the equations of the linear SEA hold with rotary units.
    """

    kind: Literal["rotary"] = Field(description="A rotary actuator.")
    spring_stiffness: Positive = Field(description="Torsion spring rate k, N m/rad.")
    link_inertia: Positive = Field(description="Output link inertia J_L, kg m^2.")
    motor_inertia: Positive = Field(
        description="Motor rotor inertia J_m at the motor shaft, kg m^2 (reflected: J_m N^2)."
    )
    gear_ratio: Positive = Field(description="Motor turns per output turn N, 1.")
    motor_damping: NonNegative = Field(
        description="Motor viscous damping at the motor shaft, N m s/rad (reflected: times N^2)."
    )
    link_damping: NonNegative = Field(description="Output viscous damping, N m s/rad.")
    max_torque: Positive = Field(
        description="Largest torque at the output (N times the motor's peak torque), N m; "
        "sets the default W_u."
    )
    spring_damping: NonNegative = Field(
        0.0, description="Viscous damper parallel to the spring, N m s/rad; default 0."
    )

    def parameters(self) -> SeaParameters:
        """Return the model's parameters, referred to the output side of the gear."""
        ratio2 = self.gear_ratio**2
        return SeaParameters(
            self.spring_stiffness,
            self.motor_inertia * ratio2,
            self.link_inertia,
            self.motor_damping * ratio2,
            self.link_damping,
            self.spring_damping,
            self.max_torque,
        )


ACTUATOR_KINDS = ("linear", "rotary")


def _actuator_kind(value: object) -> str:
    kind = value.get("kind", "linear") if isinstance(value, dict) else getattr(value, "kind", None)
    # Tags that are not identifiers, so that error paths read actuator.<field> (loading.py).
    return f"{kind} actuator" if kind in ACTUATOR_KINDS else str(kind)


Actuator = Annotated[
    Annotated[LinearActuator, Tag("linear actuator")]
    | Annotated[RotaryActuator, Tag("rotary actuator")],
    Discriminator(
        _actuator_kind,
        custom_error_type="actuator_kind",
        custom_error_message="actuator.kind must be 'linear' (the default) or 'rotary'",
    ),
]
"""Either kind of actuator, chosen by ``kind`` (default ``linear``)."""
