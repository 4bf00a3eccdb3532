"""The building blocks of every spec section: the base model, bounded number types, signals.

Every quantity is in SI units (a rotary actuator's in rad, N m, N m/rad: see
:mod:`sea_hinf.quantities`). Signal conventions (the paper's Section III-A): the SEA state
is ``x = [theta, theta_dot, q, q_dot]`` = motor position and velocity, link position and
velocity; ``W_out`` and ``W_sense`` pick among these (plus the spring deflection
``theta - q``), by name or as the paper's 0/1 vectors.
"""

from __future__ import annotations

import difflib
from typing import Annotated, Literal, get_args, get_origin

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    WithJsonSchema,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticKnownError

STATE_NAMES = ("motor_position", "motor_velocity", "link_position", "link_velocity")
"""The SEA states in the paper's order; index i is column i of W_out and W_sense."""


SIGNAL_ROWS: dict[str, tuple[float, float, float, float]] = {
    "motor_position": (1.0, 0.0, 0.0, 0.0),
    "motor_velocity": (0.0, 1.0, 0.0, 0.0),
    "link_position": (0.0, 0.0, 1.0, 0.0),
    "link_velocity": (0.0, 0.0, 0.0, 1.0),
    "spring_deflection": (1.0, 0.0, -1.0, 0.0),
}
"""Signals a sensor or the matched output can be, as rows over the SEA state."""


SIGNAL_UNITS = {
    "motor_position": "m",
    "motor_velocity": "m/s",
    "link_position": "m",
    "link_velocity": "m/s",
    "spring_deflection": "m",
}


MAX_MAGNITUDE = 1e9
"""Largest accepted magnitude of a physical parameter; beyond it the numerics are meaningless."""


MIN_MAGNITUDE = 1e-12
"""Smallest accepted positive physical parameter, SI units.

A picogram, a piconewton per metre, a picometre of sensor noise: far below any actuator
(Table I's smallest parameter is 0.2 kg), so a smaller value is a unit slip. It also keeps
the plant's matrices finite: ratios such as k/m stay below 1e21, and the target's poles
stay clear of s = 0 by more than rounding.
"""


MIN_RATE_HZ = 10.0
"""Slowest accepted loop rate, Hz: an actuator's spring-mass mode lies at tens of hertz
(Table I: 26 Hz), so a slower loop cannot control it and a smaller value is a unit slip
(Hz for kHz). At 1e-300 Hz the discretization's matrix exponentials overflowed."""
MAX_RATE_HZ = 1e7
"""Fastest accepted control rate, Hz (also the ceiling of the searches for a rate)."""
MAX_PHASE_MARGIN = 180.0
"""Largest phase margin a loop can have, degrees (the phase at a crossover is 0): a larger
requirement could never be met, so it is a slip (400 for 40), refused before designing."""


SignalName = Literal[
    "motor_position", "motor_velocity", "link_position", "link_velocity", "spring_deflection"
]


Positive = Annotated[float, Field(ge=MIN_MAGNITUDE, le=MAX_MAGNITUDE)]


NonNegative = Annotated[float, Field(ge=0, le=MAX_MAGNITUDE)]


Coefficient = Annotated[float, Field(ge=-MAX_MAGNITUDE, le=MAX_MAGNITUDE)]


POSITIVE_SCHEMA = {"type": "number", "minimum": MIN_MAGNITUDE, "maximum": MAX_MAGNITUDE}


def _zero_or_positive(value: float) -> float:
    if 0 < value < MIN_MAGNITUDE:
        raise PydanticKnownError("greater_than_equal", {"ge": MIN_MAGNITUDE})
    return value


ZeroOrPositive = Annotated[
    float,
    Field(ge=0, le=MAX_MAGNITUDE),
    AfterValidator(_zero_or_positive),
    WithJsonSchema({"anyOf": [{"const": 0}, POSITIVE_SCHEMA]}),
]
"""0 exactly, or a :data:`Positive` value: a quantity whose absence has a meaning of its own."""


ADMITTANCE_OUTPUT = "link_velocity"
"""The signal a zero-stiffness target is matched on (the admittance's output)."""


DEFAULT_DRIFT_RATE = 1e-3
"""Default ``target.drift_rate``, 1/s (see :class:`Target`)."""


class FieldError(ValueError):
    """A rule across fields broken at one field: ``loc`` is its path from the validated model.

    Lets the loader report the error at that field's line instead of the model's.
    """

    def __init__(self, loc: tuple[str, ...], message: str) -> None:
        super().__init__(message)
        self.loc = loc


class StrictModel(BaseModel):
    """Base of all spec sections: unknown keys and non-finite numbers are rejected."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)

    @field_validator("*", mode="before")
    @classmethod
    def _reject_booleans(cls, value: object, info: ValidationInfo) -> object:
        # YAML 1.1 reads yes/no/on/off as booleans, which pydantic would take as 1 and 0.
        field = cls.model_fields.get(info.field_name or "")
        if field is not None and _contains_bool(value) and not _allows_bool(field.annotation):
            raise ValueError(
                f"expected a number, got {value!r} (YAML reads yes/no/on/off/true/false "
                "as booleans)"
            )
        # One rule for quoted scalars: a quoted value is a string, so a number or a boolean
        # field refuses it ("1" and "yes" were taken as 1 and True, "true" was refused).
        text = _first_string(value)
        if field is not None and text is not None and not _allows_str(field.annotation):
            what = "true or false" if _allows_bool(field.annotation) else "a number"
            quoted = _as_float(text) is not None or text.lower() in YAML_BOOLEANS
            note = " (a quoted value is text: write it without quotes)" if quoted else ""
            raise ValueError(f"expected {what}, got {text!r}{note}")
        return value


class TransferFunction(StrictModel):
    """A SISO transfer function num(s)/den(s), coefficients in descending powers of s.

    Must be proper (deg num <= deg den) and stable (all poles in the open left half-plane),
    because it enters the generalized plant as a stable, realizable block.
    """

    numerator: list[Coefficient] = Field(min_length=1, description="Descending powers of s.")
    denominator: list[Coefficient] = Field(min_length=1, description="Descending powers of s.")

    @model_validator(mode="after")
    def _check_proper_stable(self) -> TransferFunction:
        num = _strip(self.numerator)
        den = _strip(self.denominator)
        if not den:
            raise ValueError("denominator must not be all zeros")
        if not num:
            raise ValueError("numerator must not be all zeros")
        if len(num) > len(den):
            raise ValueError(
                f"transfer function is improper (numerator degree {len(num) - 1} > "
                f"denominator degree {len(den) - 1}); it cannot be realized"
            )
        from sea_hinf.lti import tf_to_lti  # here: scipy's import, which `schema` need not pay

        block = tf_to_lti(np.array(num), np.array(den))  # as the plant will hold it
        if not block.is_stable():  # the verdict every loop gets: on the axis is not stable
            raise ValueError(f"transfer function is not stable ({_unstable_poles(block.poles())}); "
                             "all poles must have negative real part")  # fmt: skip
        return self

    def coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """Return (num, den) with leading zeros removed, as float arrays."""
        return np.array(_strip(self.numerator)), np.array(_strip(self.denominator))

    def dc_gain(self) -> float:
        """Return the transfer function's value at s = 0."""
        num, den = self.coefficients()
        return float(num[-1] / den[-1])


def is_number(value: object) -> bool:
    """True for an int or a float, but not a bool (YAML's yes/no)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def _contains_bool(value: object) -> bool:
    if isinstance(value, list):
        return any(_contains_bool(v) for v in value)
    return isinstance(value, bool)


def _allows_bool(annotation: object) -> bool:
    return annotation is bool or any(_allows_bool(a) for a in get_args(annotation))


YAML_BOOLEANS = ("yes", "no", "on", "off", "true", "false", "y", "n")
"""Words YAML 1.1 reads as booleans when they are not quoted."""


def _as_float(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def _first_string(value: object) -> str | None:
    if isinstance(value, list):
        return next((s for s in map(_first_string, value) if s is not None), None)
    return value if isinstance(value, str) else None


def _allows_str(annotation: object) -> bool:
    """True when a field takes text: ``str``, a literal string, or a union with one."""
    if annotation is str or (get_origin(annotation) is Literal and any(
        isinstance(a, str) for a in get_args(annotation)
    )):  # fmt: skip
        return True
    return any(_allows_str(a) for a in get_args(annotation) if not isinstance(a, str))


def check_signal_name(name: str) -> None:
    """Raise ValueError (with a "did you mean") unless ``name`` is a known signal."""
    if name not in SIGNAL_ROWS:
        close = difflib.get_close_matches(name, list(SIGNAL_ROWS), n=1)
        hint = (
            f"did you mean '{close[0]}'?" if close else "expected one of " + ", ".join(SIGNAL_ROWS)
        )
        raise ValueError(f"unknown signal '{name}'; {hint}")


def check_row(row: list, what: str) -> None:
    """Raise ValueError unless ``row`` is 4 numbers over the SEA state."""
    if len(row) != 4 or not all(is_number(v) for v in row):
        raise ValueError(f"{what} must be 4 numbers over [theta, theta_dot, q, q_dot], got {row!r}")


def _strip(coefficients: list[float]) -> list[float]:
    values = [float(c) for c in coefficients]
    while values and values[0] == 0.0:
        values.pop(0)
    return values


def row_name(row: list[float], index: int) -> str:
    """Return the signal a measurement row selects, or ``sensor_<index>``."""
    for name, signal in SIGNAL_ROWS.items():
        if tuple(row) == signal:
            return name
    return f"sensor_{index}"


def _unstable_poles(poles: np.ndarray) -> str:
    """Name the poles that make a transfer function unstable: the rightmost one if it is
    clearly right of the axis, else those on it (to rounding, whichever side it put them)
    by their frequency."""
    near = ON_AXIS * np.maximum(1.0, np.abs(poles))
    axis = poles[np.abs(poles.real) <= near]
    if np.any(poles.real > near) or not axis.size:
        rightmost = poles[poles.real == poles.real.max()]
        return f"pole at {_fmt_complex(rightmost[np.argmax(rightmost.imag)])}"
    frequencies = sorted({float(f"{abs(p.imag):.6g}") for p in axis})
    named = ", ".join(f"+-{f:g}j" if f else "0" for f in frequencies)
    return f"pole{'s' if len(axis) > 1 else ''} on the imaginary axis at {named}"


ON_AXIS = 1e-4
"""Poles this close to the axis (relative to their magnitude) are named as on it: rounding
puts exact imaginary poles 1e-16 on either side (a double pair 1e-8, a triple one 2e-6),
and a message should not depend on which. Only the message reads it, never the verdict."""


def _fmt_complex(z: complex) -> str:
    if abs(z.imag) < 1e-12 * max(1.0, abs(z.real)):
        return f"{z.real:g}"
    return f"{z.real:g}{'+' if z.imag >= 0 else '-'}{abs(z.imag):g}j"
