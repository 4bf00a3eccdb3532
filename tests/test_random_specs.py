"""Seeded random specs end to end (design, then every file ``synth`` writes): the outcome is
a written design or a typed error, never an internal one; no warning reaches the terminal;
no file holds NaN or infinity.

About 700 random specs run by hand on 2026-12-25 (design, synth's files, compare, the
sweeps, the schedule, passive designs) found eight defects the hand-written tests had not:
two internal errors (the positions-only certificate, a reduction below the unstable poles),
a delay margin Newton's method could not solve, numpy's overflow warnings from the steps of
diverging loops (continuous, sampled, clipped), NaN and Infinity in report.json (not JSON),
and empty compare plots. This family then found a delay-margin scan that took minutes at
20 kHz, encoder noise computed as NaN through a pole at the circle's edge, and the step of
a stable, ill-conditioned loop that overflowed (scaling and squaring's transition had
radius 18.5). Every closed loop a design calls stable is also held against the exact test
of its stored matrix, which needs no eigenvalue solver (:mod:`sea_hinf.hurwitz`, and
:func:`tests.conftest.is_exactly_schur` for a sampled design's loop). The family in
``make test`` is small; ``make oracle`` runs a larger one.
"""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from sea_hinf.errors import SeahinfError
from sea_hinf.hurwitz import is_exactly_hurwitz
from sea_hinf.loading import spec_from_data
from sea_hinf.pipeline import design, write_design
from sea_hinf.sampled_plant import SampledLti
from tests.conftest import is_exactly_schur

SENSES = (
    ["motor_position", "link_position"],
    ["motor_position"],
    ["link_position"],
    ["motor_position", "spring_deflection"],
    ["motor_position", "link_position", "motor_velocity", "link_velocity"],
    ["link_position", "link_velocity"],
    ["motor_position", "motor_velocity"],
)
NOT_A_NUMBER = re.compile(r"(?<![-\w])(nan|inf|NaN|Infinity)(?![-\w])")
"""``nan``, ``inf`` (not ``H-inf``), and JSON's non-standard ``NaN`` and ``Infinity``."""


def random_spec(rng: np.random.Generator, name: str) -> dict:
    """A valid spec of random parameters: linear or rotary, any target (a damper, one
    stiffer than the spring), any sensors, and any of the implementation options."""

    def log_uniform(low: float, high: float) -> float:
        return float(np.exp(rng.uniform(np.log(low), np.log(high))))

    if rng.random() < 0.25:
        actuator = {
            "kind": "rotary",
            "spring_stiffness": log_uniform(50, 2000),
            "link_inertia": log_uniform(0.002, 0.2),
            "motor_inertia": log_uniform(1e-6, 1e-4),
            "gear_ratio": log_uniform(10, 200),
            "motor_damping": log_uniform(1e-6, 1e-3),
            "link_damping": log_uniform(1e-4, 0.1),
            "max_torque": log_uniform(5, 200),
        }
        mass = actuator["link_inertia"]
    else:
        actuator = {
            "spring_stiffness": log_uniform(500, 2e4),
            "link_damping": float(rng.choice([0.0, log_uniform(0.1, 10)])),
            "motor_damping": log_uniform(0.5, 50),
            "link_mass": log_uniform(0.05, 2),
            "motor_mass": log_uniform(0.1, 3),
            "max_force": log_uniform(5, 200),
        }
        if rng.random() < 0.3:
            actuator["spring_damping"] = log_uniform(0.1, 50)
        mass = actuator["link_mass"]
    stiffness = actuator["spring_stiffness"] * float(rng.choice([0.0, rng.uniform(0.02, 1.3)]))
    data = {
        "name": name,
        "actuator": actuator,
        "target": {"mass": mass * rng.uniform(0.5, 2), "damping": log_uniform(0.5, 200),
                   "stiffness": stiffness},
        "weights": {"sense": SENSES[rng.integers(len(SENSES))]},
    }  # fmt: skip
    implementation: dict = {}
    if rng.random() < 0.6:
        implementation = {
            "control_rate_hz": float(rng.choice([500, 1000, 2000, 5000, 10000, 20000])),
            "computation_delay": int(rng.integers(0, 3)),
            "design": str(rng.choice(["sampled", "discretize"])),
            "discretization": str(rng.choice(["tustin", "zoh"])),
        }
        if rng.random() < 0.4:
            implementation["encoder_resolution"] = log_uniform(1e-7, 1e-4)
        if rng.random() < 0.3:
            implementation["c_header"] = True
    if rng.random() < 0.3:
        implementation["reduce_to"] = int(rng.integers(1, 8))
    if implementation:
        data["implementation"] = implementation
    if rng.random() < 0.3:
        data["uncertainty"] = {"spring_stiffness": float(rng.uniform(0, 0.2)), "samples": 6}
    requirements: dict = {}
    if rng.random() < 0.3:
        requirements["coupled_stable"] = True
    if rng.random() < 0.3:
        requirements |= {"min_gain_margin": 3.0, "min_phase_margin": 20.0}
    if requirements:
        data["requirements"] = requirements
    return data


def check_random_specs(seed: int, count: int, out: Path) -> list[str]:
    """Design and write ``count`` random specs into ``out``; return each outcome (``written``
    or the typed error's class), failing on an untyped error, a warning or a non-number in
    a file."""
    rng = np.random.default_rng(seed)
    outcomes = []
    for i in range(count):
        data = random_spec(rng, f"random-{seed}-{i}")
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # numpy's or matplotlib's warnings fail the case
            try:
                result = design(spec_from_data(data))
            except SeahinfError as error:
                outcomes.append(type(error).__name__)
                continue
            loop = result.synthesis.closed_loop  # "stable", held against the exact tests
            exact = is_exactly_schur if isinstance(loop, SampledLti) else is_exactly_hurwitz
            assert exact(loop.A), data
            folder = write_design(result, out, plots=i % 4 == 0)
        for path in (*folder.glob("*.json"), *folder.glob("*.md"), *folder.glob("*.h")):
            text = path.read_text(encoding="utf-8")
            if path.suffix == ".json":
                json.loads(text, parse_constant=_refuse)  # NaN, Infinity: not JSON
            if path.suffix == ".md":
                text = text.split("## Spec (resolved")[0]  # the spec echoes the user's text
            found = NOT_A_NUMBER.search(text)
            assert found is None, (path.name, found, data)
        outcomes.append("written")
    return outcomes


def _refuse(constant: str) -> None:
    raise AssertionError(f"{constant} in a JSON file")


def test_random_specs_design_or_fail_typed_and_write_only_numbers(tmp_path):
    outcomes = check_random_specs(0, 12, tmp_path)
    assert "written" in outcomes  # the family is not all refusals


@pytest.mark.oracle
def test_a_large_family_of_random_specs(tmp_path):
    outcomes = check_random_specs(100, 120, tmp_path)
    assert outcomes.count("written") >= 60
