"""Is a loop safe to touch? Passivity, the environment class and the classical margins.

One result per closed loop (the H-infinity design's, the baseline's, any other controller's),
so that every report and the comparison show the same three answers for each controller.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from sea_hinf.analysis.coupled import (
    CoupledStability,
    EnvironmentClass,
    assess_coupled_stability,
)
from sea_hinf.analysis.margins import Margins, assess_margins
from sea_hinf.analysis.passivity import PassivityResult, assess_passivity
from sea_hinf.lti import Lti
from sea_hinf.plant import build_physical_loop_plant
from sea_hinf.settings import EnvironmentRange
from sea_hinf.spec import Spec


@dataclass(frozen=True)
class LoopSafety:
    """How one closed loop behaves in contact.

    Attributes
    ----------
    passivity
        Positive-real test of the admittance F_ext -> link velocity: stable against *every*
        passive environment when passive.
    coupled
        Stability against the spec's class of passive environments (exact in stiffness).
    margins
        Gain, phase and delay margins of the loop broken at the motor force.
    """

    passivity: PassivityResult
    coupled: CoupledStability
    margins: Margins


def assess_safety(
    spec: Spec,
    controller: Lti,
    loop: Lti,
    sense: Sequence[str] | None = None,
    verdicts: tuple[PassivityResult, CoupledStability] | None = None,
) -> LoopSafety:
    """Return the contact-safety verdicts of ``controller`` closed around ``spec``'s SEA.

    ``loop`` is the physical closed loop (F_ext first); ``sense`` names the controller's
    measurements when they are not the spec's sensors (the baseline's). ``verdicts``: the
    positive-real and class tests already run on this very ``loop`` against the spec's
    class (a safe design's last round, :class:`sea_hinf.passive_design.PassiveDesign`),
    taken as they are: the same deterministic tests again cost 1.5 s of a passive synth.
    """
    passivity, coupled = verdicts or (
        assess_passivity(loop),
        assess_coupled_stability(loop, environment_class(spec.environment)),
    )
    return LoopSafety(
        passivity=passivity,
        coupled=coupled,
        margins=assess_margins(build_physical_loop_plant(spec, sense), controller),
    )


def environment_class(environment: EnvironmentRange) -> EnvironmentClass:
    """Return the analysis' environment class of a spec's ``environment`` section."""
    return EnvironmentClass(
        mass=tuple(environment.mass),
        damping=tuple(environment.damping),
        stiffness=tuple(environment.stiffness),
        mass_points=environment.mass_points,
        damping_points=environment.damping_points,
    )
