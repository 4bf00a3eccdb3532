"""The analyses a spec configures, in synth's design, report and output folder."""

from __future__ import annotations

import json
import math

import pytest
import yaml
from pydantic import ValidationError
from typer.testing import CliRunner

from sea_hinf.cli import app
from sea_hinf.loading import load_spec
from sea_hinf.outputs.report import build_report
from sea_hinf.pipeline import design, write_design
from sea_hinf.settings import Implementation, Uncertainty
from tests.conftest import SPECS, paper_design, paper_spec, spec_with

BAD_SECTIONS = [
    (Implementation, {"reduce_to": 3, "reduction_tolerance": 1.1}, "not both"),
    (Implementation, {"c_header": True}, "c_header needs control_rate_hz"),
    (Implementation, {"control_rate_hz": 0}, "greater than or equal to 10"),
    (Implementation, {"discretization": "euler"}, "'tustin' or 'zoh'"),
    (Implementation, {"reduction_tolerance": 0.9}, "greater than or equal to 1"),
    (Uncertainty, {"spring_stiffness": 1.0}, "less than 1"),
    (Uncertainty, {"link_mass": -0.1}, "greater than or equal to 0"),
    (Uncertainty, {"springs": 0.1}, "Extra inputs are not permitted"),
]


@pytest.mark.parametrize(("model", "data", "message"), BAD_SECTIONS)
def test_bad_sections(model, data, message):
    with pytest.raises(ValidationError, match=message):
        model.model_validate(data)


def test_paper_spec_runs_only_the_default_analyses():
    analysis = paper_design(3000).analysis
    assert analysis.safety.passivity is not None and analysis.saturation is not None
    assert analysis.reduction is None and analysis.sampling is None
    assert analysis.uncertainty is None
    assert analysis.implemented is paper_design(3000).controller
    assert build_report(paper_design(3000))["analysis"]["reduction"] is None


@pytest.fixture(scope="module")
def embedded():
    spec = load_spec(SPECS / "k3000-embedded.yaml")
    fewer = spec.uncertainty.model_copy(update={"samples": 3})
    return design(spec.model_copy(update={"uncertainty": fewer}))


def test_configured_analyses_run_on_the_implemented_controller(embedded):
    impl = embedded.spec.implementation
    analysis = embedded.analysis
    assert analysis.reduction.tolerance == impl.reduction_tolerance
    assert analysis.reduction.selected.norm_ratio <= impl.reduction_tolerance
    assert analysis.sampling.rate_hz == impl.control_rate_hz
    assert analysis.sampling.controller.order == analysis.implemented.order
    assert len(analysis.uncertainty.cases) == 2**4 + 3


def test_output_folder_holds_the_analysis_files(embedded, tmp_path):
    folder = write_design(embedded, tmp_path)
    report = json.loads((folder / "report.json").read_text(), parse_constant=_reject)
    section = report["analysis"]
    for name in [*section["files"], *section["plots"], "controller.h"]:
        assert (folder / name).is_file(), name
    assert section["sampling"]["stable"] == embedded.analysis.sampling.stable
    assert section["passivity"]["hinf"]["passive"] == embedded.analysis.safety.passivity.passive
    discrete = json.loads((folder / "discrete_controller.json").read_text())
    assert discrete["time_domain"] == "discrete"
    assert discrete["sample_time"] == pytest.approx(
        1 / embedded.spec.implementation.control_rate_hz
    )
    markdown = (folder / "report.md").read_text()
    for heading in ("Coupled stability", "Saturation", "Order reduction", "Sampled controller",
                    "Parameter uncertainty"):  # fmt: skip
        assert f"### {heading}" in markdown
    assert "#define SEAHINF_N" in (folder / "controller.h").read_text()


def _reject(constant: str) -> float:
    raise AssertionError(f"report.json contains {constant}")  # JSON has no inf or nan


def test_destabilizing_tolerance_is_reported_with_an_infinite_gamma():
    # A motor 90 % lighter than designed for destabilizes the k_des 4500 N/m loop.
    result = design(spec_with(4500, uncertainty={"motor_mass": 0.9, "samples": 0}))
    uncertainty = result.analysis.uncertainty
    assert not uncertainty.all_stable and math.isinf(uncertainty.worst_norm)
    assert uncertainty.worst_norm_case.factors == {"motor_mass": pytest.approx(0.1)}
    section = build_report(result)["analysis"]["uncertainty"]
    assert section["worst_norm"] is None and section["stable_cases"] == 1


DEPLOYMENT_FAILURES = [
    (
        3000,
        {"control_rate_hz": 1000, "discretization": "zoh", "c_header": True,
         "computation_delay": 0},
        "the sampled closed loop at 1000 Hz (zoh, 0 samples of delay) is unstable: spectral "
        "radius 1.45",
    ),
    (3000, {"reduce_to": 1}, "the controller reduced to order 1 destabilizes the closed loop"),
    (  # issue 29: the delay was left out of the check (0.95112, stable) and the header written
        4500,
        {"control_rate_hz": 1000, "computation_delay": 1, "c_header": True},
        "the sampled closed loop at 1000 Hz (tustin, 1 sample of delay) is unstable: spectral "
        "radius 1.01",  # 1.0125 here, 1.0124 on OpenBLAS's Prescott kernels
    ),
]  # fmt: skip


@pytest.mark.parametrize(("k_des", "implementation", "message"), DEPLOYMENT_FAILURES)
def test_a_deployable_controller_that_fails_its_loop_fails_the_design(
    tmp_path, k_des, implementation, message
):
    """The issue's cases: synth exited 0 and wrote controller.h / a reduced controller."""
    path = tmp_path / "spec.yaml"
    data = {**paper_spec(k_des).model_dump(mode="json"), "implementation": implementation}
    path.write_text(yaml.safe_dump(data))
    result = CliRunner().invoke(app, ["synth", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 1
    assert message in result.output and "hint:" in result.output
    assert not (tmp_path / "out").exists()
