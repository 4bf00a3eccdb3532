"""controller.h: compiled with the system C compiler, it steps exactly like the Python model."""

from __future__ import annotations

import numpy as np
import pytest

from sea_hinf.analysis.discretization import discretize_controller, run_controller
from sea_hinf.outputs.c_header import render_c_header
from tests.conftest import COMPILER, compile_and_run, paper_design


def test_header_declares_dimensions_and_arrays():
    d = discretize_controller(paper_design(3000).controller, 50_000.0)
    text = render_c_header(d, paper_design(3000).spec)
    assert f"#define SEAHINF_N {d.order}" in text
    assert "#define SEAHINF_P 2" in text
    assert '#define SEAHINF_INPUTS {"motor_position", "link_position"}' in text
    assert '#define SEAHINF_INPUTS_TEXT "motor_position, link_position"' in text
    assert "static const double seahinf_A[SEAHINF_N][SEAHINF_N]" in text
    assert "static inline void seahinf_step(double x[SEAHINF_N]" in text


def step_compiled_header(folder, ys: np.ndarray) -> np.ndarray:
    """The forces of ``folder/controller.h``'s seahinf_step on the measurements ``ys``, in C."""
    rows = ",\n".join("{" + ", ".join(f"{v:.17g}" for v in y) + "}" for y in ys)
    (folder / "main.c").write_text(
        '#include <stdio.h>\n#include "controller.h"\n'
        f"static const double ys[{len(ys)}][SEAHINF_P] = {{{rows}}};\n"
        "int main(void) {\n"
        "    double x[SEAHINF_N] = {0};\n"
        "    double u;\n"
        f"    for (int k = 0; k < {len(ys)}; ++k) {{\n"
        "        seahinf_step(x, ys[k], &u);\n"
        '        printf("%.17g\\n", u);\n'
        "    }\n"
        "    return 0;\n"
        "}\n"
    )
    return np.array([float(line) for line in compile_and_run(folder / "main.c").split()])


@pytest.mark.skipif(COMPILER is None, reason="no C compiler (cc, gcc or clang) on PATH")
def test_compiled_header_matches_python_simulation(tmp_path):
    d = discretize_controller(paper_design(3000).controller, 50_000.0)
    (tmp_path / "controller.h").write_text(render_c_header(d, paper_design(3000).spec))
    ys = np.random.default_rng(0).normal(size=(20, 2)) * 1e-3
    forces = step_compiled_header(tmp_path, ys)
    expected = run_controller(d, ys)
    assert forces.shape == expected.shape
    assert np.allclose(forces, expected, rtol=1e-12, atol=1e-12 * np.max(np.abs(expected)))


def c_array(name: str, values: np.ndarray) -> str:
    """A C array of doubles with 17 significant digits (rows of a matrix, or a vector)."""
    values = np.atleast_2d(values)
    rows = ",\n".join("{" + ", ".join(f"{v:.17g}" for v in row) + "}" for row in values)
    return f"static const double {name}[{values.shape[0]}][{values.shape[1]}] = {{{rows}}};\n"


@pytest.mark.skipif(COMPILER is None, reason="no C compiler (cc, gcc or clang) on PATH")
def test_compiled_header_in_a_c_simulation_of_the_sampled_sea(tmp_path):
    """The header's controller closed around the ZOH-sampled SEA, simulated in C, gives the
    sampled loop's step that seahinf verified (the link position at every sample)."""
    from sea_hinf.analysis.discretization import assess_sampling
    from sea_hinf.plant import build_physical_loop_plant
    from sea_hinf.sampled_plant import zoh_matrices

    design, rate = paper_design(3000), 5000.0
    spec = design.spec
    sampling = assess_sampling(spec, design.controller, rate)
    plant = build_physical_loop_plant(spec)
    Phi, Gamma = zoh_matrices(plant.A, plant.B, 1 / rate)
    rows = [plant.outputs.index(n) for n in sampling.controller.inputs]
    steps = len(sampling.response.time)
    (tmp_path / "controller.h").write_text(render_c_header(sampling.controller, spec))
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "controller.h"\n'
        + c_array("Phi", Phi) + c_array("Gam", Gamma) + c_array("Cy", plant.C[rows])
        + "int main(void) {\n"
        "    double x[SEAHINF_N] = {0}, s[4] = {0}, y[SEAHINF_P], u, next[4];\n"
        f"    for (int k = 0; k < {steps}; ++k) {{\n"
        '        printf("%.17g\\n", s[2]);\n'
        "        for (int i = 0; i < SEAHINF_P; ++i) {\n"
        "            y[i] = 0.0;\n"
        "            for (int j = 0; j < 4; ++j) y[i] += Cy[i][j] * s[j];\n"
        "        }\n"
        "        seahinf_step(x, y, &u);\n"
        "        for (int i = 0; i < 4; ++i) {\n"
        f"            next[i] = Gam[i][0] * {spec.simulation.step!r} + Gam[i][1] * u;\n"
        "            for (int j = 0; j < 4; ++j) next[i] += Phi[i][j] * s[j];\n"
        "        }\n"
        "        for (int i = 0; i < 4; ++i) s[i] = next[i];\n"
        "    }\n"
        "    return 0;\n"
        "}\n"
    )  # fmt: skip
    out = compile_and_run(tmp_path / "main.c")
    simulated = np.array([float(line) for line in out.split()])
    expected = sampling.response.signal("link_position")
    assert plant.states.index("link_position") == 2
    assert np.allclose(simulated, expected, rtol=1e-9, atol=1e-9 * np.max(np.abs(expected)))


@pytest.mark.skipif(COMPILER is None, reason="no C compiler (cc, gcc or clang) on PATH")
def test_anti_windup_header_in_a_clipped_c_simulation_of_the_sampled_sea(tmp_path):
    """k_des 4500, 5 N step, 22 N limit, 20 kHz: the anti-windup header closed around the
    ZOH-sampled SEA with u_applied = clip(u), simulated in C, gives the same commands as the
    Python recursion (run_anti_windup) driven by the same clipped loop."""
    from sea_hinf.analysis.anti_windup import (
        build_anti_windup,
        discretize_anti_windup,
        run_anti_windup,
    )
    from sea_hinf.plant import build_physical_loop_plant
    from sea_hinf.sampled_plant import zoh_matrices

    design, rate, step, steps = paper_design(4500), 20_000.0, 5.0, 400
    spec, limit = design.spec, design.spec.sea.max_force
    d = discretize_anti_windup(build_anti_windup(design.controller), rate)
    plant = build_physical_loop_plant(spec)
    Phi, Gamma = zoh_matrices(plant.A, plant.B, 1 / rate)
    Cy = plant.C[[plant.outputs.index(n) for n in d.inputs[:-1]]]
    (tmp_path / "controller.h").write_text(render_c_header(d, spec))
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "controller.h"\n'
        + c_array("Phi", Phi) + c_array("Gam", Gamma) + c_array("Cy", Cy)
        + "int main(void) {\n"
        "    double x[SEAHINF_N] = {0}, s[4] = {0}, y[SEAHINF_P], u, a, next[4];\n"
        f"    for (int k = 0; k < {steps}; ++k) {{\n"
        "        for (int i = 0; i < SEAHINF_P; ++i) {\n"
        "            y[i] = 0.0;\n"
        "            for (int j = 0; j < 4; ++j) y[i] += Cy[i][j] * s[j];\n"
        "        }\n"
        "        a = seahinf_command(x, y);\n"
        f"        a = a > {limit!r} ? {limit!r} : a < -{limit!r} ? -{limit!r} : a;\n"
        "        seahinf_step(x, y, a, &u);\n"
        '        printf("%.17g %.17g\\n", u, s[2]);\n'
        "        for (int i = 0; i < 4; ++i) {\n"
        f"            next[i] = Gam[i][0] * {step!r} + Gam[i][1] * a;\n"
        "            for (int j = 0; j < 4; ++j) next[i] += Phi[i][j] * s[j];\n"
        "        }\n"
        "        for (int i = 0; i < 4; ++i) s[i] = next[i];\n"
        "    }\n"
        "    return 0;\n"
        "}\n"
    )  # fmt: skip
    out = compile_and_run(tmp_path / "main.c")
    forces, link = np.array([float(v) for v in out.split()]).reshape(-1, 2).T
    s = np.zeros(4)  # the same loop in Python: plant states, measurements, clipped force
    ys = np.empty((steps, len(Cy)))
    x = np.zeros(d.order)
    expected = np.empty(steps)
    for k in range(steps):
        ys[k] = Cy @ s
        expected[k] = d.C[0] @ x + d.D[0, :-1] @ ys[k]
        applied = np.clip(expected[k], -limit, limit)
        x = d.A @ x + d.B @ np.append(ys[k], applied)
        s = Phi @ s + Gamma @ [step, applied]
    assert np.max(np.abs(expected)) > limit  # the step saturates
    assert np.allclose(run_anti_windup(d, ys, limit), expected, rtol=1e-12, atol=1e-9)
    assert np.allclose(forces, expected, rtol=1e-9, atol=1e-9 * np.max(np.abs(expected)))
    assert np.allclose(link, ys[:, 1], rtol=1e-9, atol=1e-9 * np.max(np.abs(ys[:, 1])))


@pytest.mark.skipif(COMPILER is None, reason="no C compiler (cc, gcc or clang) on PATH")
def test_a_sampled_design_writes_the_header_of_the_controller_that_runs(tmp_path):
    """Issue 32: ``c_header`` was refused with ``design: sampled``, whose discrete controller is
    the one that runs. The header is written, listed in the report, and steps like it."""
    from sea_hinf import pipeline
    from sea_hinf.analysis.discretization import DiscreteController
    from sea_hinf.outputs.design_files import write_design_files
    from tests.conftest import spec_with

    implementation = {"control_rate_hz": 1000, "design": "sampled", "computation_delay": 1,
                      "c_header": True}  # fmt: skip
    design = pipeline.design(spec_with(3000, implementation=implementation))
    folder = tmp_path / "out"
    folder.mkdir()
    report = write_design_files(design, folder, plots=False)
    assert report["controller"]["files"] == ["controller.h"]
    assert "`controller.h`" in (folder / "report.md").read_text()
    K = design.controller
    ys = np.random.default_rng(1).normal(size=(30, 2)) * 1e-4
    forces = step_compiled_header(folder, ys)
    discrete = DiscreteController(K.A, K.B, K.C, K.D, K.inputs, 1e-3, "designed sampled")
    expected = run_controller(discrete, ys)
    assert np.allclose(forces, expected, rtol=1e-12, atol=1e-12 * np.max(np.abs(expected)))
