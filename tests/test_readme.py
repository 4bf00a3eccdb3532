"""The README's Python API example runs as written (from a folder holding ``specs/``)."""

from __future__ import annotations

import contextlib
import io
import re

from tests.conftest import ROOT


def readme_block(heading: str, language: str = "python") -> str:
    """Return the first ``language`` code block below the README heading ``heading``."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    match = re.search(rf"^## {re.escape(heading)}\n.*?^```{language}\n(.*?)^```", text, re.M | re.S)
    assert match, f"no {language} block under '## {heading}' in README.md"
    return match.group(1)


def test_python_api_example_runs(tmp_path, monkeypatch):
    (tmp_path / "specs").symlink_to(ROOT / "specs")
    monkeypatch.chdir(tmp_path)
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(compile(readme_block("Python API"), "README.md", "exec"), {"__name__": "readme"})
    assert "verified norm" in printed.getvalue()
    assert (tmp_path / "out" / "k1000" / "controller.mat").is_file()
    assert "['y_motor_position', 'y_link_position'] -> ['u']" in printed.getvalue()
