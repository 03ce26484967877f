"""A small JSON schema language for VLM replies, its validator and JSON extraction.

Replies are JSON objects. Each field has a type (``bool``, ``int``, ``number``, ``string``,
``enum``, ``list``), whether it is required, and its constraints (inclusive ranges, enum
choices, list length / uniqueness / item type). A schema may add a cross-field check that also
sees the request's context (e.g. how many candidates were offered). Out-of-range values are
errors, never clipped: a score of 1.3 means the model misunderstood the question and gets the
repair retry. Unknown keys are ignored (models like to add a "reason"); the validated result
holds exactly the schema's fields, optional ones missing in the reply set to their default.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from acejax.perception.errors import ReplyError

_TYPES = ("bool", "int", "number", "string", "enum", "list")
MAX_STRING = 2000  # longer strings in replies are treated as runaway generations


@dataclass(frozen=True)
class Field:
    """One field of a reply schema (see the module docstring)."""

    type: str
    required: bool = True
    default: Any = None
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    item: "Field | None" = None
    min_len: int = 0
    max_len: int | None = None
    unique: bool = False
    nonempty: bool = False
    nullable: bool = False
    doc: str = ""

    def __post_init__(self) -> None:
        if self.type not in _TYPES:
            raise ValueError(f"Field.type={self.type!r}: one of {_TYPES}")
        if self.type == "enum" and not self.choices:
            raise ValueError("Field: an enum needs choices")
        if self.type == "list" and self.item is None:
            raise ValueError("Field: a list needs an item field")

    def json_schema(self) -> dict:
        """This field as JSON Schema (documentation and structured-output servers)."""
        t = {"bool": "boolean", "int": "integer", "number": "number", "string": "string",
             "enum": "string", "list": "array"}[self.type]
        out: dict = {"type": [t, "null"] if self.nullable else t}
        if self.lo is not None:
            out["minimum"] = self.lo
        if self.hi is not None:
            out["maximum"] = self.hi
        if self.choices:
            out["enum"] = list(self.choices)
        if self.item is not None:
            out["items"] = self.item.json_schema()
            if self.min_len:
                out["minItems"] = self.min_len
            if self.max_len is not None:
                out["maxItems"] = self.max_len
            if self.unique:
                out["uniqueItems"] = True
        if self.doc:
            out["description"] = self.doc
        return out


Check = Callable[[dict, Mapping[str, Any]], None]


@dataclass(frozen=True)
class Schema:
    """The reply schema of one request kind: fields plus an optional cross-field ``check``
    (``check(value, context)`` raises :class:`ReplyError`-compatible ``ValueError`` via
    :func:`fail`)."""

    kind: str
    fields: Mapping[str, Field]
    check: Check | None = None

    def validate(self, obj: Any, context: Mapping[str, Any] | None = None) -> dict:
        """The validated, normalised reply; raises :class:`ReplyError` naming the field."""
        if not isinstance(obj, dict):
            raise ReplyError(self.kind, "$", f"expected a JSON object, got {_tname(obj)}")
        out = {}
        for name, f in self.fields.items():
            path = f"$.{name}"
            if name not in obj or (obj[name] is None and (f.nullable or not f.required)):
                if f.required and name not in obj:
                    raise ReplyError(self.kind, path, "required key is missing")
                out[name] = f.default
                continue
            out[name] = _value(self.kind, path, f, obj[name])
        if self.check is not None:
            try:
                self.check(out, context or {})
            except _CheckFailed as e:
                raise ReplyError(self.kind, e.path, e.message) from None
        return out

    def json_schema(self) -> dict:
        return {"type": "object",
                "properties": {k: f.json_schema() for k, f in self.fields.items()},
                "required": [k for k, f in self.fields.items() if f.required]}


class _CheckFailed(Exception):
    def __init__(self, path: str, message: str):
        self.path, self.message = path, message


def fail(path: str, message: str) -> None:
    """Raise from a cross-field check: ``path`` is the offending field (``$.answer``)."""
    raise _CheckFailed(path, message)


def _tname(v: Any) -> str:
    return {bool: "boolean", int: "integer", float: "number", str: "string", list: "array",
            dict: "object", type(None): "null"}.get(type(v), type(v).__name__)


def _value(kind: str, path: str, f: Field, v: Any) -> Any:
    if f.type == "bool":
        if not isinstance(v, bool):
            raise ReplyError(kind, path, f"expected true or false, got {_tname(v)}")
        return v
    if f.type in ("int", "number"):
        # bool is an int in Python; JSON true is not a number.
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ReplyError(kind, path, f"expected a number, got {_tname(v)}")
        if f.type == "int":
            if isinstance(v, float):
                if not v.is_integer():
                    raise ReplyError(kind, path, f"expected an integer, got {v}")
                v = int(v)
        else:
            v = float(v)
            if not math.isfinite(v):
                raise ReplyError(kind, path, "expected a finite number")
        if (f.lo is not None and v < f.lo) or (f.hi is not None and v > f.hi):
            raise ReplyError(kind, path, f"{v} is outside [{f.lo}, {f.hi}]")
        return v
    if f.type == "string":
        if not isinstance(v, str):
            raise ReplyError(kind, path, f"expected a string, got {_tname(v)}")
        v = v.strip()
        if f.nonempty and not v:
            raise ReplyError(kind, path, "must not be empty")
        if len(v) > MAX_STRING:
            raise ReplyError(kind, path, f"string longer than {MAX_STRING} characters")
        return v
    if f.type == "enum":
        if not isinstance(v, str):
            raise ReplyError(kind, path, f"expected one of {list(f.choices)}, got {_tname(v)}")
        by_fold = {c.casefold(): c for c in f.choices}
        key = " ".join(v.split()).casefold()
        if key not in by_fold:
            raise ReplyError(kind, path, f"{v!r} is not one of {list(f.choices)}")
        return by_fold[key]
    # list
    if not isinstance(v, list):
        raise ReplyError(kind, path, f"expected an array, got {_tname(v)}")
    if len(v) < f.min_len or (f.max_len is not None and len(v) > f.max_len):
        raise ReplyError(kind, path, f"array length {len(v)} outside [{f.min_len}, {f.max_len}]")
    items = [_value(kind, f"{path}[{i}]", f.item, x) for i, x in enumerate(v)]
    if f.unique and len(set(map(repr, items))) != len(items):
        raise ReplyError(kind, path, "array items must be distinct")
    return items


def _no_constants(name: str) -> Any:
    raise ValueError(f"{name} is not valid JSON")


def _loads(s: str) -> Any:
    return json.loads(s, parse_constant=_no_constants)


_FENCE = re.compile(r"```[ \t]*([A-Za-z0-9_-]*)[ \t]*\r?\n?(.*?)```", re.DOTALL)


def extract_json(kind: str, text: str) -> dict:
    """The JSON object in a reply: the whole text, else a fenced code block (```json ...```),
    else the first ``{...}`` that parses. Raises :class:`ReplyError`."""
    if not isinstance(text, str) or not text.strip():
        raise ReplyError(kind, "$", "empty reply")
    s = text.strip()
    try:
        obj = _loads(s)
        if isinstance(obj, dict):
            return obj
    except ValueError:
        pass
    for m in _FENCE.finditer(s):
        try:
            obj = _loads(m.group(2).strip())
        except ValueError:
            continue
        if isinstance(obj, dict):
            return obj
    dec = json.JSONDecoder(parse_constant=_no_constants)
    for m in re.finditer(r"\{", s):
        try:
            obj, _ = dec.raw_decode(s, m.start())
        except ValueError:
            continue
        if isinstance(obj, dict):
            return obj
    raise ReplyError(kind, "$", "no JSON object found in the reply")
