"""The stiffness certificate at the rate: its cost against the sampled class test.

For the paper's sampled designs (``design: sampled``, one sample late) at 1 kHz and, for
k_des 3000 N/m, 5 kHz, against the default class (21 x 5 lines of constant mass and
damping), and for k_des 300 N/m against the class from 1 N s/m of contact damping, which it
meets (so that every line is proven to the class's stiffest, not to a wall): CPU seconds of
the class test on its grid with the walls solved, and with every stiffness between the grid
points proven (``environment.certify_stiffness``), with BLAS on one thread as ``synth``
runs; how many intervals the proof tested, and how close to its wall the least-proven line
got. Run: ``python benchmarks/certificate_bench.py`` (writes ``results/certificate.json``
and ``.md``); ``make bench`` calls ``measure()``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

from sea_hinf.analysis import rate_coupling, stiffness_certificate
from sea_hinf.analysis.rate_coupling import assess_rate_coupling
from sea_hinf.analysis.safety import environment_class
from sea_hinf.loading import load_spec, packaged_spec_paths
from sea_hinf.pipeline import design
from sea_hinf.reproducible import single_threaded_blas

CASES = (("paper-k300", 1000.0, 0.0), ("paper-k3000", 1000.0, 0.0), ("paper-k4500", 1000.0, 0.0),
         ("paper-k3000", 5000.0, 0.0), ("paper-k300", 1000.0, 1.0))  # fmt: skip
"""(spec, rate in Hz, the class's least contact damping in N s/m): the last is a class the
design meets on the grid, where a verdict "stable" needs every line proven to the class's
stiffest."""
RESULTS = Path(__file__).resolve().parent / "results"


@single_threaded_blas
def measure() -> dict:
    """Return, per case, the grid's and the certificate's CPU seconds and the proof's reach."""
    paths = {p.stem: p for p in packaged_spec_paths()}
    rows = {}
    for case, rate, least_damping in CASES:
        data = load_spec(paths[case]).model_dump()
        data["implementation"].update(
            {"control_rate_hz": rate, "design": "sampled", "computation_delay": 1}
        )
        d = design(type(load_spec(paths[case])).model_validate(data))
        spec, K, T = d.spec, d.synthesis.controller, d.synthesis.sample_time
        environment = environment_class(spec.environment)
        environment = dataclasses.replace(
            environment,
            damping=(max(least_damping, environment.damping[0]), environment.damping[1]),
        )
        cpu = time.process_time()
        grid = assess_rate_coupling(spec, K, T, 1, environment)
        grid_cpu = time.process_time() - cpu
        tested = [0]
        original = rate_coupling.certify_intervals

        def counted(*args, original=original, tested=tested):
            tested[0] += len(args[0])
            return original(*args)

        rate_coupling.certify_intervals = counted
        try:
            cpu = time.process_time()
            proven = assess_rate_coupling(spec, K, T, 1, environment, certify=True)
            proof_cpu = time.process_time() - cpu
        finally:
            rate_coupling.certify_intervals = original
        high = environment.stiffness[1]
        gaps = [
            0.0 if math.isinf(end) else float(((high if math.isinf(wall) else wall) - end) / end)
            for (_, _, wall), end in zip(proven.walls, proven.certified, strict=True)
        ]
        name = f"{case} at {rate / 1000:g} kHz" + (
            f", contact damping from {least_damping:g} N s/m" if least_damping else ""
        )
        rows[name] = {
            "stable": bool(proven.stable),
            "lines": len(proven.walls),
            "grid_cpu_seconds": grid_cpu,
            "certified_cpu_seconds": proof_cpu,
            "intervals_tested": tested[0],
            "most_tests_a_line": stiffness_certificate.MOST_TESTS,
            "largest_relative_gap_below_a_wall": float(max(gaps)),
            "lines_proven_to_within_1e-6": int(sum(gap <= 1e-6 for gap in gaps)),
            "same_verdict_and_walls": bool(
                grid.walls == proven.walls and grid.stable == proven.stable
            ),
        }
    return rows


def table(rows: dict) -> list[str]:
    """The results as a Markdown table."""
    lines = [
        "| case | lines | stable | grid, CPU s | proven, CPU s | intervals tested | lines proven "
        "to within 1e-6 of the wall | largest gap below a wall | same verdict and walls |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for case, row in rows.items():
        lines.append(
            f"| {case} | {row['lines']} | {row['stable']} | {row['grid_cpu_seconds']:.2f} | "
            f"{row['certified_cpu_seconds']:.1f} | {row['intervals_tested']} | "
            f"{row['lines_proven_to_within_1e-6']} | "
            f"{row['largest_relative_gap_below_a_wall']:.1e} | {row['same_verdict_and_walls']} |"
        )
    return lines


if __name__ == "__main__":
    results = measure()
    (RESULTS / "certificate.json").write_text(json.dumps(results, indent=2) + "\n")
    text = "# The stiffness certificate at the rate\n\n" + "\n".join(table(results)) + "\n"
    (RESULTS / "certificate.md").write_text(text)
    print(text)
