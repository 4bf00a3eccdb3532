"""``constraints.txt``, the versions ``make`` installs (and so CI), pins every dependency that
``pyproject.toml`` declares, runtime and ``dev``, each inside its declared range: a
dependency added without a pin would float with PyPI again."""

from __future__ import annotations

import sys

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

from tests.conftest import ROOT


def _pins() -> dict[str, Version]:
    """Every pin that applies to the Python running the tests (their markers say which)."""
    pins = {}
    for line in (ROOT / "constraints.txt").read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith("#"):
            pin = Requirement(line)
            (spec,) = pin.specifier  # exactly one clause, and it is ==
            assert spec.operator == "==", f"constraints.txt: {line!r} is not a 'name==version' pin"
            if pin.marker is None or pin.marker.evaluate():
                pins[canonicalize_name(pin.name)] = Version(spec.version)
    return pins


@pytest.mark.skipif(sys.version_info[:2] != (3, 11), reason="the pins are for Python 3.11")
def test_every_declared_dependency_is_pinned_in_its_range():
    import tomllib  # Python 3.11 and newer

    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    declared = [*project["dependencies"], *project["optional-dependencies"]["dev"]]
    pins = _pins()
    for text in declared:
        requirement = Requirement(text)
        name = canonicalize_name(requirement.name)
        assert name in pins, f"{requirement.name} is declared but not pinned in constraints.txt"
        assert pins[name] in requirement.specifier, f"{name}=={pins[name]} outside {text!r}"
