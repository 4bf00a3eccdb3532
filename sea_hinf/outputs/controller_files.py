"""Controller files: ``controller.json``, ``controller.npz``, ``controller.mat``, and back.

All three hold the same matrices of ``x_K' = A x_K + B y``, ``u = C x_K + D y`` (paper
Eq. 4). Sign convention: ``u`` is the motor force added to the plant, ``u = K y`` (the
lower linear fractional transformation of the paper's Fig. 3; no minus sign).
"""

from __future__ import annotations

import json
from io import BytesIO
from pathlib import Path

import numpy as np
from scipy import io

from sea_hinf.lti import Lti
from sea_hinf.sampled_plant import SampledLti, as_sampled
from sea_hinf.spec import Spec

FORMATS = ("controller.json", "controller.npz", "controller.mat")
MAT_DESCRIPTION = b"MATLAB 5.0 MAT-file, written by seahinf"
"""The .mat header's text (116 bytes, space-padded): scipy's carries the time of writing,
which made equal controllers give different files."""


def sign_convention(spec: Spec, discrete: bool = False) -> str:
    """Return the sign convention ``u = K y`` in the spec's units."""
    units = spec.units
    equations = (
        "x_K[k+1] = A x_K[k] + B y[k], u[k] = C x_K[k] + D y[k]"
        if discrete
        else "x_K' = A x_K + B y, u = C x_K + D y"
    )
    return (
        f"u = K y: the controller output u ({units.force.unit}) is the motor "
        f"{units.force_word} applied to the SEA; {equations}, with y "
        "the measurements in the order of 'inputs'"
    )


def shaft_conversion(spec: Spec) -> dict | None:
    """Return how a rotary controller's signals map to motor shaft units (None if linear).

    The model is referred to the output side of the gear: the controller reads the motor
    angle divided by the gear ratio and commands the torque the gear applies to the spring.
    """
    if spec.actuator.kind != "rotary":
        return None
    ratio = spec.actuator.gear_ratio
    return {
        "gear_ratio": ratio,
        "motor_position": f"motor shaft angle (rad) / {ratio:g}",
        "motor_velocity": f"motor shaft speed (rad/s) / {ratio:g}",
        "u": f"torque at the gear output (N m); command the motor shaft torque u / {ratio:g}",
    }


DISCRETE_EQUATIONS = (
    "x[k+1] = A x[k] + B y[k], u[k] = C x[k] + D y[k]; u[k] is applied computation_delay "
    "samples after y[k] was read"
)


def controller_document(
    controller: Lti, spec: Spec, continuous: bool = True, dt: float = 0.0
) -> dict:
    """Return the JSON document of a controller (nested lists, names, units, convention).

    A controller designed in discrete time (a :class:`~sea_hinf.sampled_plant.SampledLti`)
    is written as such: ``time_domain: "discrete"``, its ``sample_time`` and the
    ``computation_delay`` it was designed for (``x[k+1] = A x[k] + B y[k]``,
    ``u[k] = C x[k] + D y[k]``, ``u[k]`` applied that many samples after ``y[k]`` was read).
    """
    designed_discrete = isinstance(controller, SampledLti)
    if designed_discrete:
        continuous, dt = False, controller.sample_time
    inputs = [name.removeprefix("y_") for name in controller.inputs]
    units = spec.units
    document = {
        "A": controller.A.tolist(),
        "B": controller.B.tolist(),
        "C": controller.C.tolist(),
        "D": controller.D.tolist(),
        "inputs": inputs,
        "outputs": ["u"],
        "units": {
            "inputs": [units.signal(name).unit for name in inputs],
            "outputs": [units.force.unit],
            "time": "s",
        },
        "time_domain": "continuous" if continuous else "discrete",
        "sample_time": dt,
        "sign_convention": sign_convention(spec, not continuous),
        "order": controller.order,
    }
    if designed_discrete:
        document["computation_delay"] = spec.implementation.computation_delay
        document["equations"] = DISCRETE_EQUATIONS
    conversion = shaft_conversion(spec)
    return document if conversion is None else {**document, "shaft_conversion": conversion}


def write_controller(controller: Lti, spec: Spec, folder: Path) -> list[Path]:
    """Write the controller in all three formats into ``folder``; return the paths."""
    document = controller_document(controller, spec)
    json_path = folder / "controller.json"
    json_path.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
    arrays = {key: getattr(controller, key) for key in "ABCD"}
    if isinstance(controller, SampledLti):
        arrays["sample_time"] = np.array(controller.sample_time)
    names = {"inputs": np.array(document["inputs"]), "outputs": np.array(["u"])}
    np.savez(folder / "controller.npz", **arrays, **names)
    mat = BytesIO()
    io.savemat(
        mat,
        {**arrays, "inputs": np.array(document["inputs"], dtype=object), "outputs": "u"},
        do_compression=False,
        oned_as="column",
    )
    (folder / "controller.mat").write_bytes(MAT_DESCRIPTION.ljust(116) + mat.getvalue()[116:])
    return [folder / name for name in FORMATS]


def read_controller(path: str | Path) -> Lti:
    """Read a ``controller.json``, ``.npz`` or ``.mat`` written by seahinf.

    A discrete controller (``time_domain: "discrete"``, or a ``sample_time`` array) is
    returned as a :class:`~sea_hinf.sampled_plant.SampledLti`.

    Raises
    ------
    ValueError
        The file is not one of these formats or lacks a matrix.
    """
    path = Path(path)
    if path.suffix == ".json":
        data = json.loads(path.read_text(encoding="utf-8"))
        inputs = data.get("inputs")
    elif path.suffix == ".npz":
        with np.load(path, allow_pickle=False) as archive:
            data = {key: archive[key] for key in archive.files}
        inputs = [str(x) for x in data.get("inputs", [])]
    elif path.suffix == ".mat":
        data = io.loadmat(path, squeeze_me=False)
        inputs = [str(np.ravel(x)[0]) for x in np.ravel(data.get("inputs", []))]
    else:
        raise ValueError(f"{path}: not a controller file (expected .json, .npz or .mat)")
    missing = [key for key in "ABCD" if key not in data]
    if missing:
        raise ValueError(f"{path}: missing matrices {', '.join(missing)}")
    D = np.atleast_2d(np.asarray(data["D"], dtype=float))
    (p, m), n = D.shape, round(np.sqrt(np.asarray(data["A"]).size))
    A, B, C = (
        np.asarray(data[key], dtype=float).reshape(shape)
        for key, shape in (("A", (n, n)), ("B", (n, m)), ("C", (p, n)))
    )
    names = tuple(f"y_{name}" for name in inputs) if inputs else ()
    controller = Lti(A, B, C, D, names, ("u",), tuple(f"xk{i}" for i in range(n)))
    sample_time = data.get("sample_time")
    if path.suffix == ".json" and data.get("time_domain") != "discrete":
        sample_time = None  # a continuous controller.json has sample_time 0
    if sample_time is None:
        return controller
    return as_sampled(controller, float(np.ravel(sample_time)[0]))
