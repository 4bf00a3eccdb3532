"""A safe sampled design (``design: sampled`` with ``passive: environment``) is delivered
only when its loop at the rate meets the class; otherwise the design fails (exit 1) with
what it is certified for: the stiffest wall, the slowest rate and the least contact damping
at which the class is met (issue 29). Every figure is checked against loops closed by hand.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from sea_hinf.analysis.class_shortfall import (
    DAMPING_POINTS,
    RATE_BISECTIONS,
    find_least,
    find_slowest_rate,
)
from sea_hinf.at_rate import synthesize_at
from sea_hinf.cli import app
from sea_hinf.outputs.report import VERIFIED_SAMPLED
from tests.conftest import SPECS, paper_spec
from tests.test_rate_coupling import oracle_radius, sampled_design

SAFE_SAMPLED = {
    "synthesis": {"passive": "environment"},
    "implementation": {"control_rate_hz": 1000, "design": "sampled", "computation_delay": 1},
}
MASSES = (0.0, 0.1, 0.5, 1.0, 5.0, 20.0)
STIFFNESSES = (0.0, *np.geomspace(1.0, 1e6, 31))


@pytest.mark.parametrize(
    ("threshold", "expected"),
    [(0.5, 1.0), (1.0, 1.0), (3.0, 4.0), (8.0, 8.0), (16.0, 16.0), (17.0, None)],
)
def test_find_least_returns_the_smallest_passing_grid_value(threshold, expected):
    grid = [1.0, 2.0, 4.0, 8.0, 16.0]
    calls = []

    def meets(x):
        calls.append(x)
        return x >= threshold

    assert find_least(meets, grid) == expected
    assert len(calls) <= math.ceil(math.log2(len(grid))) + 1  # a bisection, not a scan
    assert find_least(meets, []) is None


@pytest.mark.parametrize("threshold", [1100.0, 1500.0, 2000.0, 3000.0, 9000.0, 16000.0])
def test_find_slowest_rate_brackets_the_threshold_within_the_bisections(threshold):
    passed = []

    def meets(hz):
        if hz >= threshold:
            passed.append(hz)
        return hz >= threshold

    found = find_slowest_rate(meets, 1000.0, 16000.0)
    assert found in passed  # the figure is a rate that was tested and met the class
    assert threshold <= found <= threshold * 2.0 ** (1.0 / 2**RATE_BISECTIONS) * (1 + 1e-12)


def test_find_slowest_rate_is_none_when_no_searched_rate_meets():
    tried = []
    assert find_slowest_rate(lambda hz: tried.append(hz) or False, 1000.0, 16000.0) is None
    assert tried == [2000.0, 4000.0, 8000.0, 16000.0]


def synth(
    tmp: str,
    name: str,
    environment: dict | None = None,
    k_des: int = 3000,
    requirements: dict | None = None,
    delay: int = 1,
):
    """``seahinf synth`` on the paper's spec made a safe sampled design."""
    data = yaml.safe_load((SPECS / f"paper-k{k_des}.yaml").read_text())
    for section, fields in SAFE_SAMPLED.items():
        data[section] = {**data.get(section, {}), **fields}
    data["implementation"]["computation_delay"] = delay
    if environment:
        data["environment"] = environment
    if requirements:
        data["requirements"] = requirements
    spec = f"{tmp}/{name}.yaml"
    with open(spec, "w") as f:
        yaml.safe_dump(data, f)
    return CliRunner().invoke(app, ["synth", spec, "--out", f"{tmp}/out-{name}", "--no-plots"])


def test_an_unsafe_sampled_design_fails_with_what_it_is_certified_for(tmp_path):
    """Paper k_des 3000 N/m at 1 kHz, one sample late, the default class: exit 1, nothing
    written, and each figure of the message holds in loops closed by hand: the certified
    wall on every line of the class, no rate up to 16 kHz, and the damping floor (stable
    from it up, a light wall unstable one grid step below it)."""
    result = synth(str(tmp_path), "k3000")
    assert result.exit_code == 1, result.output
    text = " ".join(result.output.split())
    assert "Traceback" not in text and not (tmp_path / "out-k3000" / "paper-k3000").exists()
    assert "the sampled design, at 1 kHz with 1 sample(s) of delay, is unstable against" in text
    assert "no rate up to 16 kHz meets the class" in text
    assert "a sampled design constrained by the class is not built yet" in text
    wall = float(re.search(r"walls up to ([\d.e+-]+) N/m at every mass", text).group(1))
    floor = float(re.search(r"met from ([\d.e+-]+) N s/m of contact damping", text).group(1))
    assert f"narrow environment.damping to [{floor:.3g}, 100]" in text

    d = sampled_design(3000)  # the same controller: passive: environment does not change it
    spec, K, T = d.spec, d.synthesis.controller, d.synthesis.sample_time
    dampings = np.linspace(0.0, 100.0, 5)  # the class's lines (default grid)
    masses = np.concatenate([[0.0], np.geomspace(0.01, 20.0, 20)])
    radii = [oracle_radius(spec, K, T, m, b, 0.999 * wall) for m in masses for b in dampings]
    assert max(radii) < 1.0  # certified: the wall (3 digits) is stable on every line
    assert oracle_radius(spec, K, T, 0.0, 0.0, 1.01 * wall) >= 1.0  # and it is the stiffest
    assert 2e4 < wall < 2e5

    above = [oracle_radius(spec, K, T, m, b, k) for m in MASSES
             for b in (floor, 2 * floor, 100.0) for k in STIFFNESSES]  # fmt: skip
    assert max(above) < 1.0
    step = (100.0 / 1e-2) ** (1.0 / (DAMPING_POINTS - 1))  # the floor's grid
    below = [oracle_radius(spec, K, T, 0.0, floor / step * 1.001, k)
             for k in np.geomspace(1e4, 1e6, 41)]  # fmt: skip
    assert max(below) >= 1.0
    assert 10.0 < floor < 100.0

    fast = sampled_design(3000, 16000.0)  # the design made again at 16 kHz
    c = fast.running.coupling
    assert not c.stable
    worst = c.worst
    assert oracle_radius(fast.spec, fast.synthesis.controller, 1 / 16000, worst.mass,
                         worst.damping, worst.stiffness) >= 1.0  # fmt: skip


def test_a_sampled_design_that_meets_the_class_is_held_to_safe_margins(tmp_path):
    """Paper k_des 300 N/m at 1 kHz against contacts of 1 N s/m or more: stable against the
    whole class (loops closed by hand on the reference masses and stiffnesses agree), and
    the report says it was verified, not constrained; but its margins at the rate miss a
    safe design's default floors, so exit 1 with the figures; waived, it is delivered."""
    damped = {"damping": [1.0, 100.0]}
    result = synth(str(tmp_path), "k300", damped, 300)
    assert result.exit_code == 1, result.output
    text = " ".join(result.output.split())
    assert "requirement missed: min_gain_margin: 2.64" in text and "< limit 6 dB" in text
    assert "requirement missed: min_phase_margin:" in text and "< limit 45 deg" in text
    assert "the floor of a design sold as safe" in text and "min_delay_margin" not in text
    report = (tmp_path / "out-k300" / "paper-k300" / "report.md").read_text()
    assert VERIFIED_SAMPLED in report and "**stable** against all 2625" in report

    waived = synth(str(tmp_path), "k300-waived", damped, 300,
                   {"min_gain_margin": 0, "min_phase_margin": 0})  # fmt: skip
    assert waived.exit_code == 0, waived.output

    d = sampled_design(300)
    spec, K, T = d.spec, d.synthesis.controller, d.synthesis.sample_time
    radii = [oracle_radius(spec, K, T, m, b, k) for m in MASSES for b in (1.0, 10.0, 100.0)
             for k in STIFFNESSES]  # fmt: skip
    assert max(radii) < 1.0
    assert oracle_radius(spec, K, T, 0.0, 0.0, 3.0e5) >= 1.0  # undamped: why the class is narrowed


def test_the_rate_the_message_names_meets_the_class(tmp_path):
    """Paper k_des 300 N/m with two samples of delay against contacts of 1 N s/m or more
    fails at 1 kHz; the message names a faster rate (bisected between two doublings), and
    the design made there is stable against the class in loops closed by hand with the
    same delay, where the one at 1 kHz is not."""
    damped, waived = {"damping": [1.0, 100.0]}, {"min_gain_margin": 0, "min_phase_margin": 0}
    spec = paper_spec(300)
    result = synth(str(tmp_path), "k300-late", damped, 300, waived, delay=2)
    assert result.exit_code == 1, result.output
    text = " ".join(result.output.split())
    rate = 1e3 * float(re.search(r"the class is met at ([\d.]+) kHz", text).group(1))
    assert 1000.0 < rate <= 2000.0 and f"raise implementation.control_rate_hz to {rate:.4g}" in text

    def worst(hz: float) -> float:
        K = synthesize_at(spec_at(spec, hz, 2), hz)[1].controller
        return max(oracle_radius(spec, K, 1 / hz, m, b, k, delay=2) for m in MASSES
                   for b in (1.0, 10.0, 100.0) for k in STIFFNESSES)  # fmt: skip

    assert worst(rate) < 1.0 and worst(1000.0) >= 1.0


def spec_at(spec, rate: float, delay: int):
    """``spec`` run at ``rate`` with ``delay`` samples of computation delay."""
    impl = spec.implementation.model_copy(
        update={"control_rate_hz": rate, "design": "sampled", "computation_delay": delay}
    )
    return spec.model_copy(update={"implementation": impl})


def test_a_sweep_of_a_safe_sampled_spec_draws_the_verified_design():
    """``seahinf sweep`` on a safe sampled spec: its third curve is the sampled design where
    the class and the margins hold (the same loop as the H-infinity curve there), and
    unavailable with the shortfall where they do not, not a continuous passive design."""
    from sea_hinf.pipeline import sweep
    from tests.conftest import spec_with

    spec = spec_with(
        300,
        synthesis={"passive": "environment"},
        implementation={"control_rate_hz": 1000.0, "design": "sampled", "computation_delay": 1},
        environment={"damping": [1.0, 100.0]},
        requirements={"min_gain_margin": 0.0, "min_phase_margin": 0.0},
    )
    low, high = sweep(spec, {"stiffness": [300.0, 600.0]}).points
    assert low.passive.available and low.passive.gamma == low.hinf.gamma
    assert low.passive.max_tracking_error == low.hinf.max_tracking_error
    assert not high.passive.available and high.hinf.available
    assert (
        "is unstable against" in high.passive.reason and "certified at 1 kHz" in high.passive.reason
    )


def test_a_safe_sampled_design_with_its_stiffnesses_proven_or_in_doubt(tmp_path, monkeypatch):
    """The same design against a narrower class, every stiffness proven
    (``environment.certify_stiffness``): delivered, and the report says the stiffnesses
    between the samples are proven. With the proof cut to one interval a line, the verdict
    is in doubt: exit 1, naming the line and how far it was proven, nothing written."""
    from sea_hinf.analysis import stiffness_certificate

    proven = {"mass": [0.0, 1.0], "damping": [1.0, 100.0], "mass_points": 3,
              "damping_points": 2, "certify_stiffness": True}  # fmt: skip
    waived = {"min_gain_margin": 0, "min_phase_margin": 0}
    result = synth(str(tmp_path), "proven", proven, 300, waived)
    assert result.exit_code == 0, result.output
    report = (tmp_path / "out-proven" / "paper-k300" / "report.md").read_text()
    assert "every stiffness between them proven stable" in report
    data = json.loads((tmp_path / "out-proven" / "paper-k300" / "report.json").read_text())
    assert data["coupled_stability"]["stiffness_between_samples"] == "proven"
    monkeypatch.setattr(stiffness_certificate, "MOST_TESTS", 1)
    doubt = synth(str(tmp_path), "doubt", proven, 300, waived)
    assert doubt.exit_code == 1, doubt.output
    text = " ".join(doubt.output.split())
    assert "not proven between the sampled stiffnesses on 6 line(s)" in text
    assert "certify_stiffness: false" in text and not (tmp_path / "out-doubt").exists()
