"""pydantic's validation errors in the user's terms: ``field.path: message`` at a YAML line.

Used by :mod:`sea_hinf.loading` (the only reader of specs) to turn every validation error
into a :class:`~sea_hinf.errors.SpecIssue` with the field's path, a message that says what
to change ("did you mean", the reason for a bound) and, where known, the line.
"""

from __future__ import annotations

import difflib
import re
import typing
from typing import Any

from pydantic import BaseModel, ValidationError

from sea_hinf.actuators import COUNTERPARTS
from sea_hinf.errors import SpecIssue
from sea_hinf.spec import Spec
from sea_hinf.spec_fields import MAX_PHASE_MARGIN, MIN_MAGNITUDE, MIN_RATE_HZ, FieldError

LineMap = dict[tuple, int]
"""YAML line of each field path (and of each key, under the path plus ``"<key>"``)."""
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_TYPE_MISMATCHES = {
    "float_type", "float_parsing", "int_type", "int_parsing", "list_type", "dict_type",
    "model_type", "model_attributes_type", "string_type",
}  # fmt: skip
_LOWER_BOUND_REASONS = {
    MIN_MAGNITUDE: "SI units: a value this small is almost certainly a unit slip",
    MIN_RATE_HZ: "Hz: no slower loop controls an actuator; a unit slip?",
}
"""Why a ``>=`` bound is what it is, by bound (see the constants in :mod:`sea_hinf.spec`)."""
_UPPER_BOUND_REASONS = {MAX_PHASE_MARGIN: "degrees: no loop has a larger phase margin"}
"""Why a ``<=`` bound is what it is, by bound."""


def issues_from(exc: ValidationError, lines: LineMap) -> list[SpecIssue]:
    """Return one issue per field path, in line order."""
    issues: dict[str, SpecIssue] = {}
    for error in _without_union_mismatches(exc.errors(include_url=False)):
        raw = error["loc"]
        cause = error.get("ctx", {}).get("error")
        if error["type"] == "extra_forbidden":  # keep the user's key, whatever its spelling
            loc = (*_field_loc(raw[:-1]), raw[-1])
        else:
            loc = (*_field_loc(raw), *(cause.loc if isinstance(cause, FieldError) else ()))
        path = render_path(loc)
        message = _message(error, loc)
        line = line_of(lines, loc)
        if path in issues:
            previous = issues[path]
            if message not in previous.message:
                issues[path] = SpecIssue(path, f"{previous.message}; or {message}", previous.line)
        else:
            issues[path] = SpecIssue(path, message, line)
    return sorted(issues.values(), key=lambda issue: issue.line or 0)


def _without_union_mismatches(errors: list[dict]) -> list[dict]:
    """Drop a union's alternatives of the wrong type when another got past its type check.

    ``sensor_noise: 0`` is a number out of bounds, not also "not a list".
    """

    def mismatch(error: dict) -> bool:
        loc = error["loc"]
        return error["type"] in _TYPE_MISMATCHES and bool(loc) and not _is_field(loc[-1])

    reached = {e["loc"][:end] for e in errors if not mismatch(e) for end in range(len(e["loc"]))}
    return [e for e in errors if not (mismatch(e) and e["loc"][:-1] in reached)]


def _is_field(part: object) -> bool:
    return isinstance(part, int) or bool(_IDENT.match(str(part)))


def _field_loc(loc: tuple) -> tuple:
    """Drop pydantic's union-member and validator tags, keep field names and indices."""
    return tuple(p for p in loc if _is_field(p))


def _message(error: dict, loc: tuple) -> str:
    kind = error["type"]
    if kind == "extra_forbidden":
        return "unknown key" + _suggestion(error["loc"])
    if kind == "missing":
        return "required field is missing"
    if kind == "value_error":
        return str(error["ctx"]["error"]) if "ctx" in error else error["msg"]
    if kind in ("float_parsing", "int_parsing", "float_type", "int_type"):
        return f"expected a number, got {_shown(error['input'])}"
    if kind in ("model_type", "dict_type", "model_attributes_type"):
        return f"expected a mapping of fields (key: value), got {_shown(error['input'])}"
    if kind == "finite_number":
        return f"must be a finite number, got {_shown(error['input'])}"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
              "less_than_equal": "<="}[kind]  # fmt: skip
        bound = next(iter(error["ctx"].values()))
        reasons = {">=": _LOWER_BOUND_REASONS, "<=": _UPPER_BOUND_REASONS}.get(op, {})
        reason = reasons.get(bound)
        if reason and bound == MIN_MAGNITUDE and _as_number(error["input"]) <= 0:
            op, bound, reason = ">", 0, None  # not a slip of units: the sign is wrong
        why = f" ({reason})" if reason else ""
        return f"must be {op} {bound:g}, got {_shown(error['input'])}{why}"
    if kind == "literal_error":
        return f"{error['input']!r} is not allowed; expected {error['ctx']['expected']}"
    return error["msg"][0].lower() + error["msg"][1:]


def _as_number(value: Any) -> float:
    """The number pydantic compared (a numeric string such as ``"0"`` is read as one)."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return float("nan")


def _shown(value: Any) -> str:
    if isinstance(value, int) and value.bit_length() > 1000:  # repr refuses over 4300 digits
        return f"an integer of about {int(value.bit_length() * 0.30103)} digits"
    text = "nothing" if value is None else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _suggestion(loc: tuple) -> str:
    """``; did you mean ...`` for an unknown key at pydantic's raw ``loc``.

    A union member's tag in ``loc`` (``"rotary actuator"``) narrows the fields to that
    member's; a key that belongs to another member (a linear name on a rotary actuator) is
    said to, with its counterpart of this kind where there is one.
    """
    models: list[type[BaseModel]] = [Spec]
    siblings: list[type[BaseModel]] = []
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        if not _is_field(part):  # a union member's tag
            siblings = models
            models = [m for m in models if _tag(m) == part] or models
            continue
        fields = [m.model_fields[part] for m in models if part in m.model_fields]
        models = [m for f in fields for m in _models_in(f.annotation)]
        if not models:
            return ""
    key = str(loc[-1])
    names = list(dict.fromkeys(name for m in models for name in m.model_fields))
    owners = [m for m in siblings if m not in models and key in m.model_fields]
    if owners:
        this, other = _tag(models[0]), _tag(owners[0])
        counterpart = COUNTERPARTS.get(key)
        hint = f"; did you mean '{counterpart}'?" if counterpart in names else ""
        return f" for a {this}: '{key}' is a field of a {other}{hint}"
    close = difflib.get_close_matches(key, names, n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else f" (allowed: {', '.join(names)})"


def _tag(model: type[BaseModel]) -> str | None:
    """The union tag of an actuator model, ``"<kind> actuator"`` (None for other models)."""
    kind = model.model_fields.get("kind")
    kinds = typing.get_args(kind.annotation) if kind is not None else ()
    return f"{kinds[0]} actuator" if kinds else None


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """Return the models an annotation allows (through unions and ``Annotated``)."""
    if _is_model(annotation):
        return [annotation]
    return [m for arg in typing.get_args(annotation) for m in _models_in(arg)]


def _is_model(annotation: Any) -> bool:
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def line_of(lines: LineMap | None, loc: tuple) -> int | None:
    """Return the line of the field's key (or of its value, for list items), else a parent's."""
    for end in range(len(loc), -1, -1):
        for where in ((*loc[:end], "<key>"), loc[:end]):
            if lines and where in lines:
                return lines[where]
    return None


def render_path(loc: tuple) -> str:
    """Return a pydantic location as a field path: ``weights.sense[1]``."""
    text = ""
    for part in loc:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text
