"""``seahinf compare``: the paper's findings (Figs. 5 to 8) on computed metrics, and its files."""

from __future__ import annotations

import csv
import json
import warnings
from dataclasses import replace
from functools import cache

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from sea_hinf.cli import app
from sea_hinf.outputs.comparison import build_comparison_document, render_metrics_table
from sea_hinf.pipeline import design_baseline
from sea_hinf.results import Comparison
from tests.conftest import (
    PAPER_STIFFNESS,
    ROOT,
    SPECS,
    assert_same_table,
    paper_design,
    paper_spec,
)

runner = CliRunner()


@cache
def paper_comparison(k_des: int) -> Comparison:
    """Both controllers of a paper case, reusing the session's cached H-infinity design."""
    spec = paper_spec(k_des)
    return Comparison(spec, paper_design(k_des), None, design_baseline(spec), None)


def metrics(k_des: int):
    comparison = paper_comparison(k_des)
    return comparison.design.evaluation.metrics, comparison.baseline.evaluation.metrics


def test_soft_target_both_track_closely_hinf_at_least_as_well():
    """Fig. 5: both responses very close to the desired model."""
    hinf, baseline = metrics(300)
    assert hinf.max_tracking_error < 0.01 and baseline.max_tracking_error < 0.01
    assert hinf.max_tracking_error <= baseline.max_tracking_error


def test_stiff_target_baseline_overshoots_hinf_does_not():
    """Fig. 6: considerable overshoot of the passivity-based controller."""
    hinf, baseline = metrics(3000)
    assert baseline.overshoot > 0.10
    assert hinf.overshoot < 0.02


def test_near_spring_target_baseline_error_dwarfs_hinf_error():
    """Fig. 7: the H-infinity discrepancy in the rise is dwarfed by the baseline's swings."""
    hinf, baseline = metrics(4500)
    assert baseline.max_tracking_error >= 3 * hinf.max_tracking_error


@pytest.mark.parametrize("k_des", PAPER_STIFFNESS)
def test_hinf_needs_more_force_but_stays_within_the_limit(k_des):
    """Fig. 8: higher peak force than the baseline, well inside the actuator's 22 N."""
    hinf, baseline = metrics(k_des)
    assert baseline.peak_force < hinf.peak_force < paper_spec(k_des).actuator.max_force


@pytest.mark.parametrize("k_des", PAPER_STIFFNESS)
def test_both_closed_loops_are_stable_and_reach_the_target_stiffness(k_des):
    comparison = paper_comparison(k_des)
    for evaluation in (comparison.design.evaluation, comparison.baseline.evaluation):
        assert evaluation.loop.is_stable()
        assert abs(evaluation.metrics.steady_state_error) < 0.01


@pytest.fixture(scope="module")
def compare_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare") / "out"
    result = runner.invoke(app, ["compare", "--out", str(out)], catch_exceptions=False)
    return out, result


def test_compare_without_specs_runs_the_paper_cases(compare_out):
    out, result = compare_out
    assert result.exit_code == 0, result.output
    names = [f"paper-k{k}" for k in PAPER_STIFFNESS]
    assert {p.name for p in out.iterdir()} == {
        ".seahinf.json", "comparison.md", "comparison.html", "comparison.csv", "comparison.json",
        "summary.png", "summary_force.png", *names,
    }  # fmt: skip
    for name in names:
        case = {p.name for p in (out / name).iterdir()}
        assert {"compare_step.png", "compare_force.png", "controller.json", "report.json"} <= case
        assert f"{name}: H-infinity max error" in result.output


def test_compare_tables_agree_with_each_other(compare_out):
    out, _ = compare_out
    document = json.loads((out / "comparison.json").read_text())
    rows = list(csv.DictReader((out / "comparison.csv").open()))
    assert [(r["case"], r["controller"]) for r in rows] == [
        (f"paper-k{k}", side)
        for k in PAPER_STIFFNESS
        for side in ("H-infinity", "passivity-based [17]")
    ]
    for case, pair in zip(document["cases"], zip(rows[::2], rows[1::2], strict=True), strict=True):
        for key, row in zip(("hinf", "baseline"), pair, strict=True):
            step = case[key]["step"]
            assert case[key]["status"] == row["status"] == "ok"
            assert float(row["overshoot_pct"]) == pytest.approx(step["overshoot"] * 100, abs=0.01)
            assert float(row["peak_force"]) == pytest.approx(step["peak_force"], abs=0.01)
            assert row["passive"] == ("yes" if case[key]["passivity"]["passive"] else "no")
        # [17]'s guarantee: the baseline's rendered impedance is passive in every paper case
        assert case["baseline"]["passivity"]["passive"] is True
    markdown = (out / "comparison.md").read_text()
    assert "![Link position of every case](summary.png)" in markdown
    assert "| paper-k3000 | 1/(0.2s² + 49s + 3000) | passivity-based [17] |" in markdown


def test_unrenderable_target_is_reported_and_hinf_still_runs(tmp_path):
    stiff = tmp_path / "stiff.yaml"
    text = (SPECS / "paper-k4500.yaml").read_text()
    stiff.write_text(text.replace("name: paper-k4500", "name: stiff").replace("4500 #", "8000 #"))
    out = tmp_path / "out"
    (out / "old-design").mkdir(parents=True)  # a synth output folder: replaced without --force
    (out / "old-design" / "report.json").write_text("{}")
    marker = '{"tool": "seahinf", "kind": "design", "files": ["report.json"]}'
    (out / "old-design" / ".seahinf.json").write_text(marker)
    result = runner.invoke(app, ["compare", str(stiff), "--out", str(out)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert (
        "stiff: baseline unavailable: the passivity-based baseline cannot render" in result.output
    )
    case = json.loads((out / "comparison.json").read_text())["cases"][0]
    assert case["target_static_stiffness"] == 8000
    assert case["hinf"]["status"] == "ok" and case["baseline"]["status"] == "unavailable"
    assert "only reaches stiffnesses below" in case["baseline"]["reason"]
    assert "unavailable: the passivity-based baseline" in (out / "comparison.md").read_text()
    assert not (out / "old-design").exists()


def test_a_case_with_no_controller_draws_no_empty_plots(tmp_path):
    """The H-infinity design fails (only the spring deflection sensed) and the baseline
    cannot render the target: no case plots and no summary panel for it (they were empty
    axes, and matplotlib warned of an empty legend), while the other case draws as before."""
    data = yaml.safe_load((SPECS / "paper-k4500.yaml").read_text())
    data["name"], data["target"]["stiffness"] = "blind", 8000
    data["weights"]["sense"] = ["spring_deflection"]
    blind = tmp_path / "blind.yaml"
    blind.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # matplotlib's UserWarning would fail the command
        result = runner.invoke(app, ["compare", str(blind), str(SPECS / "paper-k300.yaml"),
                                     "--out", str(out)])  # fmt: skip
    assert result.exit_code == 1, result.output  # a case without any controller
    assert not list((out / "blind").glob("*.png"))
    assert (out / "paper-k300" / "compare_step.png").exists() and (out / "summary.png").exists()
    markdown = (out / "comparison.md").read_text()
    assert "No plots: no controller of this case was designed." in markdown
    assert "blind/compare_step.png" not in markdown and "paper-k300/compare_step.png" in markdown


def test_compare_refuses_a_foreign_folder(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    spec = str(SPECS / "paper-k300.yaml")
    result = runner.invoke(app, ["compare", spec, "--out", str(out)], catch_exceptions=False)
    assert result.exit_code == 2
    assert "was not written by seahinf; use --force" in result.output
    assert (out / "notes.txt").read_text() == "keep me"


def test_readme_headline_table_is_what_compare_measures(compare_out):
    """The README's numbers are the command's own, within what differs across machines
    (rerun compare and copy if this fails)."""
    out, _ = compare_out
    table = render_metrics_table(json.loads((out / "comparison.json").read_text()))
    header = table.splitlines()[0]
    readme = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    start = readme.index(header)
    assert_same_table(table, "\n".join(readme[start : start + len(table.splitlines())]))


def passive_comparisons() -> list[Comparison]:
    """k300 with its passive design and k3000 with a failed one (the third controller)."""
    from sea_hinf.analysis.safety import assess_safety
    from sea_hinf.errors import InfeasibleError
    from tests.conftest import k300_passive

    passive, soft = k300_passive(), paper_comparison(300)
    safety = assess_safety(soft.spec, passive.controller, passive.evaluation.loop)
    failure = InfeasibleError("no passive controller found", "try synthesis.passive: environment")
    return [
        replace(soft, passive=passive, passive_safety=safety),
        replace(paper_comparison(3000), passive_error=failure),
    ]


def test_passive_design_is_a_third_controller_in_every_table(tmp_path):
    """comparison.json/.md/.csv and the plots hold the passive design; a failed one is a row
    with its reason, and the other controllers of that case are still there."""
    from sea_hinf.outputs.comparison import write_comparison_files
    from sea_hinf.outputs.comparison_plots import position_traces
    from sea_hinf.outputs.documents import percent

    comparisons = passive_comparisons()
    document = write_comparison_files(comparisons, tmp_path, plots=False)
    soft, stiff = document["cases"]
    assert soft["passive"]["status"] == "ok" and soft["passive"]["passivity"]["passive"]
    assert stiff["passive"] == {"status": "failed", "reason": "no passive controller found",
                                "hint": "try synthesis.passive: environment"}  # fmt: skip
    assert stiff["hinf"]["status"] == "ok" and stiff["baseline"]["status"] == "ok"
    rows = list(csv.DictReader((tmp_path / "comparison.csv").open()))
    passive_rows = [row for row in rows if row["controller"] == "passive design"]
    assert [row["status"] for row in passive_rows] == ["ok", "failed"]
    assert passive_rows[0]["passive"] == "yes" and passive_rows[1]["note"]
    table = (tmp_path / "comparison.md").read_text()
    assert "| passive design | failed: no passive controller found |" in table
    error = percent(comparisons[0].passive.evaluation.metrics.max_tracking_error)
    assert f"| paper-k300 | 1/(0.2s² + 15s + 300) | passive design | {error} |" in table
    labels = [[trace.label for trace in position_traces(c)] for c in comparisons]
    assert labels[0][-1] == "passive design" and "passive design" not in labels[1]
    # issue 32: the passive controller's matrices are written, and read back as designed
    from sea_hinf.outputs.controller_files import read_controller

    assert soft["passive"]["files"] == ["passive/controller.json", "passive/controller.npz",
                                        "passive/controller.mat"]  # fmt: skip
    assert "`passive/controller.json`" in table
    assert not (tmp_path / "paper-k3000" / "passive").exists()
    written = comparisons[0].passive.controller
    for name in soft["passive"]["files"]:
        back = read_controller(tmp_path / "paper-k300" / name)
        omega = np.geomspace(1.0, 1e4, 7)
        assert np.allclose(back.freqresp(omega), written.freqresp(omega), rtol=1e-9), name


def test_compare_without_passive_has_no_third_controller():
    document = build_comparison_document([paper_comparison(300)])
    assert document["cases"][0]["passive"] is None
    assert "passive design" not in render_metrics_table(document)
