"""A design's folder: the same files, byte for byte, whether the plots are drawn in one process
or split with a forked child (what ``seahinf synth`` does on a machine with two cores)."""

from __future__ import annotations

import pytest

from sea_hinf import pipeline
from sea_hinf.outputs.design_files import write_design_files
from tests.conftest import PAPER_STIFFNESS, paper_design, spec_with


def test_split_plots_write_the_same_files(tmp_path):
    design = paper_design(3000)
    alone, split = tmp_path / "alone", tmp_path / "split"
    alone.mkdir()
    split.mkdir()
    first = write_design_files(design, alone, plots=True)
    second = write_design_files(design, split, plots=True, split_plots=True)
    assert first == second
    names = sorted(p.name for p in alone.iterdir())
    assert names == sorted(p.name for p in split.iterdir())
    assert sum(name.endswith(".png") for name in names) >= 7
    for name in names:
        assert (alone / name).read_bytes() == (split / name).read_bytes(), name


@pytest.mark.parametrize("k_des", PAPER_STIFFNESS)
def test_a_sampled_design_writes_its_plots(tmp_path, k_des):
    """Issue 29: ``design: sampled`` with plots ended in exit 3 (the analysis plots read the
    analyses a sampled design does not run)."""
    implementation = {"control_rate_hz": 1000, "design": "sampled", "computation_delay": 1}
    design = pipeline.design(spec_with(k_des, implementation=implementation))
    report = write_design_files(design, tmp_path, plots=True)
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert {"step.png", "force.png"} <= set(pngs) and set(report["plots"]) <= set(pngs)
    assert "coupled.png" in report["plots"]  # issue 29: the walls at the rate, drawn
    assert "passivity_at_rate.png" in report["plots"]  # and the admittance as it runs
    saturation = report["saturation_at_rate"]  # issue 29: the clip in the loop that runs
    assert saturation["rate_hz"] == 1000 and saturation["delay"] == 1
    assert not saturation["saturated"] and saturation["clipped"] == saturation["linear"]
    assert all((tmp_path / name).stat().st_size > 1000 for name in pngs)


def test_a_continuous_design_stable_in_its_class_writes_its_plots(tmp_path):
    """``coupled.png`` of a continuous design with no control rate that is stable in its
    class read the rate's verdict before setting it: exit 3 on ``specs/k3000-passive.yaml``
    (found by make oracle). Paper k_des 3000 N/m against contacts of 100 N s/m is such a
    design, and its plot's title says so."""
    design = pipeline.design(spec_with(3000, environment={"damping": [100.0, 100.0]}))
    assert design.analysis.safety.coupled.stable and design.running is None
    report = write_design_files(design, tmp_path, plots=True)
    assert "coupled.png" in report["plots"] and (tmp_path / "coupled.png").stat().st_size > 1000


@pytest.mark.parametrize(("box", "ticks"), [((0.0, 0.0, 2e5), [0.0]), ((5.0, 5.0, 1e6), [5.0])])
def test_a_class_of_one_mass_is_a_column_at_that_mass(monkeypatch, tmp_path, box, ticks):
    """coupled.png of a class with one mass (``environment.mass: [m, m]``): the class is a
    column around m, the axis's only tick (a band of no width did not show, and the axis
    reached -0.055 kg for a class at 0 kg)."""
    import numpy as np

    from sea_hinf.outputs import plots

    drawn = {}
    monkeypatch.setattr(plots, "save_figure", lambda fig, path: drawn.setdefault("fig", fig))
    traces = [plots.Trace(np.array([box[0]]), np.array([np.inf]), "loop at 1 kHz", "rate")]
    plots.plot_boundary(traces, box, ("mass", "wall"), "one mass", tmp_path / "c.png")
    ax = drawn["fig"].axes[0]
    low, high = ax.get_xlim()
    assert low < box[0] < high and ax.get_xticks().tolist() == ticks
    band = ax.collections[0].get_paths()[0].vertices[:, 0]
    assert low < band.min() < box[0] < band.max() < high
