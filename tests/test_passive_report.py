"""``synthesis.passive`` end to end: ``seahinf synth`` delivers the passive design.

One CLI run on ``specs/k300-passive.yaml`` (a passive design takes a few seconds) is shared
by the tests; its controller is checked independently of the report, from controller.json.
"""

from __future__ import annotations

import json
import re
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

from sea_hinf import pipeline, safe_route
from sea_hinf.analysis.coupled import assess_coupled_stability
from sea_hinf.analysis.passivity import assess_passivity
from sea_hinf.analysis.safety import environment_class
from sea_hinf.cli import app
from sea_hinf.errors import InfeasibleError
from sea_hinf.loading import load_spec
from sea_hinf.loop import evaluate_controller
from sea_hinf.lti import Lti
from sea_hinf.outputs.passive_report import delivered_name, delivered_role
from tests.conftest import SPECS, k300_passive

runner = CliRunner()
SPEC = SPECS / "k300-passive.yaml"


@pytest.fixture(scope="module")
def passive_out(tmp_path_factory):
    """The folder ``seahinf synth specs/k300-passive.yaml --no-plots`` wrote, and its output
    (the plots take most of the time; compare's tests check the passive traces). The passive
    design is the session's cached one of the same spec (``tests.conftest.k300_passive``:
    computed once for this module, compare's and sweep's tests); the rest of synth runs."""

    designed = k300_passive()  # before design_safe is replaced by its cache

    def cached(spec):
        assert spec == load_spec(SPEC)
        return designed

    out = tmp_path_factory.mktemp("passive")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(pipeline, "design_safe", cached)
        result = runner.invoke(app, ["synth", str(SPEC), "--out", str(out), "--no-plots"])
    assert result.exit_code == 0, result.output
    return out / "k300-passive", result.output


def read_controller(folder) -> Lti:
    """The controller as controller.json gives it (u = K y)."""
    data = json.loads((folder / "controller.json").read_text())
    matrices = {key: np.array(data[key], dtype=float) for key in "ABCD"}
    inputs = tuple(f"y_{name}" for name in data["inputs"])
    return Lti(**matrices, inputs=inputs, outputs=tuple(data["outputs"]))


def test_synth_writes_the_passive_controller(passive_out):
    folder, output = passive_out
    for name in ("controller.json", "controller.h", "report.json", "report.md", "report.html"):
        assert (folder / name).is_file(), name
    assert "delivered passive design" in output


def test_report_verdicts_are_the_exact_tests_of_the_written_controller(passive_out):
    """The analyses take the design's last-round verdicts rather than run them again: they
    must be what the exact tests say of the controller in controller.json, run here."""
    folder, _ = passive_out
    spec = load_spec(SPEC)
    loop = evaluate_controller(spec, read_controller(folder)).loop
    report = json.loads((folder / "report.json").read_text())
    passivity = assess_passivity(loop)
    written = report["analysis"]["passivity"]["hinf"]
    assert written["passive"] is passivity.passive is True
    assert written["crossings"] == pytest.approx(passivity.crossings, rel=1e-9)
    coupled = assess_coupled_stability(loop, environment_class(spec.environment))
    section = report["coupled_stability"]
    assert section["stable"] is coupled.stable is True
    assert section["growth_rate"] == pytest.approx(coupled.growth_rate, rel=1e-6, abs=1e-12)
    walls = [line["stiffest_wall_undamped"] or np.inf for line in section["boundary"]]  # null: inf
    assert walls == pytest.approx(list(coupled.limits()[:, 0]), rel=1e-9)


def test_controller_json_is_passive_independently_of_the_report(passive_out):
    """The file's controller closed around the SEA: exact positive-real test, and its step
    is the one the report gives (so the file holds the delivered controller)."""
    folder, _ = passive_out
    spec = load_spec(SPEC)
    controller = read_controller(folder)
    evaluation = evaluate_controller(spec, controller)
    assert evaluation.loop.is_stable()
    assert assess_passivity(evaluation.loop).passive
    report = json.loads((folder / "report.json").read_text())
    assert report["controller"]["order"] == controller.order
    step = report["step"]["max_tracking_error"]
    assert evaluation.metrics.max_tracking_error == pytest.approx(step, rel=1e-6)


def test_report_prices_passivity(passive_out):
    folder, _ = passive_out
    report = json.loads((folder / "report.json").read_text())
    passive = report["passive"]
    assert passive["verified"] and passive["positive_real"] and passive["coupled_stable"]
    assert passive["mode"] == "passive" and passive["rounds"] >= 1
    price = passive["price"]
    # The unconstrained optimum is the least weighted norm: passivity can only cost.
    assert price["unconstrained"]["weighted_norm"] <= price["passive"]["weighted_norm"]
    checks = {check["name"]: check for check in report["requirements"]["checks"]}
    assert checks["max_gamma"]["measured"] == price["passive"]["weighted_norm"]  # delivered
    assert checks["coupled_stable"]["passed"] and "passive" not in checks
    # positive real as a continuous controller; as it runs (50 kHz, one sample late), not
    at_rate = report["passivity_at_rate"]["hinf"]
    assert not at_rate["passive"] and at_rate["min_real"] == pytest.approx(-1.6e-6, rel=0.02)
    assert report["requirements"]["met"]
    assert price["unconstrained"]["weighted_norm"] == report["verification"]["norm"]
    assert "passive_timing" not in report  # report.json holds no timings
    markdown = (folder / "report.md").read_text()
    assert "## Price of passivity" in markdown and "## Passive design (delivered)" in markdown
    assert "| time: solver / whole design |" in markdown
    seconds = re.search(r"/ ([\d.]+) s \(([\d.]+) s a round\) \|", markdown)  # issue 30
    assert float(seconds.group(2)) == pytest.approx(float(seconds.group(1)) / passive["rounds"],
                                                    abs=0.01)  # fmt: skip


def test_no_reader_calls_the_delivered_passive_controller_h_infinity(passive_out):
    """Every section about the delivered controller (coupled stability, margins, passivity,
    the C header, the CLI line) names it passive; H-infinity is only the unconstrained
    optimum (its Verification section and the price-of-passivity column)."""
    folder, output = passive_out
    markdown = (folder / "report.md").read_text()
    head, rest = markdown.split("## Verification (unconstrained H-infinity optimum)")
    rest = rest[rest.index("\n## ") :]  # the Verification section is the optimum's
    assert "H-infinity" not in head + rest.replace("unconstrained H-infinity", "")
    assert "- passive design: **stable** against the whole class" in rest
    assert "| passive design | " in rest  # the margins row
    assert "- passive design: **passive** (Re Y(jw) >= 0" in rest
    assert "| environment mass (kg) | passive design, undamped | passive design, 100 N" in rest
    report = json.loads((folder / "report.json").read_text())
    assert report["delivered"] == "passive design"
    header = (folder / "controller.h").read_text()
    assert "Discrete impedance controller (passive design)" in header
    assert "H-infinity" not in header
    assert "delivered passive design" in output


def test_failed_passive_design_exits_1_with_reason(tmp_path, monkeypatch):
    """A passive design that finds nothing is a design failure: exit 1, reason and hint."""

    def infeasible(spec, mode, objective):
        raise InfeasibleError("the convex design problem was not solved", "widen the basis")

    monkeypatch.setattr(safe_route, "design_passive", infeasible)
    result = runner.invoke(app, ["synth", str(SPEC), "--out", str(tmp_path)])
    assert result.exit_code == 1, result.output
    assert "no passive controller found (synthesis.passive: true, passive_objective: weighted)" \
        in result.output  # fmt: skip
    assert "try synthesis.passive_objective: step" in result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "k300-passive").exists()


MODES = [
    # (synthesis fields, mode and objective asked of design_passive, the message's start)
    ({"passive": True}, ("passive", "step"),
     "no passive controller found (synthesis.passive: true, passive_objective: step)"),
    ({"passive": "environment", "passive_objective": "weighted"}, ("coupled", "weighted"),
     "no coupled controller found (synthesis.passive: environment, passive_objective: weighted)"),
]  # fmt: skip


@pytest.mark.parametrize(("fields", "asked", "message"), MODES)
def test_spec_settings_choose_the_mode_and_objective(monkeypatch, fields, asked, message):
    """synthesis.passive / passive_objective reach design_passive; its failure names them."""
    calls = []

    def infeasible(spec, mode, objective):
        calls.append((mode, objective))
        raise InfeasibleError("not solved", "widen the basis")

    monkeypatch.setattr(safe_route, "design_passive", infeasible)
    spec = load_spec(SPECS / "paper-k300.yaml")
    spec = spec.model_copy(update={"synthesis": spec.synthesis.model_copy(update=fields)})
    with pytest.raises(InfeasibleError) as caught:
        safe_route.design_safe(spec)
    assert calls == [asked]
    assert caught.value.message == f"{message}: not solved"
    other = "weighted" if asked[1] == "step" else "step"
    assert f"try synthesis.passive_objective: {other}" in caught.value.hint
    assert ("synthesis.passive: environment" in caught.value.hint) == (asked[0] == "passive")


NAMES = [
    # (the design's passive part, what every reader calls the delivered controller)
    (None, "H-infinity"),
    (SimpleNamespace(mode="passive"), "passive design"),
    (SimpleNamespace(mode="coupled"), "coupled-stable design"),
]


@pytest.mark.parametrize(("passive", "name"), NAMES)
def test_delivered_controller_is_named_by_its_mode(passive, name):
    design = SimpleNamespace(passive=passive)
    assert delivered_name(design) == name
    assert delivered_role(design) == ("hinf" if passive is None else "passive")
