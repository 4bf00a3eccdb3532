"""YAML (or plain data) to :class:`~sea_hinf.spec.Spec`, with located error messages.

This is the only module that reads specs. Every failure raises
:class:`~sea_hinf.errors.SpecError` whose issues name the file, the field path
(``weights.sense[1]``) and, where the YAML says it, the line.
"""

from __future__ import annotations

import os
import re
import stat
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from sea_hinf.errors import SpecError, SpecIssue
from sea_hinf.spec import MAX_NAME_LENGTH, NAME_PATTERN, Spec
from sea_hinf.spec_errors import LineMap, issues_from, line_of, render_path
from sea_hinf.spec_fields import MAX_MAGNITUDE

SPEC_SUFFIXES = (".yaml", ".yml")
MAX_BYTES = 1 << 20
"""Largest spec file read, bytes (1 MiB): a spec is a few kB; a bigger file is not one."""
MAX_NODES = 10_000
"""Most values a spec's YAML may hold or expand to (a spec has a few dozen). Checked while
composing, before any Python object is built, and again while aliases are expanded: they
can blow a small file up exponentially."""
MAX_DEPTH = 32
"""Deepest nesting of YAML collections accepted (a spec nests at most 5 levels)."""
MAX_NUMBER_LENGTH = 100
"""Longest number accepted, characters; Python refuses to convert integers of over 4300
digits, and no number of even 100 digits is within a spec's bounds."""
_YAML12_FLOAT = re.compile(r"^[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)[eE][-+]?[0-9]+$")
"""YAML 1.2 floats with an exponent that YAML 1.1 (PyYAML) reads as strings: ``1e9``,
``1.0e9``, ``1e-6`` (1.1 asks for a dot and a signed exponent: ``1.0e+9``)."""
_NUMBER_TAGS = ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")


class SpecLoader(yaml.SafeLoader):
    """PyYAML's safe loader with YAML 1.2 exponent floats and bounds on the document.

    ``1e9`` and ``1.0e9`` are numbers wherever they appear (YAML 1.1 would make them
    strings, which some fields would convert and others refuse). Composing stops at
    :data:`MAX_NODES` nodes or :data:`MAX_DEPTH` levels, before the document is built.
    """

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self.nodes = 0
        self.depth = 0

    def compose_node(self, parent: yaml.Node | None, index: object) -> yaml.Node:
        """Compose one node, counting it against the node and depth budgets."""
        self.nodes += 1
        self.depth += 1
        try:
            if self.nodes > MAX_NODES or self.depth > MAX_DEPTH:
                line = self.peek_event().start_mark.line + 1
                message = (
                    f"the YAML holds more than {MAX_NODES} values; a spec has a few dozen"
                    if self.nodes > MAX_NODES
                    else f"the YAML is nested too deeply to be a spec (over {MAX_DEPTH} levels)"
                )
                raise _ShapeError(SpecIssue("", message, line))
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


SpecLoader.add_implicit_resolver("tag:yaml.org,2002:float", _YAML12_FLOAT, list("-+.0123456789"))


def load_spec(path: str | Path) -> Spec:
    """Read and validate one spec file.

    Parameters
    ----------
    path
        A YAML file. A missing ``name`` defaults to the file's stem.

    Raises
    ------
    SpecError
        The file cannot be read, is not YAML, or does not describe a valid spec.
    """
    path = Path(path)
    text = _read_text(path)
    return parse_spec(text, source=str(path), default_name=_default_name(path))


def load_spec_data(path: str | Path) -> tuple[Spec, dict]:
    """Read one spec file as :func:`load_spec` does; return the spec and its data as read.

    For a caller that writes the spec back with some fields changed (``seahinf tune``'s
    ``tuned.yaml``): the data has the user's fields only, the defaults left out.
    """
    path = Path(path)
    data, lines = _parse_yaml(_read_text(path), str(path))
    if isinstance(data, dict) and "name" not in data:
        data = {"name": _default_name(path), **data}
    return spec_from_data(data, source=str(path), lines=lines), data


def parse_spec(text: str, source: str | None = None, default_name: str | None = None) -> Spec:
    """Validate a spec given as YAML text; ``source`` names it in messages."""
    data, lines = _parse_yaml(text, source)
    if isinstance(data, dict) and default_name and "name" not in data:
        data = {"name": default_name, **data}
    return spec_from_data(data, source=source, lines=lines)


def spec_from_data(data: Any, source: str | None = None, lines: LineMap | None = None) -> Spec:
    """Validate a spec given as plain data (a dict as YAML would give)."""
    if data is None:
        raise SpecError(
            [SpecIssue("", "the spec is empty; expected a mapping with name, actuator, target")],
            source,
        )
    if not isinstance(data, Mapping):
        kind = "a list" if isinstance(data, list) else f"a {type(data).__name__}"
        raise SpecError(
            [
                SpecIssue(
                    "", f"the spec must be a mapping of sections, not {kind}", line_of(lines, ())
                )
            ],
            source,
        )
    try:
        return Spec.model_validate(dict(data))
    except ValidationError as exc:
        raise SpecError(issues_from(exc, lines or {}), source) from None


def spec_json_schema() -> dict:
    """Return the JSON Schema (draft 2020-12) of a spec file, from the pydantic models.

    For editors: YAML language servers use it to complete and check specs as they are
    typed. It checks structure, types and bounds; rules across fields (a proper, stable
    target, sensor-noise count) are checked only by :func:`spec_from_data`. ``name`` is
    optional because :func:`load_spec` defaults it to the file's stem.
    """
    schema = Spec.model_json_schema()
    schema["required"] = [key for key in schema["required"] if key != "name"]
    name = schema["properties"]["name"]
    name["description"] += " Default: the spec file's stem."
    name.update(pattern=NAME_PATTERN.pattern, maxLength=MAX_NAME_LENGTH)
    schema["title"] = "seahinf design spec"
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}


def packaged_spec_paths() -> list[Path]:
    """Return the paper's specs that ship inside the package (the embedded default)."""
    folder = resources.files("sea_hinf") / "specs"
    return sorted(Path(str(p)) for p in folder.iterdir() if p.name.endswith(SPEC_SUFFIXES))


def find_spec_files(paths: list[Path]) -> list[Path]:
    """Expand folders into the ``*.yaml``/``*.yml`` files below them, sorted; keep files.

    Raises
    ------
    SpecError
        A path does not exist (a mistyped folder is bad input, not a spec that failed).
    """
    missing = [path for path in paths if not path.exists()]
    if missing:
        issue = SpecIssue("", "no such file or folder")
        raise SpecError.merge([SpecError([issue], str(path)) for path in missing])
    found: list[Path] = []
    for path in paths:
        if path.is_dir():
            found.extend(p for p in sorted(path.rglob("*")) if p.suffix in SPEC_SUFFIXES)
        else:
            found.append(path)
    return found


def _default_name(path: Path) -> str:
    return re.sub(r"[^A-Za-z0-9._-]", "-", path.stem).lstrip("._-") or "spec"


def _read_text(path: Path) -> str:
    """Read at most :data:`MAX_BYTES` of a regular file, refusing FIFOs and devices unread.

    The file is opened non-blocking (a FIFO without a writer would block the open) and
    its kind is checked on the open file, so it cannot be swapped in between.
    """

    def fail(message: str) -> SpecError:
        return SpecError([SpecIssue("", message)], str(path))

    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        try:
            kind = _file_kind(os.fstat(fd).st_mode)
            if kind:
                raise fail(f"is {kind}, not a spec file")
            with os.fdopen(fd, "rb", closefd=False) as file:
                raw = file.read(MAX_BYTES + 1)
        finally:
            os.close(fd)
    except FileNotFoundError:
        raise fail("no such file") from None
    except PermissionError:
        raise fail("cannot be read: permission denied") from None
    except OSError as exc:
        raise fail(f"cannot be read: {exc.strerror or exc}") from None
    if len(raw) > MAX_BYTES:
        raise fail(f"is larger than {MAX_BYTES // 2**20} MiB, too large for a spec")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise SpecError(
            [SpecIssue("", f"is not UTF-8 text (byte 0x{raw[exc.start]:02x})", line)], str(path)
        ) from None


def _file_kind(mode: int) -> str:
    """Return what a file that is not a regular file is ('' for a regular file)."""
    kinds = (
        (stat.S_ISREG, ""),
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a named pipe (FIFO)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
    )
    return next((kind for test, kind in kinds if test(mode)), "not a regular file")


def _parse_yaml(text: str, source: str | None) -> tuple[Any, LineMap]:
    try:
        loader = SpecLoader(text)
    except yaml.reader.ReaderError as exc:  # checked on construction, before any parsing
        line = text[: exc.position].count("\n") + 1
        message = f"contains a character YAML does not allow (#x{exc.character:04x})"
        raise SpecError([SpecIssue("", message, line)], source) from None
    try:
        node = loader.get_single_node()
        if node is None:
            return None, {}
        lines: LineMap = {}
        duplicates: list[SpecIssue] = []
        _map_lines(node, (), lines, duplicates)
        if duplicates:
            raise SpecError(duplicates, source)
        return loader.construct_document(node), lines
    except _ShapeError as exc:
        raise SpecError([exc.issue], source) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        message = f"YAML syntax error: {exc.problem or exc.context}"
        start = exc.context_mark
        if exc.problem and exc.context and start and mark and start.line != mark.line:
            message += f" ({exc.context} that starts on line {start.line + 1})"
        raise SpecError([SpecIssue("", message, mark.line + 1 if mark else None)], source) from None
    except yaml.YAMLError as exc:
        raise SpecError([SpecIssue("", f"YAML error: {exc}")], source) from None
    finally:
        loader.dispose()


class _ShapeError(Exception):
    """YAML that is well-formed but cannot be a spec: recursive, huge, deep, non-name keys."""

    def __init__(self, issue: SpecIssue) -> None:
        self.issue = issue


def _map_lines(
    node: yaml.Node,
    path: tuple,
    lines: LineMap,
    duplicates: list[SpecIssue],
    parents: frozenset[int] = frozenset(),
) -> None:
    line = node.start_mark.line + 1
    if id(node) in parents:
        raise _ShapeError(SpecIssue(render_path(path), "a YAML alias refers to itself", line))
    if len(lines) > MAX_NODES:
        raise _ShapeError(
            SpecIssue("", f"the YAML expands to more than {MAX_NODES} values (through aliases?)")
        )
    number = isinstance(node, yaml.ScalarNode) and node.tag in _NUMBER_TAGS
    if number and len(node.value) > MAX_NUMBER_LENGTH:  # refused before Python converts it
        message = (
            f"a number {len(node.value)} characters long is out of range "
            f"(magnitudes up to {MAX_MAGNITUDE:g})"
        )
        raise _ShapeError(SpecIssue(render_path(path), message, line))
    lines[path] = line
    parents = parents | {id(node)}
    if isinstance(node, yaml.MappingNode):
        seen: set = set()
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise _ShapeError(
                    SpecIssue(
                        render_path(path), "keys must be plain names", key_node.start_mark.line + 1
                    )
                )
            key = key_node.value
            if key in seen:
                duplicates.append(
                    SpecIssue(
                        render_path((*path, key)), "duplicate key", key_node.start_mark.line + 1
                    )
                )
            seen.add(key)
            lines[(*path, key, "<key>")] = key_node.start_mark.line + 1
            _map_lines(value_node, (*path, key), lines, duplicates, parents)
    elif isinstance(node, yaml.SequenceNode):
        for index, item in enumerate(node.value):
            _map_lines(item, (*path, index), lines, duplicates, parents)
