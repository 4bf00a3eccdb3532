"""Requirement checks: each limit compared with what the design measured, pass and fail."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from sea_hinf.analysis.passivity import assess_passivity
from sea_hinf.analysis.timing import required_loop_rate
from sea_hinf.errors import SpecError
from sea_hinf.loading import spec_from_data
from sea_hinf.outputs.report import build_report, render_markdown, requirements_markdown
from sea_hinf.requirements import Check, CheckKind, check_requirements, missed_requirements
from sea_hinf.results import Design
from tests.conftest import paper_design, paper_spec, spec_with

MEASURED = {
    "max_gamma": lambda d: d.synthesis.norm,
    "max_tracking_error": lambda d: d.evaluation.metrics.max_tracking_error,
    "max_overshoot": lambda d: d.evaluation.metrics.overshoot,
    "max_settling_time": lambda d: d.evaluation.metrics.settling_time,
    "max_peak_force": lambda d: d.evaluation.metrics.peak_force,
}


def judge(design: Design) -> tuple[Check, ...]:
    """The design's checks against its spec's requirements."""
    return check_requirements(
        design.spec, design.controller, design.norm, design.evaluation, design.analysis
    )


def with_requirements(design: Design, **requirements) -> Design:
    """The same design judged against other requirements (no new synthesis)."""
    judged = replace(design, spec=spec_with(300, requirements=requirements))
    return replace(judged, checks=judge(judged))


@pytest.mark.parametrize("name", list(MEASURED))
@pytest.mark.parametrize(("factor", "passes"), [(2.0, True), (0.5, False)])
def test_limit_above_measured_passes_below_fails(name, factor, passes):
    base = paper_design(300)
    measured = MEASURED[name](base)
    assert measured > 0
    checks = judge(with_requirements(base, **{name: measured * factor}))
    check = next(c for c in checks if c.name == name)
    assert check.measured == measured
    assert check.limit == pytest.approx(measured * factor)
    assert check.passed is passes
    assert (check in missed_requirements(checks)) is not passes


def test_peak_force_is_checked_against_max_force_by_default():
    design = paper_design(300)
    assert [c.name for c in design.checks] == ["max_peak_force"]
    check = design.checks[0]
    assert check.limit == design.spec.sea.max_force
    assert check.passed and check.measured == design.evaluation.metrics.peak_force


def test_a_step_that_never_settles_misses_a_settling_limit():
    base = with_requirements(paper_design(300), max_settling_time=10.0)
    metrics = replace(base.evaluation.metrics, settling_time=None)
    unsettled = replace(base, evaluation=replace(base.evaluation, metrics=metrics))
    check = next(c for c in judge(unsettled) if c.name == "max_settling_time")
    assert check.measured is None and not check.passed
    assert check.describe() == "max_settling_time: none (limit 10 s)"


def test_passivity_requirement_follows_the_positive_real_test():
    design = with_requirements(paper_design(300), passive=True)
    check = next(c for c in judge(design) if c.name == "passive")
    result = assess_passivity(design.evaluation.loop)
    assert check.passed is result.passive is (result.stable and result.min_real >= 0)
    assert f"min Re Y(jw) = {result.min_real:.3g}" in check.describe()


@pytest.mark.parametrize(("share", "passes"), [(10.0, True), (0.003, False)])
def test_sample_rate_requirement_needs_a_stable_sampled_loop(share, passes):
    """Ten times the rate the fastest pole asks for works; a few hundredth of it does not."""
    base = paper_design(300)
    rate = share * required_loop_rate(base.controller.poles())
    check = next(
        c
        for c in with_requirements(base, min_sample_rate=rate).checks
        if c.name == "min_sample_rate"
    )
    assert check.passed is passes is (check.measured < 1.0)
    assert f"sampled at {rate:g} Hz" in check.describe()


@pytest.mark.parametrize(
    ("check", "text"),
    [
        (Check("max_peak_force", 9.829, 5.0, "N", False), "max_peak_force: 9.829 N > limit 5 N"),
        (Check("max_overshoot", 0.01, 0.05, "1", True), "max_overshoot: 0.01 <= limit 0.05"),
        (Check("min_sample_rate", 1.2, 1.0, "1", False, detail="spectral radius"),
         "min_sample_rate: 1.2 > limit 1 (spectral radius)"),
        (Check("rate", 900.0, 1000.0, "Hz", False, upper=False), "rate: 900 Hz < limit 1000 Hz"),
        (Check("passive", False, True, "", False, kind=CheckKind.PROPERTY),
         "passive: no (required: yes)"),
        (Check("min_phase_margin", float("inf"), 45.0, "deg", True, upper=False),
         "min_phase_margin: infinite (limit 45 deg)"),
    ],
)  # fmt: skip
def test_describe_says_measured_limit_and_direction(check, text):
    assert check.describe() == text


def test_an_infinite_margin_is_json_and_reads_infinite():
    """A loop with no gain crossover has an infinite phase margin: report.json held
    ``Infinity`` (not JSON) and report.md "inf deg" (found by random specs)."""
    check = Check("min_phase_margin", float("inf"), 20.0, "deg", True, upper=False)
    doc = check.as_dict()
    assert json.loads(json.dumps(doc, allow_nan=False))["measured"] is None
    assert doc["unbounded"] and not Check("x", 3.0, 1.0, "1", True).as_dict()["unbounded"]
    table = "\n".join(requirements_markdown({"met": True, "checks": [doc]}))
    assert "| min_phase_margin | infinite | 20 deg | pass |" in table


@pytest.mark.parametrize(
    ("requirements", "message"),
    [
        ({"max_overshoot": -0.1}, "requirements.max_overshoot: must be >= 0, got -0.1"),
        ({"max_gamma": 0}, "requirements.max_gamma: must be > 0, got 0"),
        ({"max_peak_force": "lots"}, "requirements.max_peak_force: expected a number, got 'lots'"),
        ({"max_overshot": 0.1}, "requirements.max_overshot: unknown key; did you mean "
                                "'max_overshoot'?"),
        ({"min_sample_rate": float("inf")}, "requirements.min_sample_rate: must be a finite "
                                            "number"),
    ],
)  # fmt: skip
def test_bad_requirements_are_spec_errors(requirements, message):
    data = paper_spec(300).model_dump(exclude={"requirements"})
    with pytest.raises(SpecError) as info:
        spec_from_data({**data, "requirements": requirements})
    assert message in str(info.value)


def test_report_lists_every_check_and_the_verdict():
    strict = with_requirements(paper_design(300), max_tracking_error=1e-4, max_overshoot=1.0)
    report = build_report(strict)
    assert report["requirements"]["met"] is False
    names = [(c["name"], c["passed"]) for c in report["requirements"]["checks"]]
    assert names == [("max_tracking_error", False), ("max_overshoot", True),
                     ("max_peak_force", True)]  # fmt: skip
    markdown = render_markdown(report)
    assert "## Requirements" in markdown and "Verdict: **MISSED**" in markdown
    assert "| max_tracking_error |" in markdown and "**FAIL**" in markdown


@pytest.mark.parametrize(
    ("name", "measured"),
    [  # the loop broken at the motor force, an independent check of each figure below
        ("min_gain_margin", lambda m: min(m.gain_margin_db, -m.lower_gain_margin_db)),
        ("min_phase_margin", lambda m: abs(m.phase_margin)),
        ("min_delay_margin", lambda m: m.delay_margin),
    ],
)
@pytest.mark.parametrize(("factor", "passes"), [(0.5, True), (2.0, False)])
def test_margin_requirements_are_lower_limits(name, measured, factor, passes):
    """Issue 26: margins as requirements (a design with 0.25 dB was sold as verified)."""
    base = paper_design(3000)
    value = measured(base.analysis.safety.margins)
    assert value > 0
    judged = replace(base, spec=spec_with(3000, requirements={name: value * factor}))
    check = next(c for c in judge(judged) if c.name == name)
    assert check.measured == pytest.approx(value) and check.passed is passes
    assert check.upper is False


def test_the_paper_k3000_design_misses_a_45_degree_phase_margin():
    """40.4 degrees (README); the requirement names it."""
    base = paper_design(3000)
    judged = replace(base, spec=spec_with(3000, requirements={"min_phase_margin": 45}))
    (check,) = [c for c in judge(judged) if c.name == "min_phase_margin"]
    assert not check.passed and check.describe().startswith("min_phase_margin: 40.4")


@pytest.mark.parametrize("name", ["max_peak_force", "max_tracking_error"])
def test_step_limits_are_held_on_the_loop_that_runs(name):
    """Issue 32: with a control rate the peak-force limit was checked on the continuous loop
    only (99.85 N passed a 100 N limit while the loop that runs peaked at 107 N). A limit
    between the two figures now fails, and the check says both."""
    from sea_hinf import pipeline

    implementation = {"control_rate_hz": 1000, "computation_delay": 1}
    plain = pipeline.design(spec_with(3000, implementation=implementation))
    running = dict(plain.routes)["discretized"]
    continuous = MEASURED[name](plain)
    sampled = running.peak_force if name == "max_peak_force" else running.max_tracking_error
    assert sampled > 1.05 * continuous  # measured: 8.42 against 7.32 N, 11.9 against 6.5 %
    limit = (continuous + sampled) / 2
    spec = spec_with(3000, implementation=implementation, requirements={name: limit})
    checks = check_requirements(spec, plain.controller, plain.norm, plain.evaluation,
                                plain.analysis, running=running)  # fmt: skip
    check = next(c for c in checks if c.name == name)
    assert not check.passed and check.measured == pytest.approx(sampled)
    assert "the loop that runs, at 1 kHz with 1 sample(s) of delay" in check.detail
    without = check_requirements(spec, plain.controller, plain.norm, plain.evaluation,
                                 plain.analysis)  # fmt: skip
    assert next(c for c in without if c.name == name).passed  # the continuous loop alone


@pytest.mark.parametrize("design_route", ["sampled", "discretize"])
def test_force_noise_requirement_is_held_on_the_loop_that_runs(design_route, tmp_path):
    """Issue 32: 3.5 to 62 N of encoder force noise went by without a word. The new
    requirement bounds it (on the controller that runs, with its delay) and the report warns
    above a tenth of max_force."""
    from sea_hinf import pipeline
    from sea_hinf.analysis.sampled_loop import assess_encoder_noise
    from sea_hinf.sampled_plant import as_sampled

    implementation = {"control_rate_hz": 1000, "design": design_route, "computation_delay": 1,
                      "encoder_resolution": 1e-5}  # fmt: skip
    result = pipeline.design(spec_with(3000, implementation=implementation,
                                       requirements={"max_force_noise_rms": 1.0}))  # fmt: skip
    check = next(c for c in result.checks if c.name == "max_force_noise_rms")
    rms = result.encoder_noise.rms_force
    assert rms > 0.1 * result.spec.sea.max_force and check.measured == rms and not check.passed
    if design_route == "discretize":  # the discretized controller, with the spec's delay
        discrete = result.analysis.sampling.controller
        again = assess_encoder_noise(result.spec, as_sampled(discrete.as_lti(), 1e-3), 1)
        assert again.rms_force == pytest.approx(rms, rel=1e-9)
    folder = pipeline.write_design(result, tmp_path, plots=False)
    assert (
        "**Warning**: the encoders' quantization alone moves the motor force"
        in (folder / "report.md").read_text()
    )


@pytest.mark.parametrize(
    ("implementation", "message"),
    [
        ({}, "requirements.max_force_noise_rms: needs implementation.encoder_resolution and "
             "implementation.control_rate_hz"),
        ({"encoder_resolution": 1e-6}, "needs implementation.encoder_resolution"),
        ({"control_rate_hz": 1000}, "needs implementation.encoder_resolution"),
    ],
)  # fmt: skip
def test_force_noise_requirement_needs_encoders_and_a_rate(implementation, message):
    data = paper_spec(3000).model_dump(exclude_unset=True)
    data["implementation"] = implementation
    data["requirements"] = {"max_force_noise_rms": 1.0}
    with pytest.raises(SpecError, match=message):
        spec_from_data(data)
