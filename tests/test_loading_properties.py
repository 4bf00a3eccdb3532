"""Property-based: whatever the input, the loader raises only SpecError and the CLI's
``validate`` ends with exit code 0, 1 or 2, never an internal error or a traceback."""

from __future__ import annotations

import contextlib
import copy

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from sea_hinf.cli import app
from sea_hinf.errors import SpecError
from sea_hinf.loading import parse_spec, spec_from_data
from tests.conftest import SPECS

PAPER_TEXT = (SPECS / "paper-k3000.yaml").read_text()
PAPER_DATA = yaml.safe_load(PAPER_TEXT)
FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

YAML_BITS = st.sampled_from(
    [":", " ", "\n", "\t", "-", "[", "]", "{", "}", ",", "#", "&a", "*a", "!", "'", '"', "|",
     ">", "?", "0", "1e300", ".nan", "-.inf", "yes", "null", "~", "%", "@", "\\", "\x00", "é"]
)  # fmt: skip
VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 5e-324, 1e300, 1e9, 1e-12, -1.0]),
    st.text(max_size=20),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=6),
    st.lists(st.text(max_size=8), max_size=4),
    st.dictionaries(st.text(max_size=8), st.floats(), max_size=3),
)


def assert_loads_or_spec_error(load, value) -> None:
    try:
        load(value)
    except SpecError as exc:
        assert exc.issues and all(issue.message for issue in exc.issues)


@FAST
@given(st.text(max_size=300))
def test_any_text(text):
    assert_loads_or_spec_error(parse_spec, text)


@FAST
@given(
    st.lists(st.tuples(st.integers(0, len(PAPER_TEXT)), st.integers(0, 8), YAML_BITS), max_size=6)
)
def test_mutated_yaml_text(edits):
    text = PAPER_TEXT
    for position, length, insert in edits:
        text = text[:position] + insert + text[position + length :]
    assert_loads_or_spec_error(parse_spec, text)


def paths(data, prefix=()):
    """Every key path of nested dicts and lists."""
    if isinstance(data, dict):
        items = data.items()
    elif isinstance(data, list):
        items = enumerate(data)
    else:
        return
    for key, value in items:
        yield (*prefix, key)
        yield from paths(value, (*prefix, key))


PAPER_PATHS = list(paths(PAPER_DATA))


@st.composite
def mutated_data(draw):
    data = copy.deepcopy(PAPER_DATA)
    for _ in range(draw(st.integers(1, 4))):
        path = draw(st.sampled_from(PAPER_PATHS))
        parent = data
        for key in path[:-1]:
            try:
                parent = parent[key]
            except (KeyError, IndexError, TypeError):
                break
        else:
            action = draw(st.sampled_from(["delete", "replace", "add"]))
            key = path[-1]
            if action == "delete" and isinstance(parent, dict):
                parent.pop(key, None)
            elif action == "add" and isinstance(parent, dict):
                parent[draw(st.text(min_size=1, max_size=10))] = draw(VALUES)
            elif isinstance(parent, dict | list):
                with contextlib.suppress(IndexError, TypeError):
                    parent[key] = draw(VALUES)
    return data


@FAST
@given(mutated_data())
def test_mutated_data(data):
    assert_loads_or_spec_error(spec_from_data, data)


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(mutated_data())
def test_cli_validate_never_fails_internally(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("spec") / "spec.yaml"
    try:
        text = yaml.safe_dump(data, allow_unicode=True)
    except yaml.YAMLError:
        return
    path.write_text(text, encoding="utf-8")
    result = CliRunner().invoke(app, ["validate", str(path)])
    assert result.exit_code in (0, 1, 2), result.output
    assert "internal error" not in result.output and "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
