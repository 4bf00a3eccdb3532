"""``seahinf compare --rate``: every controller as it runs, against loops closed by hand."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from sea_hinf.analysis.discretization import discretize_controller
from sea_hinf.analysis.sampled_passivity import assess_sampled_passivity
from sea_hinf.at_rate import build_baseline_controller, compare_at_rate
from sea_hinf.baseline import BASELINE_SENSORS
from sea_hinf.cli import app
from sea_hinf.pipeline import design
from sea_hinf.spec_fields import SIGNAL_ROWS
from tests.conftest import SPECS, paper_design, paper_spec
from tests.test_rate_coupling import oracle_radius

runner = CliRunner()


@pytest.mark.parametrize("k_des", [3000, 4500])
def test_the_baseline_is_unstable_alone_at_1_khz(k_des):
    """Issue 29: at 1 kHz with one sample of delay the baseline at k_des 3000 and 4500 N/m is
    unstable with no environment (spectral radii 2.31 and 6.33), by a loop closed by hand."""
    spec = paper_spec(k_des)
    result = compare_at_rate(spec, 1000.0, 1, paper_design(k_des).controller, None)
    row = next(r for r in result.rows if r.label.startswith("baseline"))
    assert not row.stable and row.coupling is None and row.metrics is None
    rows = np.array([SIGNAL_ROWS[name] for name in BASELINE_SENSORS])
    gains = build_baseline_controller(spec)
    radius = oracle_radius(spec, gains, 1e-3, 0.0, 0.0, 0.0, rows)
    assert radius == pytest.approx(row.radius, rel=1e-9)
    assert radius == pytest.approx({3000: 2.31, 4500: 6.33}[k_des], abs=0.01)


def test_each_stable_controller_names_the_environment_it_fails_against():
    """k_des 3000 N/m at 1 kHz: the discretized and the sampled H-infinity designs are stable
    alone, unstable against light stiff walls; each named worst environment is unstable in a
    loop closed by hand, with the radius the table gives."""
    spec = paper_spec(3000)
    result = compare_at_rate(spec, 1000.0, 1, paper_design(3000).controller, None)
    labels = [r.label for r in result.rows]
    assert labels == ["baseline [17]", "H-infinity, discretized", "H-infinity, designed sampled"]
    timing = {"control_rate_hz": 1000.0, "computation_delay": 1, "design": "sampled"}
    implementation = spec.implementation.model_copy(update=timing)
    sampled = design(spec.model_copy(update={"implementation": implementation}))
    discretized = discretize_controller(paper_design(3000).controller, 1000.0, "tustin")
    controllers = {"H-infinity, designed sampled": sampled.synthesis.controller,
                   "H-infinity, discretized": discretized.as_lti()}  # fmt: skip
    for row in result.rows[1:]:
        assert row.stable and row.metrics is not None
        assert not row.coupling.stable and row.coupling.unstable > 0
        worst = row.coupling.worst
        radius = oracle_radius(spec, controllers[row.label], 1e-3, worst.mass, worst.damping,
                               worst.stiffness)  # fmt: skip
        assert radius == pytest.approx(row.coupling.radius, rel=1e-9) and radius > 1.0
        # and the admittance as it runs: the same verdict as the lifted test of that loop
        lifted = assess_sampled_passivity(spec, controllers[row.label], 1e-3, 1)
        assert not row.passivity.passive and row.passivity.min_real == lifted.min_real


def test_compare_at_a_rate_writes_the_table(tmp_path):
    out = tmp_path / "cmp"
    spec = SPECS / "paper-k3000.yaml"
    result = runner.invoke(app, ["compare", str(spec), "--rate", "1000", "--out", str(out),
                                 "--no-plots"])  # fmt: skip
    assert result.exit_code == 0, result.output
    case = json.loads((out / "comparison.json").read_text())["cases"][0]
    at_rate = case["at_rate"]
    assert (at_rate["rate"], at_rate["computation_delay"]) == (1000.0, 1)
    base = at_rate["controllers"][0]
    assert base["controller"] == "baseline [17]" and not base["stable_alone"]
    markdown = (out / "comparison.md").read_text()
    assert "## At 1 kHz, 1 sample(s) of delay" in markdown
    assert "| `paper-k3000` | baseline [17] | **UNSTABLE** (2.3065)" in markdown
    assert "**no** (-0.00224 at 699 rad/s) |" in markdown  # the sampled design, not passive
    sampled = at_rate["controllers"][2]
    assert not sampled["passive"] and sampled["min_real"] == pytest.approx(-2.242e-3, rel=1e-3)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--rate", "0"], "must be a positive number of Hz, got 0"),
        (["--rate", "-5"], "must be a positive number of Hz, got -5"),
        (["--rate", "nan"], "must be a positive number of Hz, got nan"),
        (["--rate", "1000", "--delay", "-1"], "greater than or equal to 0"),
        (["--delay", "1"], "for --delay: needs --rate HZ"),
    ],
)
def test_bad_rates(tmp_path, arguments, message):
    result = runner.invoke(app, ["compare", str(SPECS / "paper-k300.yaml"), *arguments,
                                 "--out", str(tmp_path / "x")])  # fmt: skip
    assert result.exit_code == 2
    assert message in " ".join(result.output.split())
