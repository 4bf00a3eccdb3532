"""A design's folder: the same files, byte for byte, whether the plots are drawn in one process
or split with a forked child (what ``seahinf synth`` does on a machine with two cores)."""

from __future__ import annotations

from sea_hinf.outputs.design_files import write_design_files
from tests.conftest import paper_design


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
