"""``seahinf tune``: trials are full designs, the requirements bind, the result reproduces."""

from __future__ import annotations

import json

import pytest
import yaml
from typer.testing import CliRunner

from sea_hinf import tuning
from sea_hinf.cli import app
from sea_hinf.errors import SpecError
from sea_hinf.loading import load_spec, load_spec_data, spec_from_data
from sea_hinf.pipeline import design
from sea_hinf.tune_spec import tuned_data
from tests.conftest import SPECS

runner = CliRunner()
PAPER_WEIGHTS = {"weights.control": 1 / 22, "weights.error.dc_gain_factor": 100.0,
                 "weights.error.cutoff": 10.0}  # fmt: skip


def write_spec(tmp_path, **requirements) -> str:
    """Paper k_des 3000 N/m (its own file, weights left to their defaults) with requirements."""
    data = yaml.safe_load((SPECS / "paper-k3000.yaml").read_text())
    data["requirements"] = requirements
    path = tmp_path / "k.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def tune(tmp_path, spec: str, *options: str, out: str = "tuned"):
    return runner.invoke(app, ["tune", spec, "--no-plots", "--out", str(tmp_path / out),
                               *options])  # fmt: skip


def test_tune_meets_the_requirement_and_beats_the_hand_picked_weights(tmp_path):
    spec = write_spec(tmp_path, max_peak_force=15.0)
    result = tune(tmp_path, spec, "--trials", "12")
    assert result.exit_code == 0, result.output
    doc = json.loads((tmp_path / "tuned" / "tune.json").read_text())
    first, best = doc["trials"][0], doc["trials"][doc["best"]]
    assert first["knobs"] == pytest.approx(PAPER_WEIGHTS)  # the spec's own weights, first
    assert first["metrics"]["max_tracking_error"] == pytest.approx(0.065, abs=1e-3)
    assert best["feasible"] and best["metrics"]["peak_force"] <= 15.0
    assert best["metrics"]["max_tracking_error"] < 0.8 * first["metrics"]["max_tracking_error"]
    feasible = [t for t in doc["trials"] if t["feasible"]]
    assert best["metrics"]["max_tracking_error"] == min(
        t["metrics"]["max_tracking_error"] for t in feasible
    )
    # every trial misses only what its own checks say, and the front is among the feasible
    for t in doc["trials"]:
        assert t["feasible"] == (t["failure"] is None and all(c["passed"] for c in t["checks"]))
    assert set(doc["front"]) <= {t["number"] for t in feasible} and doc["best"] in doc["front"]


def test_synth_of_tuned_yaml_gives_the_best_trials_design(tmp_path):
    spec = write_spec(tmp_path, max_peak_force=15.0)
    assert tune(tmp_path, spec, "--trials", "6").exit_code == 0
    folder = tmp_path / "tuned"
    doc = json.loads((folder / "tune.json").read_text())
    best = doc["trials"][doc["best"]]
    again = design(load_spec(folder / "tuned.yaml"))
    assert again.evaluation.metrics.max_tracking_error == pytest.approx(
        best["metrics"]["max_tracking_error"], rel=1e-9
    )
    assert again.norm == pytest.approx(best["metrics"]["gamma"], rel=1e-9)
    report = json.loads((folder / "paper-k3000" / "report.json").read_text())  # best's synth
    assert report["step"]["max_tracking_error"] == pytest.approx(
        best["metrics"]["max_tracking_error"], rel=1e-9
    )
    assert "# Tuned by seahinf tune: trial" in (folder / "tuned.yaml").read_text()


def test_same_seed_same_tuned_yaml(tmp_path):
    spec = write_spec(tmp_path, max_peak_force=15.0)
    for out in ("a", "b"):
        assert tune(tmp_path, spec, "--trials", "6", "--seed", "3", out=out).exit_code == 0
    assert (tmp_path / "a" / "tuned.yaml").read_bytes() == (
        tmp_path / "b" / "tuned.yaml"
    ).read_bytes()


def test_an_interrupted_tune_resumes_without_redoing_trials(tmp_path, monkeypatch):
    """Ctrl-C in the fourth trial: three are kept in the study, --resume runs the rest."""
    spec, data = load_spec_data(write_spec(tmp_path, max_peak_force=15.0))
    storage = tmp_path / "study.db"
    evaluate = tuning.evaluate_knobs

    def interrupted(data, knobs, number, objective):
        if number == 3:
            raise KeyboardInterrupt
        return evaluate(data, knobs, number, objective)

    monkeypatch.setattr(tuning, "evaluate_knobs", interrupted)
    with pytest.raises(KeyboardInterrupt):
        tuning.run_tune(spec, data, 6, 0, storage)
    monkeypatch.setattr(tuning, "evaluate_knobs", evaluate)
    ran = []
    result = tuning.run_tune(
        spec, data, 6, 0, storage, resume=True, report=lambda t, best, done, n: ran.append(done)
    )
    assert len(result.trials) == 6 and ran == [4, 5, 6]  # three new trials, none redone
    assert [t.number for t in result.trials[:3]] == [0, 1, 2]
    with pytest.raises(Exception, match="holds a study already: pass --resume"):
        tuning.run_tune(spec, data, 6, 0, storage)


def test_requirements_no_design_meets_exit_1_and_name_the_binding_one(tmp_path):
    spec = write_spec(tmp_path, max_peak_force=15.0, max_tracking_error=0.001)
    result = tune(tmp_path, spec, "--trials", "5")
    assert result.exit_code == 1, result.output
    assert "no trial of 5 meets every requirement; closest: trial" in result.output
    assert "bound by max_tracking_error:" in result.output
    assert not (tmp_path / "tuned" / "tuned.yaml").exists()
    assert (tmp_path / "tuned" / "tune.md").is_file()


BAD_TUNE = [
    ({"knobs": [{"field": "weights.control"}, {"field": "weights.control"}]},
     "tune: each field may be a knob once"),
    ({"knobs": [{"field": "weights.sense"}]},
     "tune.knobs[0].field: 'weights.sense' is not allowed"),
    ({"knobs": [{"field": "weights.control", "low": 0.1, "high": 0.01}]},
     "tune.knobs[0]: low (0.1) must be below high (0.01)"),
    ({"objective": "force_noise"},
     "tune.objective: force_noise needs implementation.encoder_resolution"),
    ({"objective": "speed"}, "tune.objective: 'speed' is not allowed"),
]  # fmt: skip


@pytest.mark.parametrize(("section", "message"), BAD_TUNE)
def test_bad_tune_sections(section, message):
    data = yaml.safe_load((SPECS / "paper-k3000.yaml").read_text())
    data["tune"] = section
    with pytest.raises(SpecError) as info:
        spec_from_data(data)
    assert message in str(info.value)


def test_tuned_data_sets_nested_fields_and_keeps_the_rest():
    data = {"name": "x", "weights": {"external": 1.0}}
    tuned = tuned_data(data, {"weights.error.cutoff": 20.0, "weights.control": 0.02})
    assert tuned == {"name": "x", "weights": {"external": 1.0, "error": {"cutoff": 20.0},
                                              "control": 0.02}}  # fmt: skip
    assert data == {"name": "x", "weights": {"external": 1.0}}  # not changed in place


def test_parallel_jobs_run_every_trial_once(tmp_path):
    spec = write_spec(tmp_path, max_peak_force=15.0)
    result = tune(tmp_path, spec, "--trials", "8", "--jobs", "2")
    assert result.exit_code == 0, result.output
    doc = json.loads((tmp_path / "tuned" / "tune.json").read_text())
    assert [t["number"] for t in doc["trials"]] == list(range(8))
    assert doc["trials"][0]["knobs"] == pytest.approx(PAPER_WEIGHTS)
    assert doc["trials"][doc["best"]]["feasible"]


def test_trials_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    spec = write_spec(tmp_path, max_peak_force=15.0)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    ) as cluster:
        result = tune(tmp_path, spec, "--trials", "6", "--jobs", "2",
                      "--scheduler", cluster.scheduler_address)  # fmt: skip
    assert result.exit_code == 0, result.output
    doc = json.loads((tmp_path / "tuned" / "tune.json").read_text())
    assert [t["number"] for t in doc["trials"]] == list(range(6))
    assert all(t["failure"] is None for t in doc["trials"])
    bad = tune(tmp_path, spec, "--scheduler", "not an address", out="other")
    assert bad.exit_code == 2 and "expected an address such as" in " ".join(bad.output.split())


def test_spec_knobs_outside_the_ranges_are_not_claimed_as_a_trial(tmp_path):
    """front.png and tune.md name trial 0 the spec's own knobs only when it ran them."""
    data = yaml.safe_load((SPECS / "paper-k3000.yaml").read_text())
    data["tune"] = {"knobs": [{"field": "weights.control", "low": 0.01, "high": 0.03}]}
    path = tmp_path / "k.yaml"
    path.write_text(yaml.safe_dump(data))
    assert tune(tmp_path, str(path), "--trials", "3").exit_code == 0
    doc = json.loads((tmp_path / "tuned" / "tune.json").read_text())
    assert doc["own"] is None
    assert "outside the ranges: no trial ran them" in (tmp_path / "tuned" / "tune.md").read_text()
