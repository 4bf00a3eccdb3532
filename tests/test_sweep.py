"""seahinf sweep: both controllers over a range of targets, and the largest rendered stiffness."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from sea_hinf.analysis.sweep import ControllerPoint, parse_range, run_sweep, swept_spec
from sea_hinf.cli import app
from sea_hinf.errors import SpecError
from sea_hinf.outputs.sweep_files import _log_spaced
from sea_hinf.pipeline import sweep
from sea_hinf.spec import MAX_NAME_LENGTH, NAME_PATTERN
from tests.conftest import SPECS, paper_spec, spec_with

BAD_RANGES = [
    ("1000:2000", "expected START:STOP:N"),
    ("1000:2000:3:geo", "expected START:STOP:N or START:STOP:N:log"),
    ("a:2000:3", "expected numbers"),
    ("1000:2000:0", "N must be between 1 and 1000"),
    ("-5:2000:3", "must be >= 0 for stiffness"),
    ("0:2000:3", "must be positive for mass"),
    ("-1:40:5", "must be >= 0 for spring_damping"),
    ("0:inf:2", "must be finite"),
    ("3000:3000:2", "must differ when N > 1"),
    ("100:500:1", "N = 1 is START alone: write START:START:1, or N >= 2"),
]


@pytest.mark.parametrize(("text", "message"), BAD_RANGES)
def test_bad_ranges(text, message):
    parameter = message.split(" for ")[-1] if " for " in message else "stiffness"
    with pytest.raises(ValueError, match=message):
        parse_range(text, parameter)


def test_spring_damping_and_stiffness_ranges_may_start_at_zero():
    assert list(parse_range("0:40:5", "spring_damping")) == [0.0, 10.0, 20.0, 30.0, 40.0]
    assert parse_range("0:3000:2", "stiffness")[0] == 0.0


SWEPT_NAMES = [
    ("paper-k3000", "stiffness", 1e6, "paper-k3000-stiffness1000000"),
    ("paper-k3000", "stiffness", 1e9, "paper-k3000-stiffness1000000000"),
    ("paper-k3000", "mass", 1.5e-5, "paper-k3000-mass1.5e-05"),
    ("paper-k3000", "damping", 4000 / 3, "paper-k3000-damping1333.333333"),
    ("k" * 100, "stiffness", 3000.0, "k" * 86 + "-stiffness3000"),
]


@pytest.mark.parametrize(("name", "parameter", "value", "expected"), SWEPT_NAMES)
def test_swept_names_are_valid_spec_names(name, parameter, value, expected):
    variant = swept_spec(paper_spec(3000).model_copy(update={"name": name}), ((parameter, value),))
    assert variant.name == expected
    assert NAME_PATTERN.match(variant.name) and len(variant.name) <= MAX_NAME_LENGTH


@pytest.mark.parametrize(
    ("name_length", "setting", "message"),
    [
        (95, (("damping", 1e300),), "target.damping: must be <= 1e+09, got 1e+300"),
        (100, (("stiffness", 2e9),), "target.stiffness: must be <= 1e+09, got 2000000000.0"),
    ],
)
def test_a_swept_value_out_of_bounds_is_a_clean_spec_error(name_length, setting, message):
    """It came out as pydantic's raw text with an errors.pydantic.dev URL."""
    spec = paper_spec(3000).model_copy(update={"name": "k" * name_length})
    with pytest.raises(SpecError) as caught:
        swept_spec(spec, setting)
    (line,) = str(caught.value).splitlines()
    assert line.endswith(message) and "pydantic" not in line and "http" not in line


def test_a_log_spaced_first_range_gives_a_log_x_axis():
    assert _log_spaced(parse_range("300:30000:5:log"))
    assert not _log_spaced(parse_range("300:30000:5"))
    assert not _log_spaced(parse_range("300:30000:2:log"))  # two points: nothing to tell


def test_a_single_point_at_a_million_runs():
    def unavailable(spec):
        return ControllerPoint(False, reason=spec.name), ControllerPoint(False), None

    result = run_sweep(paper_spec(3000), {"stiffness": parse_range("1e6:1e6:1")}, unavailable)
    assert [p.value for p in result.points] == [1e6]
    assert result.points[0].hinf.reason == "paper-k3000-stiffness1000000"


def test_explicit_error_weight_is_kept_and_nothing_added():
    spec = spec_with(weights={"error": {"numerator": [3e5], "denominator": [0.1, 1.0]}})
    variant = swept_spec(spec, (("stiffness", 2000.0),))
    assert variant.weights.error.explicit() == spec.weights.error.explicit()
    assert variant.target.stiffness == 2000.0
    unchanged = {"name", "target"}
    assert variant.model_dump(exclude=unchanged) == spec.model_dump(exclude=unchanged)


def test_range_includes_both_ends():
    assert list(parse_range("1000:3000:3")) == [1000.0, 2000.0, 3000.0]


def test_log_range_is_a_ratio_apart():
    assert parse_range("10:1000:3:log") == pytest.approx([10.0, 100.0, 1000.0])


def test_general_target_cannot_be_swept():
    spec = paper_spec(3000).model_copy(
        update={"target": paper_spec(3000).target.model_copy(update={"stiffness": None})}
    )
    with pytest.raises(SpecError, match="target: the target is a general transfer function"):
        swept_spec(spec, (("stiffness", 100.0),))


def test_hinf_renders_beyond_the_spring_where_the_baseline_cannot():
    spec = paper_spec(300)
    k = spec.actuator.spring_stiffness
    result = sweep(spec, {"stiffness": [1000.0, 5000.0, 6000.0, 8000.0]})
    for point in result.points:
        assert point.hinf.available and point.hinf.stable
        assert point.baseline.available == (point.value < k)
        if not point.baseline.available:
            assert "spring" in point.baseline.reason or "stiff" in point.baseline.reason
    gammas = [p.hinf.gamma for p in result.points]
    assert gammas == sorted(gammas)  # stiffer targets are harder to match
    (limit,) = result.limits
    assert limit.hinf is not None and limit.hinf > k  # the paper's claim
    assert limit.baseline is None or limit.baseline < k


def test_cli_writes_the_sweep_folder(tmp_path):
    out = tmp_path / "sweep"
    result = CliRunner().invoke(
        app, ["sweep", str(SPECS / "paper-k3000.yaml"), "--stiffness", "2000:7000:2",
              "--out", str(out)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    names = {p.name for p in out.iterdir()}
    assert names == {".seahinf.json", "sweep.json", "sweep.md", "sweep.png"}
    doc = json.loads((out / "sweep.json").read_text())
    assert [p["value"] for p in doc["points"]] == [2000.0, 7000.0]
    assert doc["points"][1]["baseline"]["available"] is False
    assert "Largest stiffness rendered by H-infinity" in (out / "sweep.md").read_text()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ([], "give a range, e.g. --stiffness START:STOP:N (see -h)"),
        (["--spring-damping", "-1:40:5"], "must be >= 0"),
        (["--damping", "1:2"], "expected START:STOP:N"),
        (
            ["--stiffness", "1:2:2", "--max-error", "-1"],
            "must be a finite number, 0 or more, got -1",
        ),
    ],
)
def test_cli_bad_arguments_exit_2(tmp_path, args, message):
    result = CliRunner().invoke(
        app, ["sweep", str(SPECS / "paper-k3000.yaml"), *args, "--out", str(tmp_path / "o")]
    )
    assert result.exit_code == 2
    assert message in result.output
    assert not (tmp_path / "o").exists()


def test_damping_sweep_varies_only_the_damping():
    spec = paper_spec(3000)
    result = sweep(spec, {"damping": [30.0, 90.0]})
    assert result.unit("damping") == "N s/m"
    assert [p.value for p in result.points] == [30.0, 90.0]
    assert all(p.hinf.available and p.baseline.available for p in result.points)
    variant = swept_spec(spec, (("damping", 90.0),))
    assert variant.target.damping == 90.0
    assert variant.target.stiffness == spec.target.stiffness
    assert variant.name == "paper-k3000-damping90"


def test_spring_damping_sweep_varies_the_actuator_and_lowers_gamma():
    """A damper parallel to the spring helps the k3000 target (docs/design-note.md, "Known
    limits")."""
    spec = paper_spec(3000)
    variant = swept_spec(spec, (("spring_damping", 20.0),))
    assert variant.actuator.spring_damping == 20.0 and variant.target == spec.target
    assert variant.name == "paper-k3000-spring_damping20"
    result = sweep(spec, {"spring_damping": [0.0, 20.0]})
    assert result.unit("spring_damping") == "N s/m"
    plain, damped = (p.hinf for p in result.points)
    assert plain.gamma == pytest.approx(1.01 * 0.509, rel=0.01)
    assert damped.gamma == pytest.approx(1.01 * 0.212, rel=0.01)
    assert damped.max_tracking_error < plain.max_tracking_error
    assert damped.peak_force < plain.peak_force


def test_cli_sweeps_spring_damping(tmp_path):
    out = tmp_path / "sweep"
    result = CliRunner().invoke(
        app, ["sweep", str(SPECS / "paper-k300.yaml"), "--spring-damping", "0:20:2",
              "--out", str(out)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["parameters"] == ["spring_damping"] and doc["units"]["spring_damping"] == "N s/m"
    assert [p["value"] for p in doc["points"]] == [0.0, 20.0]
    # issue 32: the actuator's field said as such, and no "largest rendered" damping
    text = (out / "sweep.md").read_text()
    assert text.startswith("# Sweep of actuator spring_damping")
    assert "target spring_damping" not in text and "Largest spring_damping" not in text
    assert "- spring_damping with which H-infinity renders the target: **" in text


def test_cli_spring_damping_sweep_has_its_own_default_folder(tmp_path, monkeypatch):
    """Issue 32: ``--spring-damping`` wrote into ``out/<name>-sweep``, over the stiffness sweep."""
    monkeypatch.chdir(tmp_path)
    spec = str(SPECS / "paper-k300.yaml")
    for option, folder in (("--stiffness", "paper-k300-sweep"),
                           ("--spring-damping", "paper-k300-spring-damping-sweep")):  # fmt: skip
        value = "300:300:1" if option == "--stiffness" else "0:0:1"
        result = CliRunner().invoke(app, ["sweep", spec, option, value])
        assert result.exit_code == 0, result.output
        assert (tmp_path / "out" / folder / "sweep.json").is_file()


def test_passive_spec_sweeps_the_passive_design_beside_the_unconstrained(
    tmp_path, monkeypatch, k300_passive_design
):
    """With synthesis.passive the sweep holds a third curve and its stiffest rendered target;
    the H-infinity side stays the unconstrained design. The passive design of k300 is the
    session's cached one (a failure at the other point is a point, not a failed sweep)."""
    from sea_hinf import pipeline
    from sea_hinf.errors import InfeasibleError
    from sea_hinf.loading import load_spec
    from sea_hinf.outputs.sweep_files import write_sweep_files

    designed = k300_passive_design

    def cached(spec):
        if spec.target.stiffness != 300:
            raise InfeasibleError("no passive controller found", "try the step objective")
        return designed

    monkeypatch.setattr(pipeline, "design_safe", cached)
    spec = load_spec(SPECS / "k300-passive.yaml")
    result = sweep(spec, {"stiffness": [200.0, 300.0]}, max_error=0.01)
    low, high = result.points
    assert high.passive.renders and high.passive.gamma > high.hinf.gamma  # the price
    assert high.hinf.max_tracking_error == pytest.approx(paper_spec_error(), rel=1e-6)
    assert not low.passive.available and low.passive.reason == "no passive controller found"
    (limit,) = result.limits
    assert limit.passive == 300.0
    doc = write_sweep_files(result, tmp_path)
    assert doc["largest_rendered"][0]["passive"] == 300.0 and doc["passive"] is True
    markdown = (tmp_path / "sweep.md").read_text()
    assert "Largest stiffness rendered by passive design: **300 N/m**" in markdown
    assert "| passive renders |" in markdown and (tmp_path / "sweep.png").is_file()


def paper_spec_error() -> float:
    """The unconstrained design's step error at k_des 300 (paper-k300: the same problem)."""
    from tests.conftest import paper_design

    return paper_design(300).metrics.max_tracking_error


def test_sweep_without_passive_has_no_passive_curve():
    def stub(spec):
        return (
            ControllerPoint(True, True, 0.1, 0.01, 1.0, 0.0, True, True),
            ControllerPoint(False),
            None,
        )

    result = run_sweep(paper_spec(3000), {"stiffness": [1000.0]}, stub)
    assert not result.has_passive and result.limits[0].passive is None
