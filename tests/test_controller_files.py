"""The controller files: equal controllers give equal bytes, in every format."""

from __future__ import annotations

import time

import pytest
from scipy import io

from sea_hinf.outputs.controller_files import FORMATS, write_controller
from tests.conftest import paper_design


def test_equal_controllers_give_equal_files(tmp_path, monkeypatch):
    """scipy's .mat header carried the time of writing (``Created on: ...``)."""
    design = paper_design(300)
    folders = []
    for clock in ("Sun Dec 13 10:00:00 2026", "Mon Dec 14 11:11:11 2026"):
        monkeypatch.setattr(time, "asctime", lambda clock=clock: clock)
        folders.append(tmp_path / clock.split()[0])
        folders[-1].mkdir()
        write_controller(design.controller, design.spec, folders[-1])
    for name in FORMATS:
        assert (folders[0] / name).read_bytes() == (folders[1] / name).read_bytes(), name
    assert io.loadmat(folders[0] / "controller.mat")["A"].shape == design.controller.A.shape


@pytest.mark.parametrize("name", FORMATS)
def test_no_file_names_the_time(tmp_path, name):
    design = paper_design(300)
    write_controller(design.controller, design.spec, tmp_path)
    assert time.strftime("%Y").encode() not in (tmp_path / name).read_bytes()[:200]
