"""The loop as it runs: a discrete controller, the SEA's hold and sampler, the delay.

What every route's controller is checked on once it runs at ``control_rate_hz`` (the
sampled design itself, the continuous one discretized, the baseline's static gains at the
same rate): its coupled stability against the spec's class at the rate
(:mod:`sea_hinf.analysis.rate_coupling`), its margins
(:mod:`sea_hinf.analysis.sampled_margins`) and the passivity of its admittance
(:mod:`sea_hinf.analysis.sampled_passivity`), computed the same way for each.
"""

from __future__ import annotations

from dataclasses import dataclass

from sea_hinf.analysis.margins import Margins
from sea_hinf.analysis.rate_coupling import RateCoupling, assess_rate_coupling
from sea_hinf.analysis.safety import environment_class
from sea_hinf.analysis.sampled_margins import assess_sampled_margins
from sea_hinf.analysis.sampled_passivity import SampledPassivity, assess_sampled_passivity
from sea_hinf.lti import Lti
from sea_hinf.spec import Spec


@dataclass(frozen=True)
class AsItRuns:
    """One discrete controller's safety evidence in the loop that runs.

    Attributes
    ----------
    coupling
        Against the spec's environment class at the rate, with the delay (every stiffness
        proven with ``environment.certify_stiffness``).
    margins
        Gain, phase and delay margins of the loop broken at the commanded motor force.
    passivity
        The admittance F_ext -> link velocity, passive or not (lifted).
    """

    coupling: RateCoupling
    margins: Margins
    passivity: SampledPassivity


def assess_as_it_runs(spec: Spec, controller: Lti, sample_time: float, delay: int) -> AsItRuns:
    """Return the evidence of ``controller`` run every ``sample_time`` s, ``delay`` late.

    ``spec`` carries the controller's sensors (for the baseline: the spec with the
    baseline's sensors, :meth:`sea_hinf.spec.Spec.with_sensors`).
    """
    environment = environment_class(spec.environment)
    return AsItRuns(
        assess_rate_coupling(
            spec,
            controller,
            sample_time,
            delay,
            environment,
            certify=spec.environment.certify_stiffness,
        ),
        assess_sampled_margins(spec, controller, sample_time, delay),
        assess_sampled_passivity(spec, controller, sample_time, delay),
    )
