"""``controller.h``: the discrete controller as a self-contained C99 header for embedded use.

The header holds the matrices as ``static const double`` arrays (17 significant digits,
so they round-trip exactly), their dimensions as macros, the sample time and the input
order, and one ``static inline`` step function to call once per control period::

    static inline void seahinf_step(double x[SEAHINF_N], const double y[SEAHINF_P],
                                    double *u);

``x`` is the controller state (zero it once before the first call), ``y`` the
measurements of this period in SI units and in the order of ``SEAHINF_INPUTS`` (a brace
initialiser of names; ``SEAHINF_INPUTS_TEXT`` is the same as one string, for messages),
``*u`` receives the motor force (N; for a rotary SEA the output-side torque, N m) to apply
until the next call: ``u = C x + D y``, then ``x <- A x + B y`` (the sign convention
``u = K y`` of ``controller.json``). A rotary header also says how to convert to motor
shaft units (:func:`sea_hinf.outputs.controller_files.shaft_conversion`).

With ``implementation.anti_windup`` the header holds the Tustin-discretized observer form
(:func:`sea_hinf.analysis.anti_windup.discretize_anti_windup`), whose last input is the
force actually applied, and the step function takes it::

    static inline void seahinf_step(double x[SEAHINF_N], const double y[SEAHINF_P],
                                    double u_applied, double *u);

``*u = C x + D y`` is the command and ``x <- A x + B [y; u_applied]`` (with ``u_applied =
*u`` it is the plain controller). The update needs the force applied at this sample, so
the header also has ``seahinf_command(x, y)`` (the same ``C x + D y``, no update): take the
command from it, clip and apply it, then call ``seahinf_step`` with the applied force.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sea_hinf.analysis.anti_windup import APPLIED_INPUT
from sea_hinf.analysis.discretization import DiscreteController
from sea_hinf.outputs.controller_files import shaft_conversion
from sea_hinf.outputs.passive_report import HINF_NAME
from sea_hinf.spec import Spec

GUARD = "SEAHINF_CONTROLLER_H"


def render_c_header(controller: DiscreteController, spec: Spec, name: str = HINF_NAME) -> str:
    """Return the C header text of a discrete controller (at least one state).

    ``name`` is what the comment calls the controller (``passive`` for a passive design).

    A controller whose last input is ``u_applied`` (the anti-windup form) gets the step
    function with the applied force as an argument.
    """
    if controller.order == 0:
        raise ValueError("a static controller has no state; C cannot declare empty arrays")
    applied = controller.inputs[-1] == APPLIED_INPUT
    n, p = controller.order, controller.B.shape[1] - applied
    names = [s.removeprefix("y_") for s in controller.inputs[:p]]
    inputs = ", ".join(f'"{s}"' for s in names)
    units = spec.units
    measured = ", ".join(f"{s} in {units.signal(s).unit}" for s in names)
    conversion = shaft_conversion(spec)
    shaft = (
        [f" * Rotary SEA, gear ratio {conversion['gear_ratio']:g}: {key} = {text}."
         for key, text in conversion.items() if key != "gear_ratio"]
        if conversion else []
    )  # fmt: skip
    lines = [
        f"/* Discrete impedance controller ({name}) of design '{spec.name}', written by seahinf.",
        f" * Discretization: {controller.method}, sample time {controller.sample_time!r} s.",
        " * Call seahinf_step once per sample: u = C x + D y, then "
        + (
            "x <- A x + B [y; u_applied],\n * u_applied the force actually applied (u clipped):"
            " anti-windup."
            if applied
            else "x <- A x + B y."
        ),
        f" * y: measurements in the order of SEAHINF_INPUTS ({measured});",
        f" * u: motor {units.force_word} in {units.force.unit}, added to the actuator (u = K y). "
        "Zero x before the first call.",
        *shaft,
        " */",
        f"#ifndef {GUARD}",
        f"#define {GUARD}",
        "",
        f"#define SEAHINF_N {n} /* controller states */",
        f"#define SEAHINF_P {p} /* measurements */",
        f"#define SEAHINF_SAMPLE_TIME {controller.sample_time!r} /* s */",
        f"#define SEAHINF_INPUTS {{{inputs}}}",
        f'#define SEAHINF_INPUTS_TEXT "{", ".join(names)}"',
        "",
        c_array("seahinf_A", controller.A, "[SEAHINF_N][SEAHINF_N]"),
        c_array("seahinf_B", controller.B[:, :p], "[SEAHINF_N][SEAHINF_P]"),
        *([c_array("seahinf_L", controller.B[:, p], "[SEAHINF_N]")] if applied else []),
        c_array("seahinf_C", controller.C[0], "[SEAHINF_N]"),
        c_array("seahinf_D", controller.D[0, :p], "[SEAHINF_P]"),
        *_COMMAND,
        "static inline void seahinf_step(double x[SEAHINF_N], const double y[SEAHINF_P],",
        "                                "
        + ("double u_applied, " if applied else "")
        + "double *u)",
        "{",
        "    double next[SEAHINF_N];",
        "    int i, j;",
        "    double out = seahinf_command(x, y);",
        "    for (i = 0; i < SEAHINF_N; ++i) {",
        "        double acc = 0.0;",
        "        for (j = 0; j < SEAHINF_N; ++j) acc += seahinf_A[i][j] * x[j];",
        "        for (j = 0; j < SEAHINF_P; ++j) acc += seahinf_B[i][j] * y[j];",
        *(["        acc += seahinf_L[i] * u_applied;"] if applied else []),
        "        next[i] = acc;",
        "    }",
        "    for (i = 0; i < SEAHINF_N; ++i) x[i] = next[i];",
        "    *u = out;",
        "}",
        "",
        f"#endif /* {GUARD} */",
        "",
    ]
    return "\n".join(lines)


_COMMAND = [
    "/* The command u = C x + D y of this sample, without updating x (with anti-windup: clip",
    " * it, apply it, then pass the applied force to seahinf_step). */",
    "static inline double seahinf_command(const double x[SEAHINF_N], const double y[SEAHINF_P])",
    "{",
    "    double out = 0.0;",
    "    int j;",
    "    for (j = 0; j < SEAHINF_N; ++j) out += seahinf_C[j] * x[j];",
    "    for (j = 0; j < SEAHINF_P; ++j) out += seahinf_D[j] * y[j];",
    "    return out;",
    "}",
    "",
]
"""The anti-windup header's output function: the caller needs the command before the step."""


def write_c_header(
    controller: DiscreteController, spec: Spec, path: Path, name: str = HINF_NAME
) -> Path:
    """Write ``render_c_header`` to ``path``; return it."""
    path.write_text(render_c_header(controller, spec, name), encoding="utf-8")
    return path


def c_array(name: str, values: np.ndarray, dims: str) -> str:
    if values.ndim == 1:
        body = "{" + ", ".join(_number(v) for v in values) + "}"
    else:
        rows = ",\n    ".join("{" + ", ".join(_number(v) for v in row) + "}" for row in values)
        body = "{\n    " + rows + "\n}"
    return f"static const double {name}{dims} = {body};\n"


def _number(value: float) -> str:
    return f"{float(value):.17g}"
