"""What the gamma search hands SB10FD and its certificates: the plant's realizations (one
per measurement scaling) and its sensor subsets (the position sensors alone).

Split from :mod:`sea_hinf.synthesis.search`, which calls them; no solver is called here.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from sea_hinf.lti import Lti
from sea_hinf.plant import GeneralizedPlant
from sea_hinf.spec_fields import STATE_NAMES
from sea_hinf.synthesis.norms import balance_states


def build_formulations(plant: GeneralizedPlant) -> list[tuple[str, Lti, np.ndarray]]:
    """Return the realizations handed to SB10FD, with the measurement scaling of each.

    First the state-balanced plant; then, if any sensor's noise is not 1, the plant
    with each measurement divided by its noise level (rounded to a power of two, so
    D21's noise block is about the identity) and balanced again. The controller of a
    scaled plant is ``K_s S``: its input matrices are multiplied back by the scaling.
    """
    ones = np.ones(plant.n_measurements)
    unit = 2.0 ** np.round(-np.log2(np.asarray(plant.noise, dtype=float)))
    scalings = [("balanced plant", ones)]
    if not np.array_equal(unit, ones):
        scalings.append(("measurements scaled to unit noise", unit))
    forms = []
    for label, scale in scalings:
        rows = np.concatenate([np.ones(plant.n_performance), scale])[:, None]
        sys = plant.system
        scaled = replace(sys, C=sys.C * rows, D=sys.D * rows)
        forms.append((label, scaled.rescaled(balance_states(scaled)), scale))
    return forms


def find_position_sensors(plant: GeneralizedPlant) -> list[int]:
    """Return the measurements that read no velocity (their C2 rows have no velocity)."""
    sys = plant.system
    velocities = [sys.states.index(name) for name in (STATE_NAMES[1], STATE_NAMES[3])]
    C2 = sys.C[plant.n_performance :]
    return [i for i in range(plant.n_measurements) if not np.any(C2[i, velocities])]


def select_sensors(plant: GeneralizedPlant, keep: list[int]) -> GeneralizedPlant:
    """Return the plant with only the measurements ``keep`` (and their noise inputs).

    The one place that slices the plant's partitions by index: inputs are
    ``[other exogenous, noise per sensor, control]``, outputs ``[performance, sensors]``.
    """
    sys, n_z, n_w, p = plant.system, plant.n_performance, plant.n_exogenous, plant.n_measurements
    n_other = n_w - p
    rows = [*range(n_z), *(n_z + i for i in keep)]
    cols = [*range(n_other), *(n_other + i for i in keep), *range(n_w, n_w + plant.n_control)]
    system = Lti(
        sys.A, sys.B[:, cols], sys.C[rows], sys.D[np.ix_(rows, cols)],
        tuple(sys.inputs[j] for j in cols), tuple(sys.outputs[i] for i in rows), sys.states,
    )  # fmt: skip
    return replace(
        plant, system=system, exogenous=system.inputs[: n_other + len(keep)],
        measurements=system.outputs[n_z:], noise=np.asarray(plant.noise)[keep],
        sensors=tuple(plant.sensors[i] for i in keep),
    )  # fmt: skip


def pad_controller(controller: Lti, keep: list[int], plant: GeneralizedPlant) -> Lti:
    """Return ``controller`` (on the measurements ``keep``) with zero gains on the others."""
    B = np.zeros((controller.order, plant.n_measurements))
    D = np.zeros((controller.D.shape[0], plant.n_measurements))
    B[:, keep], D[:, keep] = controller.B, controller.D
    inputs = plant.system.outputs[plant.n_performance :]
    return replace(controller, B=B, D=D, inputs=inputs)
