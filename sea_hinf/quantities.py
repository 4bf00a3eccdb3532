"""Units and labels of every physical quantity, by actuator kind: the one table outputs read.

The model is the same for a linear and a rotary SEA (a rotary one is referred to the output
side of its gear, see :class:`sea_hinf.spec.RotaryActuator`); only the units differ. Every
report, plot, file and message takes its units and words from here, so that a new kind of
actuator is a new row of :data:`TABLE`, not an edit of every output. JSON keys name the
quantity (``peak_force``) and never the unit; files carry the units in a ``units`` map.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, fields

FREQUENCY = "rad/s"
RATE = "Hz"
TIME = "s"


@dataclass(frozen=True)
class Quantity:
    """One physical quantity: its SI unit and how people see it.

    Attributes
    ----------
    unit
        Unit of the stored value (SI: files, JSON, controller matrices).
    display_unit, scale
        Unit shown in plots and tables, and the factor to it (``display = scale * value``).
    """

    unit: str
    display_unit: str = ""
    scale: float = 1.0

    def __post_init__(self) -> None:
        if not self.display_unit:
            object.__setattr__(self, "display_unit", self.unit)

    def show(self, value: float, digits: int = 4) -> str:
        """Return the value in display units, e.g. ``1.234 mm``."""
        return f"{value * self.scale:.{digits}g} {self.display_unit}"


@dataclass(frozen=True)
class Units:
    """The quantities of one actuator kind, and the words reports use for them.

    ``force`` is the actuator's effort (a force for a linear SEA, a torque at the output for
    a rotary one), ``position`` a displacement or an angle, ``mass`` a mass or an inertia.
    """

    kind: str
    position: Quantity
    velocity: Quantity
    force: Quantity
    stiffness: Quantity
    damping: Quantity
    mass: Quantity
    admittance: Quantity
    compliance: Quantity
    force_word: str
    position_word: str
    mass_word: str = "mass"

    def environment(self, mass: float, damping: float, stiffness: float) -> str:
        """``m = 0 kg, b = 0 N s/m, k = 8.505e+05 N/m``: an environment, in its units."""
        return (f"m = {mass:g} {self.mass.unit}, b = {damping:g} {self.damping.unit}, "
                f"k = {stiffness:.4g} {self.stiffness.unit}")  # fmt: skip

    def words(self, text: str) -> str:
        """Return ``text`` (written for a linear SEA) in this kind's words.

        Reports and plot captions are written once, in a linear SEA's words; a rotary one's
        say torque, inertia and ``max_torque`` instead (:data:`ROTARY_WORDS`). Whole words
        only: a requirement's key (``max_force_noise_rms``) is the same for both kinds.
        """
        if self.kind != "rotary":
            return text
        for linear, rotary in ROTARY_WORDS:
            text = re.sub(rf"\b{re.escape(linear)}\b", rotary, text)
        return text

    def signal(self, name: str) -> Quantity:
        """Return the quantity of a sensed signal (``motor_velocity`` -> velocity)."""
        return self.velocity if name.endswith("velocity") else self.position

    def as_map(self) -> dict[str, str]:
        """Return quantity name -> SI unit, the ``units`` map of JSON files."""
        quantities = {f.name: getattr(self, f.name) for f in fields(self)}
        units = {k: q.unit for k, q in quantities.items() if isinstance(q, Quantity)}
        return {**units, "frequency": FREQUENCY, "rate": RATE, "time": TIME}


TABLE = {
    "linear": Units(
        kind="linear",
        position=Quantity("m", "mm", 1e3),
        velocity=Quantity("m/s"),
        force=Quantity("N"),
        stiffness=Quantity("N/m"),
        damping=Quantity("N s/m"),
        mass=Quantity("kg"),
        admittance=Quantity("(m/s)/N"),
        compliance=Quantity("m/N"),
        force_word="force",
        position_word="position",
    ),
    "rotary": Units(
        kind="rotary",
        position=Quantity("rad", "mrad", 1e3),
        velocity=Quantity("rad/s"),
        force=Quantity("N m"),
        stiffness=Quantity("N m/rad"),
        damping=Quantity("N m s/rad"),
        mass=Quantity("kg m^2"),
        admittance=Quantity("(rad/s)/(N m)"),
        compliance=Quantity("rad/(N m)"),
        force_word="torque",
        position_word="angle",
        mass_word="inertia",
    ),
}
"""The quantities of each actuator kind."""
ROTARY_WORDS = (
    ("Motor force", "Motor torque"), ("motor force", "motor torque"),
    ("peak force", "peak torque"), ("max_force", "max_torque"),
    ("force history", "torque history"), ("worst force", "worst torque"),
    ("force noise", "torque noise"),
    ("environment mass", "environment inertia"),
    ("Environment class: mass", "Environment class: inertia"),
)  # fmt: skip
"""A linear SEA's words and a rotary one's, in the order :meth:`Units.words` replaces them."""


def units_for(kind: str) -> Units:
    """Return the units of an actuator kind (``linear`` or ``rotary``)."""
    return TABLE[kind]


def loop_rate(hz: float) -> str:
    """A loop rate in messages, in kHz from 1 kHz up (``50 kHz``, ``800 Hz``), as reports say it."""
    return f"{hz / 1e3:.4g} kHz" if hz >= 1e3 else f"{hz:.4g} Hz"
