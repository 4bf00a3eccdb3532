"""Plain-data pieces shared by every report (JSON) and one formatting rule per kind of number.

JSON keys name quantities, never units; each document that holds physical values carries a
``units`` map (from :mod:`sea_hinf.quantities`), so keys are the same for every actuator
kind. The text formatters are the only place a report decides how a percentage, a rate, a
frequency or a physical value is printed.
"""

from __future__ import annotations

import math

import numpy as np

from sea_hinf.quantities import FREQUENCY, RATE, TIME, Quantity, Units
from sea_hinf.simulate import StepMetrics

NEGLIGIBLE = 1e-6
"""A share below this (1e-4 %) is numerical noise and shown as 0."""


def metrics_document(metrics: StepMetrics, units: Units) -> dict:
    """Return the step metrics as plain data, with their units."""
    return {
        "desired_deflection": metrics.desired_deflection,
        "steady_state_error": metrics.steady_state_error,
        "max_tracking_error": metrics.max_tracking_error,
        "overshoot": metrics.overshoot,
        "settling_time": metrics.settling_time,
        "peak_force": metrics.peak_force,
        "peak_force_share_of_max": metrics.force_ratio,
        "matched": metrics.matched,
        "error_after_run": metrics.error_after_run,
        "slowest_time_constant": metrics.slowest_time_constant,
        "units": {
            "desired_deflection": units.signal(metrics.matched).unit,
            "settling_time": TIME,
            "slowest_time_constant": TIME,
            "peak_force": units.force.unit,
        },
    }


MARKDOWN_SPECIALS = "\\`*[]|#!-_()<>"
"""Characters that mean something to the reports' markdown, escaped in user text."""


def as_text(text: str) -> str:
    """Return user text (a spec's description) as one markdown line that renders as itself.

    Line breaks become spaces and every character of :data:`MARKDOWN_SPECIALS` is escaped
    with a backslash, so that a description can open no heading, table, list, code fence or
    link of its own in ``report.md`` and ``report.html`` (a forged "## Verification" table
    and an unclosed fence did).
    """
    line = " ".join(text.split())
    return "".join(f"\\{c}" if c in MARKDOWN_SPECIALS else c for c in line)


def poles_document(poles: np.ndarray) -> list[list[float]]:
    """Return poles as ``[real, imag]`` pairs (JSON has no complex numbers)."""
    return [[float(p.real), float(p.imag)] for p in poles]


def percent(share: float | None, digits: int = 3) -> str:
    """Return a share as a percentage (``0.0650`` -> ``6.5 %``); noise below 1e-4 % is 0."""
    if share is None:
        return "-"
    return "0 %" if abs(share) < NEGLIGIBLE else f"{number(share * 100, digits)} %"


def rate(hz: float) -> str:
    """Return a loop rate to 3 digits, in kHz from 1 kHz up (``44.4 kHz``, ``950 Hz``)."""
    return f"{number(hz / 1e3, 3)} k{RATE}" if hz >= 1e3 else f"{number(hz, 3)} {RATE}"


def spectral_radius(value: float) -> str:
    """A spectral radius with the digits that tell it from 1 (``0.9999995``, not ``1``)."""
    gap = abs(1.0 - value)
    digits = 5 if gap == 0 or gap >= 1e-3 or not math.isfinite(gap) else min(
        12, 3 + math.ceil(-math.log10(gap)))  # fmt: skip
    return f"{value:.{digits}g}"


def frequency(rad_s: float) -> str:
    """Return an angular frequency to 4 digits, without an exponent below 1e6 rad/s."""
    return f"{number(rad_s)} {FREQUENCY}"


def number(amount: float, digits: int = 4) -> str:
    """Return a number to ``digits`` significant digits, plain below 1e6 (``10470``)."""
    return f"{float(f'{amount:.{digits}g}'):g}" if abs(amount) < 1e6 else f"{amount:.3g}"


def duration(seconds: float | None, unsettled: str = "not settled within the run") -> str:
    """Return a time in ms to 4 digits (``None`` -> ``unsettled``)."""
    return unsettled if seconds is None else f"{number(seconds * 1e3)} ms"


def value(amount: float, quantity: Quantity, digits: int = 4) -> str:
    """Return a physical value in its display unit, as :func:`number` (``9.83 N``, ``1.82 mm``)."""
    return f"{number(amount * quantity.scale, digits)} {quantity.display_unit}"


def gain(amount: float) -> str:
    """Return a dimensionless gain (gamma, a norm) to 6 digits, the search's resolution."""
    return number(amount, 6)
