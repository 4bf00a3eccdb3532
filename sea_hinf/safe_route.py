"""The safe route of a design: the controller ``synthesis.passive`` asks for.

``passive: true`` delivers a positive-real controller, ``passive: environment`` one stable
against the spec's environment class (:func:`sea_hinf.passive_design.design_passive`); the
bound no passive controller can beat is checked first, and a failure says which mode and
objective failed and what to try instead.
"""

from __future__ import annotations

from sea_hinf.errors import InfeasibleError
from sea_hinf.passive_design import PassiveDesign, design_passive
from sea_hinf.spec import Spec

PASSIVE_MODES = {True: "passive", "environment": "coupled"}
"""``synthesis.passive`` -> the mode of :func:`sea_hinf.passive_design.design_passive`."""


def check_passive_bound(spec: Spec) -> None:
    """Refuse ``passive: true`` for a target stiffer than the series spring (no damper).

    No causal controller renders a stiffness above the series spring's passively (IEEE
    Transactions on Haptics 2023, doi 10.1109/TOH.2023.3260063); designed anyway, an
    8000 N/m target on a 5500 N/m spring tracked with 201 % error and was delivered.

    Raises
    ------
    InfeasibleError
        Before anything passive is designed, with the bound and the ways around it.
    """
    if spec.synthesis.passive is not True or spec.sea.spring_damping > 0:
        return
    k_des, k_s = spec.target.static_stiffness(), spec.actuator.spring_stiffness
    if k_des > k_s:
        unit = spec.units.stiffness.unit
        raise InfeasibleError(
            f"no passive controller renders a stiffness above the series spring's (target "
            f"{k_des:g} {unit} > spring {k_s:g} {unit}; IEEE Transactions on Haptics 2023, "
            "doi 10.1109/TOH.2023.3260063)",
            "lower target.stiffness to the spring's or less, use synthesis.passive: "
            "environment (stable against the spec's environment class only), or add "
            "actuator.spring_damping",
        )


def design_safe(spec: Spec) -> PassiveDesign:
    """Design the controller ``synthesis.passive`` asks for (passive or class-coupled-stable).

    Raises
    ------
    InfeasibleError
        When the passive design fails; the message says which mode and objective failed.
    """
    check_passive_bound(spec)
    mode = PASSIVE_MODES[spec.synthesis.passive]
    objective = spec.synthesis.passive_objective
    try:
        return design_passive(spec, mode=mode, objective=objective)
    except InfeasibleError as exc:
        other = "weighted" if objective == "step" else "step"
        raise InfeasibleError(
            f"no {mode} controller found (synthesis.passive: "
            f"{'true' if mode == 'passive' else 'environment'}, passive_objective: "
            f"{objective}): {exc.message}",
            f"{exc.hint}; or try synthesis.passive_objective: {other}"
            + ("" if mode == "coupled" else ", or synthesis.passive: environment"),
        ) from exc
