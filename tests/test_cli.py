"""The CLI end to end: files written, exit codes, messages without tracebacks."""

from __future__ import annotations

import itertools
import json
import re

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from sea_hinf.cli import app
from tests.conftest import ROOT, SPECS

runner = CliRunner()
SYNTH = pytest.mark.xdist_group("cli-synth")
"""The tests that read :func:`synth_out`: on one xdist worker, so that it runs once."""


def invoke(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


@pytest.fixture(scope="module")
def synth_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    result = invoke("synth", str(SPECS / "paper-k3000.yaml"), "--out", str(out))
    assert result.exit_code == 0, result.output
    return out / "paper-k3000", result


@SYNTH
def test_synth_writes_every_file(synth_out):
    folder, result = synth_out
    names = {p.name for p in folder.iterdir()}
    assert names == {
        ".seahinf.json",  # the marker: seahinf wrote this folder
        "controller.json", "controller.npz", "controller.mat", "report.json", "report.md",
        "report.html", "step.png", "force.png", "impedance.png", "sigma.png",
        "passivity.png", "saturation.png", "coupled.png",  # analyses beyond the paper, always
    }  # fmt: skip
    assert "paper-k3000: gamma" in result.output


@SYNTH
def test_report_says_what_was_verified(synth_out):
    folder, _ = synth_out
    report = json.loads((folder / "report.json").read_text())
    ver, syn = report["verification"], report["synthesis"]
    assert ver["closed_loop_stable"] and ver["norm_within_gamma"]
    assert syn["gamma_lower"] <= syn["gamma_upper"] <= syn["gamma_design"]
    assert ver["norm"] <= syn["gamma_design"]
    assert report["plant"]["sensor_noise"] == [1e-6, 1e-6]
    assert report["controller"]["required_loop_rate"] > 0
    assert report["spec"]["weights"]["control"] == pytest.approx(1 / 22)
    md = (folder / "report.md").read_text()
    assert "![" in md and "(step.png)" in md and "Verdict: **verified**" in md


@SYNTH
def test_controller_files_agree(synth_out):
    folder, _ = synth_out
    doc = json.loads((folder / "controller.json").read_text())
    npz = np.load(folder / "controller.npz")
    for key in "ABCD":
        np.testing.assert_array_equal(np.array(doc[key]), npz[key])
    assert doc["inputs"] == ["motor_position", "link_position"]
    assert doc["outputs"] == ["u"]
    assert "u = K y" in doc["sign_convention"]


@SYNTH
def test_reports_are_deterministic(synth_out, tmp_path):
    folder, _ = synth_out
    assert invoke("synth", str(SPECS / "paper-k3000.yaml"), "--out", str(tmp_path)).exit_code == 0
    for name in ("report.json", "controller.json"):
        assert (tmp_path / "paper-k3000" / name).read_bytes() == (folder / name).read_bytes()


@SYNTH
def test_batch_writes_what_synth_writes(synth_out, tmp_path):
    folder, _ = synth_out
    result = invoke("batch", str(SPECS / "paper-k3000.yaml"), "--out", str(tmp_path))
    assert result.exit_code == 0, result.output
    batch = tmp_path / "paper-k3000"
    assert sorted(p.name for p in batch.iterdir()) == sorted(p.name for p in folder.iterdir())
    for name in ("controller.json", "report.json"):
        assert (batch / name).read_bytes() == (folder / name).read_bytes()


def test_bad_spec_exit_2_no_traceback_nothing_written(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((SPECS / "paper-k300.yaml").read_text().replace("link_mass", "link_mas"))
    out = tmp_path / "out"
    result = invoke("synth", str(bad), "--out", str(out))
    assert result.exit_code == 2
    assert "bad.yaml:8: actuator.link_mas: unknown key; did you mean 'link_mass'?" in result.output
    assert "Traceback" not in result.output
    assert not out.exists()


def test_design_failure_exit_1(tmp_path):
    spec = tmp_path / "blind.yaml"
    spec.write_text(
        (SPECS / "paper-k300.yaml")
        .read_text()
        .replace("sense: [1, 0, 1, 0]", "sense: [link_velocity]")
    )
    result = invoke("synth", str(spec), "--out", str(tmp_path / "out"))
    assert result.exit_code == 1
    assert "design failed" in result.output and "hint:" in result.output
    assert not (tmp_path / "out" / "paper-k300").exists()


def test_missing_file_exit_2(tmp_path):
    result = invoke("synth", str(tmp_path / "nope.yaml"), "--out", str(tmp_path))
    assert result.exit_code == 2
    assert "nope.yaml: no such file" in result.output


def test_version():
    result = invoke("--version")
    assert result.exit_code == 0 and result.output.startswith("seahinf ")


def test_readme_commands_keep_each_others_results(tmp_path, monkeypatch):
    """synth, compare, sweep and batch with their default folders, one after another."""
    monkeypatch.chdir(tmp_path)
    spec = str(SPECS / "paper-k300.yaml")
    steps = [
        (["synth", spec, "--no-plots"], "out/paper-k300/report.json"),
        (["compare", spec, "--no-plots"], "out/compare/comparison.md"),
        (["sweep", spec, "--stiffness", "300:300:1"], "out/paper-k300-sweep/sweep.json"),
        (["batch", spec, "--no-plots", "--jobs", "1"], "out/batch/summary.json"),
    ]
    for args, written in steps:
        result = invoke(*args)
        assert result.exit_code == 0, result.output
        assert (tmp_path / written).is_file(), written
        assert "1 cases" not in result.output and ("of 1 case into" in result.output) is (
            args[0] == "compare"
        )  # issue 32
    for _, written in steps:  # every command's result is still there
        assert (tmp_path / written).is_file(), written
    assert not list((tmp_path / "out" / "paper-k300").glob("*.png"))  # --no-plots


COMMANDS = ("synth", "validate", "init", "schema", "compare", "batch", "sweep", "schedule", "tune")


@pytest.mark.parametrize("command", COMMANDS)
def test_help_reads_at_80_columns(command, monkeypatch):
    monkeypatch.setenv("COLUMNS", "80")
    result = runner.invoke(app, [command, "-h"], catch_exceptions=False, terminal_width=80)
    assert result.exit_code == 0 and "Usage:" in result.output
    assert max(map(len, result.output.splitlines())) <= 80
    options = [line for line in result.output.splitlines() if "│ --" in line]
    for jargon in ("<bool>", "list[", "range", "[x>=", "<int", "<float", "<path>", "<str>"):
        # typer 0.29 shows its own --help as <bool> and arguments' types: not ours to name
        assert not [line for line in options if jargon in line and "--help" not in line], jargon
    prose = [line.strip() for line in result.output.splitlines() if line and line[1:2] != "│"]
    for before, after in itertools.pairwise(prose):  # no line of prose ends early
        if before and after and after[0].islower() and not before.endswith(("-", ":")):
            assert len(before) > 50, (before, after)


BOOLEAN_VALUE_CASES = [
    (["validate", "--debug", "true"], "true: no such file; on/off options take no value"),
    (["synth", "--no-plots", "yes"], "yes: no such file; on/off options take no value"),
]


@pytest.mark.parametrize(("args", "message"), BOOLEAN_VALUE_CASES)
def test_a_value_after_a_flag_is_explained_without_traceback(args, message):
    result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 2
    words = " ".join(result.output.replace("│", " ").split())
    assert message in words and "Traceback" not in result.output


def test_compare_jobs_forks_and_reports_each_case(tmp_path):
    specs = [str(SPECS / "paper-k300.yaml"), str(SPECS / "paper-k3000.yaml")]
    out = tmp_path / "c"
    result = invoke("compare", *specs, "--jobs", "2", "--no-plots", "--out", str(out))
    assert result.exit_code == 0, result.output
    assert "[1/2," in result.output and "[2/2," in result.output
    assert not list(out.rglob("*.png"))
    assert "<table>" in (out / "comparison.html").read_text()
    serial = tmp_path / "s"
    assert invoke("compare", *specs, "--no-plots", "--out", str(serial)).exit_code == 0
    assert (out / "comparison.json").read_bytes() == (serial / "comparison.json").read_bytes()


@pytest.mark.parametrize(("asked", "threads"), [(None, 1), ("2", 2)])
def test_the_command_starts_openblas_on_one_thread_unless_told(asked, threads):
    """BLAS runs on one thread in every design; a pool of idle threads only spins."""
    import os
    import subprocess
    import sys

    code = (
        "import sea_hinf.cli, numpy, threadpoolctl; "
        "print(max(i['num_threads'] for i in threadpoolctl.threadpool_info()))"
    )
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if asked:
        env["OPENBLAS_NUM_THREADS"] = asked
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert done.stdout.strip() == str(threads), done.stderr


def test_a_command_leaves_the_garbage_collector_as_it_found_it():
    """The command freezes the imports' objects while it runs, and unfreezes them after."""
    import gc

    result = runner.invoke(app, ["validate", str(SPECS / "paper-k3000.yaml")])
    assert result.exit_code == 0, result.output
    assert gc.get_freeze_count() == 0


@pytest.mark.parametrize(
    ("args", "code", "stream", "text"),
    [
        (["--version"], 0, "stdout", "seahinf "),
        (["validate", "BAD"], 2, "stderr", "spring_stifness"),
    ],
)
def test_the_console_entry_point_keeps_exit_codes_and_output(tmp_path, args, code, stream, text):
    """``main`` (the installed ``seahinf``) freezes what is left for a cheap teardown: the
    exit code and every line written must come through unchanged."""
    import subprocess
    import sys

    bad = tmp_path / "bad.yaml"
    data = yaml.safe_load((SPECS / "paper-k3000.yaml").read_text())
    data["actuator"]["spring_stifness"] = data["actuator"].pop("spring_stiffness")
    bad.write_text(yaml.safe_dump(data))
    argv = [str(bad) if a == "BAD" else a for a in args]
    script = f"import sys; from sea_hinf.cli import main; sys.argv = ['seahinf', *{argv!r}]; main()"
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert done.returncode == code, done.stderr
    assert text in getattr(done, stream)


CHECKED_BEFORE_DESIGNING = [
    # (arguments after the spec, what is in the way, expected message): issue 28 item 12
    (["schedule", "--stiffness", "300:3000:2", "--force"], "schedule.h",
     "schedule.h: exists and was not written by seahinf"),
    (["sweep", "--stiffness", "1000:3000:2", "--force"], "sweep.md",
     "sweep.md: exists and was not written by seahinf"),
]  # fmt: skip


@pytest.mark.parametrize(("arguments", "mine", "message"), CHECKED_BEFORE_DESIGNING)
def test_a_users_file_in_the_way_stops_before_designing(tmp_path, arguments, mine, message):
    out = tmp_path / "out"
    out.mkdir()
    (out / mine).write_text("mine")
    command, *rest = arguments
    spec = str(ROOT / "specs" / "paper-k3000.yaml")
    result = CliRunner().invoke(app, [command, spec, *rest, "--out", str(out)])
    assert result.exit_code == 2 and message in result.output
    assert (out / mine).read_text() == "mine" and sorted(p.name for p in out.iterdir()) == [mine]


def test_compare_refuses_a_spec_named_like_its_files(tmp_path):
    path = tmp_path / "spec.yaml"
    text = (ROOT / "specs" / "paper-k3000.yaml").read_text()
    path.write_text(text.replace("name: paper-k3000", "name: comparison.json"))
    result = CliRunner().invoke(app, ["compare", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2 and "is the name of a file compare writes" in result.output
    assert not (tmp_path / "out").exists()


def test_sweep_refuses_a_nan_bound():
    spec = str(ROOT / "specs" / "paper-k3000.yaml")
    result = CliRunner().invoke(app, ["sweep", spec, "--stiffness", "1000:3000:2",
                                      "--max-error", "nan"])  # fmt: skip
    assert result.exit_code == 2 and "must be a finite number" in result.output


def test_a_tiny_gear_ratio_prints_no_warning(tmp_path):
    """Issue 28: gear_ratio 1e-6 printed scipy's overflow warnings (an unstable controller
    held open loop in the clipped step overflows: the result says so, numpy need not).

    On OpenBLAS's SkylakeX kernels (forced) SB10FD refuses this spec at every gamma, so the
    design fails with its typed error instead: a verdict, not a warning, so that passes too.
    """
    import warnings

    from sea_hinf.errors import InfeasibleError
    from sea_hinf.loading import parse_spec
    from sea_hinf.pipeline import design

    text = (ROOT / "specs" / "rotary-harmonic-drive.yaml").read_text()
    spec = parse_spec(re.sub(r"gear_ratio: [0-9.e+-]+", "gear_ratio: 1.0e-6", text))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            design(spec)
        except InfeasibleError as error:
            assert "no controller achieves" in str(error)


SPEC_K3000 = str(SPECS / "paper-k3000.yaml")
REAL_PROCESS = [
    # (arguments, exit code, in the message): issue 28's CLI promises, through `python -m`
    (["schedule", SPEC_K3000, "--stiffness", "3000:3000:2"], 2, "must differ"),
    (["schedule", SPEC_K3000, "--stiffness", "4500:300:3"], 2, "strictly increasing"),
    (["schedule", SPEC_K3000, "--stiffness", "300:4500:17"], 2, "at most 16 members"),
    (["sweep", SPEC_K3000, "--stiffness", "1000:3000:2", "--max-error", "nan"], 2,
     "must be a finite number"),
    (["sweep", SPEC_K3000, "--stiffness", "1000:3000:100", "--damping", "10:50:20"], 2,
     "a sweep designs at most 1000"),
]  # fmt: skip


@pytest.mark.parametrize(("arguments", "code", "message"), REAL_PROCESS)
def test_cli_promises_through_a_real_process(tmp_path, arguments, code, message):
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "sea_hinf.cli", *arguments,
                           "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == code, done.stderr
    assert message in done.stderr + done.stdout and "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()


def test_synth_without_plots_never_loads_matplotlib(tmp_path):
    """matplotlib takes about 0.9 s to import: a ``--no-plots`` run (and a batch without
    plots) must not pay it. Two output modules once imported the plots at module level."""
    import subprocess
    import sys

    code = (
        "import sys; from sea_hinf.cli import app; "
        f"app(['synth', {str(SPECS / 'paper-k300.yaml')!r}, '--no-plots', '-o', "
        f"{str(tmp_path)!r}], standalone_mode=False); print('matplotlib' in sys.modules)"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.strip().splitlines()[-1] == "False"
