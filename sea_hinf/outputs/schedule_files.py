"""Schedule files: ``schedule.json``, ``schedule.md``, the C99 header ``schedule.h`` and
the ramp figure ``schedule-ramp.png``.

``schedule.json`` holds every continuous member in the common realization
``x_K' = A x_K + B [y; u]``, ``u = C x_K + D [y; u]`` (A and B the same for all members; the
last input is the motor force just applied, fed back to the observer; D's last column is 0).
``schedule.h`` holds the family designed for the sampled loop
(:mod:`sea_hinf.sampled_schedule`) in the same form in discrete time. Sign convention as in
``controller.json``: ``u`` is the force added to the actuator.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sea_hinf.analysis.sweep import PARAMETERS
from sea_hinf.outputs.c_header import c_array
from sea_hinf.outputs.controller_files import shaft_conversion, sign_convention
from sea_hinf.outputs.documents import number, spectral_radius
from sea_hinf.outputs.documents import rate as show_rate
from sea_hinf.results import ScheduleDesign
from sea_hinf.sampled_schedule import SampledSchedule, interpolation_coordinate
from sea_hinf.schedule import Schedule

FILES = ("schedule.json", "schedule.md", "schedule.h", "schedule-ramp.png")
GUARD = "SEAHINF_SCHEDULE_H"
GUARANTEE = (
    "Every member is the same observer-based controller with a stable Youla parameter Q on "
    "one fixed basis: the observer, the state feedback and Q's dynamics (A, B) are shared, "
    "only Q's output map (C, D) is the member's own. The loop is a cascade of fixed stable "
    "systems (observer error, Q driven by the innovations, state-feedback loop), so it is "
    "stable for any switching sequence among the members, however fast, and for any "
    "parameter trajectory within the grid's range when the output map is interpolated "
    'between neighbouring members (J. P. Hespanha and A. S. Morse, "Switching between '
    'stabilizing controllers", Automatica 38(11), 1905-1917, 2002). Keep the controller state '
    "x when switching; never reset it. schedule.h is designed for the sampled loop itself "
    "(the ZOH-sampled SEA with the computation delay: discrete observer, discrete basis, "
    "members fitted on the sampled weighted channels and verified by the discrete norm), so "
    "the guarantee holds for it as written. What is proved is stability; the matching and "
    "force peaks of a switched or interpolated run are simulated, not guaranteed."
)


def cost_sentence(n: int, p: int, members: int, rate: float) -> str:
    """What ``schedule.h`` costs per sample and in memory (doubles), said for the embedded reader.

    Per sample: the state update ``x <- A x + B [y; u]`` takes ``n (n + p + 1)``
    multiply-adds and the interpolated output ``2 (n + p) + 2``; the arrays are ``A``,
    ``B``, every member's ``C`` and ``D`` and the grid (two values per member).
    """
    operations = n * (n + p + 1) + 2 * (n + p) + 2
    doubles = n * n + n * (p + 1) + members * (n + p) + 2 * members
    return (
        f"Cost of `schedule.h` per sample: {operations} multiply-adds "
        f"({operations * rate / 1e6:.3g} million a second at {rate:g} Hz); "
        f"{doubles * 8 / 1024:.1f} KiB of constant arrays (double) and {n} states. The members "
        "share one realization, which is what keeps any switching stable; a reduced schedule "
        "is not offered (a reduction per member would lose that)."
    )


def schedule_document(schedule: Schedule) -> dict:
    """Return the JSON document: parameter, the shared ``A`` and ``B`` (once: they were
    written per member, 10.8 MB for 16), members ``{value, C, D}``, names, units."""
    spec, units = schedule.spec, schedule.spec.units
    inputs = [name.removeprefix("y_") for name in schedule.observer.measurements]
    document = {
        "parameter": schedule.parameter,
        "A": schedule.A.tolist(),
        "B": schedule.B.tolist(),
        "members": [
            {"value": m.value, "C": m.C.tolist(), "D": m.D.tolist()} for m in schedule.members
        ],
        "inputs": [*inputs, "u"],
        "outputs": ["u"],
        "units": {
            "value": getattr(units, PARAMETERS[schedule.parameter][1]).unit,
            "inputs": [units.signal(name).unit for name in inputs] + [units.force.unit],
            "outputs": [units.force.unit],
            "time": "s",
        },
        "time_domain": "continuous",
        "sign_convention": sign_convention(spec)
        + "; the last input u is the force applied, fed back to the controller",
        "order": schedule.A.shape[0],
        "guarantee": GUARANTEE,
    }
    conversion = shaft_conversion(spec)
    return document if conversion is None else {**document, "shaft_conversion": conversion}


def render_schedule_report(result: ScheduleDesign) -> str:
    """Return ``schedule.md``: the guarantee, each member against its own optimum, the ramp."""
    schedule, sampled = result.schedule, result.sampled
    units = schedule.spec.units
    unit = getattr(units, PARAMETERS[schedule.parameter][1]).unit
    force = units.force
    rate = 1.0 / sampled.sample_time
    lines = [
        f"# Schedule of {schedule.spec.name} over target {schedule.parameter}",
        "",
        GUARANTEE,
        "",
        f"Continuous realization (schedule.json): {schedule.A.shape[0]} states; sampled "
        f"(schedule.h, {rate:g} Hz, {sampled.delay} sample(s) of computation delay): "
        f"{sampled.A.shape[0]} states; {len(schedule.members)} members.",
        "",
        cost_sentence(sampled.A.shape[0], sampled.B.shape[1] - 1, len(sampled.members), rate),
        "",
        f"| {schedule.parameter} ({unit}) | weighted norm | own optimum | ratio | "
        f"max tracking error | peak {units.force_word} | fit time | sampled norm | "
        f"own sampled optimum | ratio | sampled: final error | sampled: peak {units.force_word} |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for i, (m, d) in enumerate(zip(schedule.members, sampled.members, strict=True)):
        final, peak = result.sampled_final_errors[i], result.sampled_peak_forces[i]
        lines.append(
            f"| {m.value:g} | {m.norm:.4g} | {m.optimum:.4g} | {m.cost_ratio:.4f} | "
            f"{m.metrics.max_tracking_error * 100:.2f} % | {force.show(m.metrics.peak_force, 3)} | "
            f"{m.design_time * 1e3:.0f} ms | {d.norm:.4g} | {d.optimum:.4g} | "
            f"{d.cost_ratio:.4f} | {final * 100:+.1f} % | {force.show(peak, 3)} |"
        )
    ramp, independent = result.ramp, result.ramp_independent
    lines += [
        "",
        "Weighted norm: H-infinity norm of the member's generalized closed loop (Fig. 4), "
        "verified with SLICOT AB13DD; own optimum: the same norm of the member's "
        "independently designed H-infinity controller (designed 1 % above its optimal gamma, "
        "so a ratio slightly below 1 is possible). Sampled: the same for the sampled loop "
        "(AB13DD in discrete time; own optimum: SB10DD at this rate and delay), and the "
        "member's force step in that loop: link position at the end against the target's "
        "own response at that instant, and peak force. Fit time: one cone program on the "
        "shared basis.",
        "",
        *_requirement_lines(result, unit),
        "",
        *_coupling_lines(result, unit),
        "## Ramp",
        "",
        "![ramp](schedule-ramp.png)",
        "",
        f"{schedule.parameter} from {schedule.members[0].value:g} to "
        f"{schedule.members[-1].value:g} {unit} in 50 ms from t = 100 ms, a "
        f"{force.show(schedule.spec.simulation.step, 3)} step acting from t = 0, sampled at "
        f"{rate:g} Hz (simulated). schedule.h interpolated at every sample: peak "
        f"{units.force_word} {force.show(float(np.max(np.abs(ramp.force))), 3)}, final link "
        f"position {_relative(ramp.link_position[-1], result.ramp_target[-1])} off the target. "
        f"The independent sampled H-infinity designs switched to the nearest member (state "
        f"carried over): peak {force.show(float(np.max(np.abs(independent.force))), 3)}, final "
        f"{_relative(independent.link_position[-1], result.ramp_target[-1])}.",
        "",
    ]
    return "\n".join(lines)


def _requirement_lines(result: ScheduleDesign, unit: str) -> list[str]:
    """The loop that runs at every member and midpoint, and the requirements it is held to."""
    parameter, units = result.schedule.parameter, result.schedule.spec.units
    force = units.force
    lines = [
        "## Requirements, on the loop that runs",
        "",
        "Every member and every midpoint between neighbours (the output map interpolated as "
        "schedule.h does), in the sampled loop with its delay, under the force step"
        + _cut_note(result)
        + ":",
        "",
        f"| {parameter} ({unit}) | where | max tracking error | peak {units.force_word} |",
        "|---|---|---|---|",
        *(
            f"| {p.value:.6g} | {p.where} | {p.max_tracking_error * 100:.2f} % | "
            f"{force.show(p.peak_force, 3)} |"
            for p in result.points
        ),
        "",
        "| requirement | measured | limit | verdict |",
        "|---|---|---|---|",
        *(
            f"| {c.name} | {c.measured:.4g} {'' if c.unit == '1' else c.unit} | "
            f"{c.limit:.4g} {'' if c.unit == '1' else c.unit} | "
            f"{'pass' if c.passed else '**MISSED**'} ({c.detail}) |"
            for c in result.checks
        ),
    ]
    return lines


def _coupling_lines(result: ScheduleDesign, unit: str) -> list[str]:
    """Each member as it runs (schedule.h at its grid value) against the environment class."""
    if not result.couplings:
        return []
    units = result.schedule.spec.units
    first = result.couplings[0]
    lines = [
        "## Coupled stability of the members at the loop rate",
        "",
        f"Each member at {show_rate(first.rate_hz)} with {first.delay} sample(s) of delay, the SEA "
        "and each environment of the spec's class ZOH-sampled together (sampled: "
        f"{first.environments} environments; between the members it is not checked):",
        "",
        f"| {result.schedule.parameter} ({unit}) | against the class | worst environment "
        "(spectral radius) |",
        "|---|---|---|",
    ]
    for member, coupling in zip(result.sampled.members, result.couplings, strict=True):
        worst = coupling.worst
        verdict = ("stable" if coupling.stable else
                   f"**UNSTABLE** against {coupling.unstable}")  # fmt: skip
        where = (
            f"m = {number(worst.mass)} {units.mass.unit}, b = {number(worst.damping)} "
            f"{units.damping.unit}, k = {number(worst.stiffness)} {units.stiffness.unit} "
            f"({spectral_radius(coupling.radius)})"
        )
        lines.append(f"| {member.value:g} | {verdict} | {where} |")
    return [*lines, ""]


def _cut_note(result: ScheduleDesign) -> str:
    """`` (simulated X s of the spec's Y s)`` when the step was cut at the sample cap."""
    simulated = len(result.ramp.time) * result.sampled.sample_time
    asked = result.schedule.spec.simulation.duration
    if simulated >= asked * (1 - 1e-9) - result.sampled.sample_time:
        return ""
    return f" (simulated {simulated:.4g} s of the spec's {asked:g} s: cut at the sample cap)"


def _relative(value: float, reference: float) -> str:
    """Return ``value`` against ``reference`` as a signed percentage."""
    return f"{(value / reference - 1.0) * 100:+.1f} %"


def plot_ramp(result: ScheduleDesign, path: Path) -> Path:
    """Plot the ramp: link position against the time-varying target, force; both families."""
    from sea_hinf.outputs.plots import Panel, Trace, plot_columns  # matplotlib: when drawn

    units, spec = result.schedule.spec.units, result.schedule.spec
    position, force = units.position, units.force
    time = result.ramp.time
    target = Trace(time, result.ramp_target * position.scale, "time-varying target", "desired")
    columns = []
    for heading, run, role in (
        ("schedule.h, interpolated every sample", result.ramp, "hinf"),
        ("independent H-infinity designs, switched", result.ramp_independent, "baseline"),
    ):
        link = Trace(time, run.link_position * position.scale, "link", role)
        motor = Trace(time, run.force * force.scale, units.force_word, role)
        limit = spec.sea.max_force * force.scale
        columns.append((heading, [
            Panel(f"link {units.position_word} ({position.display_unit})", [target, link]),
            Panel(f"{units.force_word} ({force.display_unit})", [motor], (limit, -limit)),
        ]))  # fmt: skip
    unit = getattr(units, PARAMETERS[result.schedule.parameter][1]).unit
    title = (
        f"{result.schedule.parameter} {result.ramp_values[0]:g} -> {result.ramp_values[-1]:g} "
        f"{unit} in 50 ms during a force step, sampled at {1 / result.sampled.sample_time:g} Hz"
    )
    return plot_columns(columns, title, path)


def render_schedule_header(schedule: SampledSchedule) -> str:
    """Return ``schedule.h``: the shared tables, per-member rows and two step functions.

    ``seahinf_schedule_step`` takes a member index, ``seahinf_schedule_step_value`` the
    parameter's value and interpolates the output map between the neighbouring members
    (:func:`sea_hinf.sampled_schedule.interpolate_output_map`, the same scan).
    """
    n, p = schedule.A.shape[0], schedule.B.shape[1] - 1
    names = [s.removeprefix("y_") for s in schedule.observer.measurements]
    units = schedule.spec.units
    unit = getattr(units, PARAMETERS[schedule.parameter][1]).unit
    values = schedule.values
    coordinates = interpolation_coordinate(schedule.parameter, values)
    compliance = coordinates is not values and not np.array_equal(coordinates, values)
    N, P, M = "SEAHINF_SCHEDULE_N", "SEAHINF_SCHEDULE_P", "SEAHINF_SCHEDULE_MEMBERS"
    lines = [
        f"/* Gain-scheduled impedance controller of '{schedule.spec.name}' over target "
        f"{schedule.parameter}, written by seahinf.",
        f" * Zero-order hold, sample time {schedule.sample_time!r} s, designed for "
        f"{schedule.delay} sample(s) of computation delay",
        " * (u computed from y[k] applied at k + delay). Call once per sample, with the member",
        " * index (seahinf_schedule_step) or the parameter value (seahinf_schedule_step_value,",
        f" * {unit}, interpolated between neighbouring members): u = C x + D y, then",
        " * x <- A x + B [y; u]. Stable for any member sequence and any parameter trajectory.",
        " * Zero x once before the first call and never reset it at a switch.",
        f" * y in the order of SEAHINF_SCHEDULE_INPUTS ({', '.join(names)}); u: motor "
        f"{units.force_word} in {units.force.unit} (u = K y).",
        " */",
        f"#ifndef {GUARD}",
        f"#define {GUARD}",
        "",
        f"#define {N} {n} /* controller states */",
        f"#define {P} {p} /* measurements */",
        f"#define {M} {len(values)}",
        f"#define SEAHINF_SCHEDULE_SAMPLE_TIME {schedule.sample_time!r} /* s */",
        f"#define SEAHINF_SCHEDULE_DELAY {schedule.delay} /* samples */",
        "#define SEAHINF_SCHEDULE_INPUTS {" + ", ".join(f'"{s}"' for s in names) + "}",
        "/* the coordinate the output map is interpolated in"
        + (": compliance 1/k */" if compliance else " */"),
        "#define SEAHINF_SCHEDULE_COORDINATE(v) " + ("(1.0 / (v))" if compliance else "(v)"),
        "",
        c_array("seahinf_schedule_values", values, f"[{M}]"),
        c_array("seahinf_schedule_coordinates", coordinates, f"[{M}]"),
        c_array("seahinf_schedule_A", schedule.A, f"[{N}][{N}]"),
        c_array("seahinf_schedule_B", schedule.B, f"[{N}][{P} + 1]"),
        c_array("seahinf_schedule_C", np.vstack([m.C for m in schedule.members]), f"[{M}][{N}]"),
        c_array(
            "seahinf_schedule_D", np.vstack([m.D[:, :-1] for m in schedule.members]), f"[{M}][{P}]"
        ),
        "/* u = ((1 - w) C[i] + w C[i + 1]) x + ((1 - w) D[i] + w D[i + 1]) y; i is clipped",
        f" * to 0 .. {M} - 1 and w to [0, 1] (a NaN w counts as 0) */",
        f"static inline void seahinf_schedule_advance(int i, double w, double x[{N}],",
        f"                                            const double y[{P}], double *u)",
        "{",
        "    if (i < 0) i = 0;",
        f"    if (i > {M} - 1) i = {M} - 1;",
        "    if (!(w >= 0.0)) w = 0.0; /* also NaN */",
        "    if (w > 1.0) w = 1.0;",
        f"    const int k = i < {M} - 1 ? i + 1 : i;",
        f"    double next[{N}];",
        "    const double *ci = seahinf_schedule_C[i], *ck = seahinf_schedule_C[k];",
        "    const double *di = seahinf_schedule_D[i], *dk = seahinf_schedule_D[k];",
        "    double out = 0.0;",
        "    int r, j;",
        f"    for (j = 0; j < {N}; ++j)",
        "        out += ((1.0 - w) * ci[j] + w * ck[j]) * x[j];",
        f"    for (j = 0; j < {P}; ++j)",
        "        out += ((1.0 - w) * di[j] + w * dk[j]) * y[j];",
        f"    for (r = 0; r < {N}; ++r) {{",
        "        double acc = 0.0;",
        f"        for (j = 0; j < {N}; ++j) acc += seahinf_schedule_A[r][j] * x[j];",
        f"        for (j = 0; j < {P}; ++j) acc += seahinf_schedule_B[r][j] * y[j];",
        f"        next[r] = acc + seahinf_schedule_B[r][{P}] * out;",
        "    }",
        f"    for (r = 0; r < {N}; ++r) x[r] = next[r];",
        "    *u = out;",
        "}",
        "",
        "/* member: 0 .. SEAHINF_SCHEDULE_MEMBERS - 1 (clipped), any sequence */",
        f"static inline void seahinf_schedule_step(int member, double x[{N}], const double y[{P}],",
        "                                         double *u)",
        "{",
        "    seahinf_schedule_advance(member, 0.0, x, y, u);",
        "}",
        "",
        "/* value: the parameter now (clipped to the grid's range; NaN: the first member),",
        " * any trajectory */",
        f"static inline void seahinf_schedule_step_value(double value, double x[{N}],",
        f"                                               const double y[{P}], double *u)",
        "{",
        "    const double c = value == value ? SEAHINF_SCHEDULE_COORDINATE(value)",
        "                                    : seahinf_schedule_coordinates[0];",
        "    const double *k = seahinf_schedule_coordinates;",
        "    int i = 0;",
        "    double w = 0.0;",
        f"    if ({M} > 1) {{",
        f"        while (i + 2 < {M} && (c - k[i + 1]) * (k[i + 1] - k[i]) > 0.0) ++i;",
        "        w = (c - k[i]) / (k[i + 1] - k[i]);",
        "    }",
        "    seahinf_schedule_advance(i, w, x, y, u);",
        "}",
        "",
        f"#endif /* {GUARD} */",
        "",
    ]
    return "\n".join(lines)


def write_schedule_files(result: ScheduleDesign, folder: Path) -> list[Path]:
    """Write :data:`FILES` into ``folder``; the header at the rate the result was designed at."""
    texts = {
        "schedule.json": json.dumps(schedule_document(result.schedule), indent=2) + "\n",
        "schedule.md": render_schedule_report(result),
        "schedule.h": render_schedule_header(result.sampled),
    }
    for name, text in texts.items():
        (folder / name).write_text(text, encoding="utf-8")
    return [folder / name for name in texts] + [plot_ramp(result, folder / "schedule-ramp.png")]
