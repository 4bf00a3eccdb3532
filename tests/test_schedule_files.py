"""schedule.json / schedule.md / schedule.h, and ``seahinf schedule``.

The compiled header closes the sampled SEA in C (exact ZOH transition, computation delay),
switched at random among the members every sample or interpolated along a random parameter
trajectory: bounded, and the forces of the Python simulation.
"""

from __future__ import annotations

import json
import re
import subprocess

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from sea_hinf.cli import app
from sea_hinf.outputs.c_header import c_array
from sea_hinf.outputs.schedule_files import FILES, render_schedule_header, schedule_document
from sea_hinf.sampled_plant import sample_sea
from sea_hinf.switching import (
    interpolated_controllers,
    member_controllers,
    run_schedule,
    simulate_sampled,
)
from tests.conftest import COMPILER, SPECS, compile_and_run, spec_with
from tests.test_schedule import FAST, schedule_of
from tests.test_switching import SAMPLED, sampled_of


def test_document_has_every_member_in_one_realization():
    schedule = schedule_of(FAST)
    document = schedule_document(schedule)
    assert document["parameter"] == "stiffness"
    assert [m["value"] for m in document["members"]] == list(FAST)
    assert np.array_equal(document["A"], schedule.A) and np.array_equal(document["B"], schedule.B)
    assert all(set(m) == {"value", "C", "D"} for m in document["members"])  # A, B once
    assert document["inputs"] == ["motor_position", "link_position", "u"]
    assert document["units"]["value"] == "N/m"
    assert json.loads(json.dumps(document)) == document


def compiled_loop(
    tmp_path, schedule, table: str, call: str, steps: int, force: float = 1.0
) -> np.ndarray:
    """Run the sampled SEA closed by the compiled header in C: ``call`` at sample ``k``.

    ``table`` declares what ``call`` reads (the member indices or parameter values).

    Returns per sample the force u and the controller state's squared norm. The SEA is the exact
    ZOH transition of :func:`sea_hinf.switching.sample_sea`, with the computation delay.
    """
    sea = sample_sea(schedule.spec, schedule.observer.measurements, schedule.sample_time,
                     schedule.delay)  # fmt: skip
    (tmp_path / "schedule.h").write_text(render_schedule_header(schedule))
    n, p, d = sea.Phi.shape[0], sea.Cy.shape[0], schedule.delay
    applied = "buffer[SEAHINF_SCHEDULE_DELAY - 1]" if d else "u"
    shift = (
        "for (int j = SEAHINF_SCHEDULE_DELAY - 1; j > 0; --j) { buffer[j] = buffer[j - 1]; }"
        " buffer[0] = u;"
        if d
        else ""
    )
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "schedule.h"\n'
        + c_array("Phi", sea.Phi, f"[{n}][{n}]")
        + c_array("Gamma", sea.Gamma, f"[{n}][2]")
        + c_array("Cy", sea.Cy, f"[{p}][{n}]")
        + table
        + "int main(void) {\n"
        f"    double x[SEAHINF_SCHEDULE_N] = {{0}}, xp[{n}] = {{0}}, y[{p}], u = 0.0;\n"
        f"    double buffer[{max(d, 1)}] = {{0}};\n"
        f"    for (int k = 0; k < {steps}; ++k) {{\n"
        f"        for (int i = 0; i < {p}; ++i) {{ y[i] = 0.0;"
        f" for (int j = 0; j < {n}; ++j) y[i] += Cy[i][j] * xp[j]; }}\n"
        f"        {call};\n"
        f"        double applied = {applied}, next[{n}], norm = 0.0;\n"
        f"        for (int i = 0; i < {n}; ++i) {{ next[i] = Gamma[i][0] * applied"
        f" + Gamma[i][1] * {force!r};"
        f" for (int j = 0; j < {n}; ++j) next[i] += Phi[i][j] * xp[j]; }}\n"
        f"        for (int i = 0; i < {n}; ++i) xp[i] = next[i];\n"
        f"        {shift}\n"
        "        for (int i = 0; i < SEAHINF_SCHEDULE_N; ++i) norm += x[i] * x[i];\n"
        '        printf("%.17g %.17g\\n", u, norm);\n'
        "    }\n"
        "    return 0;\n"
        "}\n"
    )
    out = compile_and_run(tmp_path / "main.c")
    return np.array([[float(v) for v in line.split()] for line in out.splitlines()])


STEPS = 1000  # 0.1 s at 10 kHz


@pytest.mark.skipif(COMPILER is None, reason="no C compiler (cc, gcc or clang) on PATH")
def test_compiled_header_switched_at_random_every_sample_stays_bounded(tmp_path):
    schedule = sampled_of(SAMPLED)
    indices = np.random.default_rng(1).integers(0, len(SAMPLED), STEPS)
    table = f"static const int members[{STEPS}] = {{{', '.join(str(i) for i in indices)}}};\n"
    run = compiled_loop(tmp_path, schedule, table, "seahinf_schedule_step(members[k], x, y, &u)",
                        STEPS)  # fmt: skip
    sea = sample_sea(schedule.spec, schedule.observer.measurements, schedule.sample_time,
                     schedule.delay)  # fmt: skip
    python = simulate_sampled(sea, member_controllers(schedule, indices), 1.0)
    assert np.allclose(run[:, 0], python.force, rtol=1e-7, atol=1e-9)
    assert np.max(np.abs(run[:, 0])) <= schedule.spec.sea.max_force
    assert np.all(np.isfinite(run)) and run[-1, 1] <= np.max(run[:, 1])


@pytest.mark.skipif(COMPILER is None, reason="no C compiler (cc, gcc or clang) on PATH")
def test_compiled_header_interpolates_like_python(tmp_path):
    schedule = sampled_of(SAMPLED)
    values = np.random.default_rng(3).uniform(0.5 * SAMPLED[0], 1.2 * SAMPLED[-1], 300)
    values[:3] = SAMPLED  # grid values give their members exactly
    table = c_array("values", values, f"[{len(values)}]")
    call = "seahinf_schedule_step_value(values[k], x, y, &u)"
    run = compiled_loop(tmp_path, schedule, table, call, len(values))
    sea = sample_sea(schedule.spec, schedule.observer.measurements, schedule.sample_time,
                     schedule.delay)  # fmt: skip
    python = simulate_sampled(sea, interpolated_controllers(schedule, values), 1.0)
    assert np.allclose(run[:, 0], python.force, rtol=1e-7, atol=1e-9)
    measurements = np.random.default_rng(4).normal(size=(len(values), 2)) * 1e-4
    forces = run_schedule(schedule, values, measurements)  # the header's recursion, open loop
    assert np.all(np.isfinite(forces))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ([], "give one range"),
        (["--stiffness", "300:3000:2", "--mass", "1:2:2"], "give one range"),
        (["--stiffness", "300:3000"], "expected START:STOP:N"),
        (["--stiffness", "3000:3000:2"], "must differ"),  # was a NaN header with exit 0
        (["--stiffness", "4500:300:3"], "strictly increasing"),
        (["--stiffness", "300:4500:17"], "at most 16 members"),  # 27 GB at 50 members
    ],
)
def test_cli_rejects_bad_ranges(args, message):
    result = CliRunner().invoke(app, ["schedule", str(SPECS / "paper-k3000.yaml"), *args])
    assert result.exit_code == 2
    assert message in result.output


def test_cli_writes_the_schedule_folder(tmp_path):
    out = tmp_path / "sched"
    result = CliRunner().invoke(
        app,
        ["schedule", str(SPECS / "paper-k3000.yaml"), "--stiffness", "300:3000:2",
         "--out", str(out)],
        catch_exceptions=False,
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert {p.name for p in out.iterdir()} >= set(FILES)
    document = json.loads((out / "schedule.json").read_text())
    assert [m["value"] for m in document["members"]] == [300.0, 3000.0]
    report = (out / "schedule.md").read_text()
    assert "ratio" in report and "| max_peak_force |" in report and "midpoint" in report
    assert "## Coupled stability of the members at the loop rate" in report
    assert "| 300 | **UNSTABLE** against" in report  # issue 29: stiff light walls at 10 kHz
    # issue 32: what schedule.h costs per sample, counted from the header's own arrays
    header = (out / "schedule.h").read_text()
    n = int(re.search(r"#define SEAHINF_SCHEDULE_N (\d+)", header).group(1))
    p = int(re.search(r"#define SEAHINF_SCHEDULE_P (\d+)", header).group(1))
    operations = n * (n + p + 1) + 2 * (n + p) + 2
    assert f"Cost of `schedule.h` per sample: {operations} multiply-adds" in report


def write_spec(tmp_path, **sections) -> str:
    """The paper k3000 spec with sections replaced, as a file."""
    data = spec_with(3000, **sections).model_dump(mode="json")
    path = tmp_path / "k.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


SCHEDULE_REFUSALS = [
    ({"requirements": {"passive": True}}, "requirements.passive: seahinf schedule does not"),
    ({"requirements": {"coupled_stable": True}}, "requirements.coupled_stable"),
    ({"synthesis": {"passive": True}}, "synthesis.passive: seahinf schedule designs"),
    ({"simulation": {"duration": 1e-5}}, "simulation.duration: 1e-05 s is under two samples"),
]


@pytest.mark.parametrize(("sections", "message"), SCHEDULE_REFUSALS)
def test_schedule_refuses_what_it_cannot_honour(tmp_path, sections, message):
    """Issue 28: schedule exited 0 with members that missed the spec's requirements or
    were not passive, and exit 3 on a step shorter than a sample."""
    spec = write_spec(tmp_path, **sections)
    result = CliRunner().invoke(app, ["schedule", spec, "--stiffness", "300:3000:2",
                                      "--out", str(tmp_path / "out")])  # fmt: skip
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert not (tmp_path / "out").exists()


def test_a_missed_requirement_fails_the_schedule(tmp_path):
    """Issue 28: with max_peak_force 0.5 N, synth exits 1 but schedule exited 0."""
    spec = write_spec(tmp_path, requirements={"max_peak_force": 0.5, "max_tracking_error": 1.0})
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["schedule", spec, "--stiffness", "300:3000:2", "--out",
                                      str(out)])  # fmt: skip
    assert result.exit_code == 1, result.output
    assert "requirement missed: max_peak_force" in result.output
    assert "max_tracking_error" not in result.output.split("requirement missed")[-1]
    assert "**MISSED**" in (out / "schedule.md").read_text()


@pytest.mark.skipif(COMPILER is None, reason="no C compiler (cc, gcc or clang) on PATH")
def test_every_argument_of_the_header_is_guarded(tmp_path):
    """Issue 28: a member index of -1, MEMBERS or INT_MAX read out of bounds (ASan), i + 1
    overflowed (UBSan), and a NaN value poisoned the state for good. Under both sanitizers,
    every bad argument gives a finite command and leaves the state finite."""
    schedule = sampled_of(SAMPLED)
    (tmp_path / "schedule.h").write_text(render_schedule_header(schedule))
    p = len(schedule.observer.measurements)
    (tmp_path / "main.c").write_text(
        "#include <limits.h>\n#include <math.h>\n#include <stdio.h>\n"
        '#include "schedule.h"\n'
        "int main(void) {\n"
        f"    double x[SEAHINF_SCHEDULE_N] = {{0}}, y[{p}] = {{1e-4}}, u = 0.0;\n"
        "    const int members[] = {-1, SEAHINF_SCHEDULE_MEMBERS, INT_MAX, INT_MIN};\n"
        "    const double values[] = {NAN, INFINITY, -INFINITY, -1.0, 0.0, 1e300};\n"
        "    for (int k = 0; k < 4; ++k) {\n"
        "        seahinf_schedule_step(members[k], x, y, &u);\n"
        '        printf("%d\\n", isfinite(u) != 0);\n'
        "    }\n"
        "    for (int k = 0; k < 6; ++k) {\n"
        "        seahinf_schedule_step_value(values[k], x, y, &u);\n"
        '        printf("%d\\n", isfinite(u) != 0);\n'
        "    }\n"
        "    double norm = 0.0;\n"
        "    for (int i = 0; i < SEAHINF_SCHEDULE_N; ++i) norm += x[i] * x[i];\n"
        '    printf("%d\\n", isfinite(norm) != 0);\n'
        "    return 0;\n"
        "}\n"
    )
    exe = tmp_path / "main"
    flags = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-g",
             "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]  # fmt: skip
    subprocess.run([COMPILER, *flags, "-o", str(exe), str(tmp_path / "main.c"), "-lm"],
                   check=True, capture_output=True)  # fmt: skip
    done = subprocess.run([str(exe)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["1"] * 11


def test_a_step_cut_at_the_sample_cap_says_so(tmp_path, monkeypatch):
    """Issue 28: the schedule's step is capped (memory); schedule.md says when it cut one."""
    from sea_hinf import pipeline

    monkeypatch.setattr(pipeline, "MAX_STEPS", 500)  # 50 ms of the 0.3 s at 10 kHz
    out = tmp_path / "sched"
    result = CliRunner().invoke(app, ["schedule", str(SPECS / "paper-k3000.yaml"),
                                      "--stiffness", "300:3000:2", "--out", str(out)])  # fmt: skip
    assert result.exit_code in (0, 1), result.output
    assert (
        "simulated 0.05 s of the spec's 0.3 s: cut at the sample cap"
        in (out / "schedule.md").read_text()
    )
