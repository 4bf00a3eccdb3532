"""The loop as it runs, in ``report.json`` and ``report.md``: what the rate adds.

With a control rate the report holds, beside the continuous analyses, those of the loop
that runs (its hold, sampler and computation delay): ``passivity_at_rate`` (the controller
that runs and the baseline's static gains at the same rate), ``saturation_at_rate``,
``uncertainty_at_rate`` (the spec's tolerance box in the loop that runs), and for a design
made at the rate (``design: sampled``) ``reduction_at_rate``. Coupled stability and margins
at the rate sit in :mod:`sea_hinf.outputs.coupled_report`.
"""

from __future__ import annotations

from sea_hinf.outputs.analysis_report import (
    reduction_document,
    reduction_lines,
    saturation_document,
    saturation_lines,
    uncertainty_document,
    uncertainty_lines,
)
from sea_hinf.outputs.coupled_report import (
    sampled_passivity_document,
    sampled_passivity_markdown,
)
from sea_hinf.outputs.documents import rate
from sea_hinf.quantities import Units
from sea_hinf.results import Design


def rate_documents(design: Design) -> dict:
    """Return the report.json keys of the loop that runs (each None when not analysed)."""
    units, impl = design.spec.units, design.spec.implementation
    runs, base = design.running, design.baseline_running
    return {
        "passivity_at_rate": {
            "hinf": sampled_passivity_document(runs.passivity, units),
            "baseline": sampled_passivity_document(base.passivity, units) if base else None,
        }
        if runs is not None
        else None,
        "saturation_at_rate": {
            **saturation_document(design.rate_saturation, units),
            "rate_hz": impl.control_rate_hz,
            "delay": impl.computation_delay,
        }
        if design.rate_saturation is not None
        else None,
        "uncertainty_at_rate": uncertainty_document(design.rate_uncertainty, units)
        if design.rate_uncertainty is not None
        else None,
        "reduction_at_rate": reduction_document(design.rate_reduction, units)
        if design.rate_reduction is not None
        else None,
    }


def passivity_at_rate_lines(report: dict, name: str) -> list[str]:
    """Return the report.md lines of the passivity of the loop that runs (none without)."""
    doc = report.get("passivity_at_rate")
    return sampled_passivity_markdown(doc["hinf"], doc["baseline"], name) if doc else []


def rate_analysis_lines(report: dict, units: Units) -> list[str]:
    """Return the "Analyses at the loop rate" section (none without a control rate)."""
    doc = report.get("saturation_at_rate")
    if not doc:
        return []
    where = f", in the loop at {rate(doc['rate_hz'])}, {doc['delay']} sample(s) late"
    box, reduction = report.get("uncertainty_at_rate"), report.get("reduction_at_rate")
    lines = ["## Analyses at the loop rate", ""]
    lines += reduction_lines(reduction, units) if reduction else []
    lines += saturation_lines(doc, units, where=where)
    return lines + (uncertainty_lines(box, units, where) if box else [])
