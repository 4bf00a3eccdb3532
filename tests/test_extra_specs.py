"""The extra specs in specs/: other targets and sensor sets synthesize or fail with a reason."""

from __future__ import annotations

import pytest

from sea_hinf.errors import AssumptionError
from sea_hinf.loading import load_spec
from sea_hinf.pipeline import design
from tests.conftest import SPECS

SYNTHESIZE = [
    "k3000-third-order",
    "k3000-motor-position",
    "k3000-link-position",
    "k3000-deflection-and-motor",
    "k3000-embedded",
]


@pytest.mark.parametrize("name", [*SYNTHESIZE, "k3000-spring-deflection"])
def test_extra_specs_are_real_files(name):
    path = SPECS / f"{name}.yaml"
    assert path.is_file() and not path.is_symlink()
    assert load_spec(path).name == name


@pytest.mark.parametrize("name", SYNTHESIZE)
def test_extra_spec_synthesizes_a_verified_controller(name):
    spec = load_spec(SPECS / f"{name}.yaml")
    result = design(spec, analyze=False)
    assert result.synthesis.closed_loop.is_stable()
    assert result.synthesis.norm <= result.synthesis.gamma_design
    assert result.evaluation.loop.is_stable()
    # The weighted error's DC gain is at most the norm: |error| <= gamma / dc_gain_factor.
    bound = result.synthesis.norm / spec.weights.error.dc_gain_factor
    assert abs(result.evaluation.metrics.steady_state_error) <= bound * (1 + 1e-6)


def test_third_order_target_is_higher_order():
    spec = load_spec(SPECS / "k3000-third-order.yaml")
    assert not spec.target.is_mass_spring_damper
    assert len(spec.target.transfer_function().coefficients()[1]) == 4  # third-order
    result = design(spec, analyze=False)
    assert result.controller.order == 4 + 3 + 1  # SEA states, third-order P_des, W_error


def test_motor_encoder_alone_matches_worse_than_both_encoders():
    both = design(load_spec(SPECS / "paper-k3000.yaml"), analyze=False).synthesis.norm
    motor = design(load_spec(SPECS / "k3000-motor-position.yaml"), analyze=False).synthesis.norm
    link = design(load_spec(SPECS / "k3000-link-position.yaml"), analyze=False).synthesis.norm
    assert motor > both and link >= both * (1 - 1e-3)


def test_spring_deflection_alone_fails_with_the_reason():
    with pytest.raises(AssumptionError, match="sensors cannot see the mode at s = ") as failure:
        design(load_spec(SPECS / "k3000-spring-deflection.yaml"))
    assert "measure a position" in failure.value.hint


SHIPPED = sorted(p.stem for p in SPECS.glob("*.yaml") if "passive" not in p.stem)
"""Every shipped spec but the two passive ones (their designs take 7 to 10 s of CPU: make
oracle draws them)."""


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_spec_writes_its_folder_with_plots(tmp_path, name):
    """Issue 29: a plotted synth crashed (exit 3) where --no-plots worked; no test drew them."""
    from typer.testing import CliRunner

    from sea_hinf.cli import app

    result = CliRunner().invoke(app, ["synth", str(SPECS / f"{name}.yaml"), "--out",
                                      str(tmp_path)])  # fmt: skip
    assert result.exit_code in (0, 1), result.output  # 1: a design that fails with its reason
    assert "internal error" not in result.output
    if result.exit_code == 0:
        folder = tmp_path / name
        assert {"step.png", "force.png", "report.html"} <= {p.name for p in folder.iterdir()}


@pytest.mark.oracle
@pytest.mark.parametrize("name", ["k300-passive", "k3000-passive"])
def test_the_passive_specs_write_their_folders_with_plots(tmp_path, name):
    test_every_shipped_spec_writes_its_folder_with_plots(tmp_path, name)
