"""A small declarative schema for TOML scenario files, with errors that name file and key.

A schema is a mapping key -> :class:`Field`. Tables nest (``Field.table``); arrays of tables
(``[[robots]]``) use ``Field.items``. Validation returns a new dict with defaults filled in (the
*resolved* scenario, written back as ``scenario.toml``). Later layers extend the top-level schema
with :func:`register_table` (beams, attachments, controllers, cases), so the format grows without
touching existing keys.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from flexdyn.errors import ScenarioError, UnknownKeyError

Check = Callable[[Any], str | None]  # returns an "expected ..." sentence when the value is bad


@dataclass(frozen=True)
class Field:
    """One key of a table.

    kind: ``"float" | "int" | "str" | "bool" | "vector" | "table" | "tables" | "number_or_vector"
    | "int_or_str" | "list_str" | "point"``; required; default (filled when absent; ``None`` =
    leave absent);
    choices (allowed strings); length (vector length); table (sub-schema for ``table``/``tables``);
    check (extra validation returning an error sentence or None); doc (one line);
    item_check (``tables``: called on each validated item, may fill defaults, returns
    (key, expected sentence) of the item's first problem or None: keys that depend on a kind).
    """

    kind: str
    required: bool = False
    default: Any = None
    choices: tuple[str, ...] | None = None
    length: int | None = None
    table: Mapping[str, Field] | None = None
    check: Check | None = None
    doc: str = ""
    item_check: Callable[[dict[str, Any]], tuple[str, str] | None] | None = None


def positive(v: Any) -> str | None:
    if isinstance(v, list):
        return None if all(x > 0 for x in v) else "values > 0"
    return None if v > 0 else "a value > 0"


def nonnegative(v: Any) -> str | None:
    if isinstance(v, list):
        return None if all(x >= 0 for x in v) else "values >= 0"
    return None if v >= 0 else "a value >= 0"


def int_range(lo: int, hi: int, why: str = "") -> Check:
    """A check for counts: an integer in [lo, hi]; ``why`` explains the bound in the error."""
    def check(v: Any) -> str | None:
        if lo <= v <= hi:
            return None
        return f"an integer in {lo}..{hi}" + (f" ({why})" if why else "")
    return check


def finite_range(lo: float, hi: float, why: str = "") -> Check:
    """A check for a number (or each number of a vector) in [lo, hi]."""
    def check(v: Any) -> str | None:
        vals = v if isinstance(v, list) else [v]
        if all(lo <= x <= hi for x in vals):
            return None
        return f"values in [{lo:g}, {hi:g}]" + (f" ({why})" if why else "")
    return check


@dataclass
class Validator:
    file: str
    errors: list[str] = field(default_factory=list)

    def fail(self, path: str, expected: str, got: Any, cls: type = ScenarioError,
             **kw: Any) -> None:
        raise cls(f"{self.file}: {path}: expected {expected}, got {got!r}", file=self.file,
                  key=path, expected=expected, got=got, **kw)

    def table(self, data: Any, schema: Mapping[str, Field], path: str) -> dict[str, Any]:
        where = path or "top level"
        if not isinstance(data, dict):
            self.fail(where, "a table", data)
        unknown = [k for k in data if k not in schema]
        if unknown:
            key = f"{path}.{unknown[0]}" if path else unknown[0]
            raise UnknownKeyError(
                f"{self.file}: {key}: unknown key; valid keys in {where}: "
                f"{', '.join(sorted(schema))}", file=self.file, key=key,
                expected=sorted(schema), got=unknown[0], valid=sorted(schema))
        out: dict[str, Any] = {}
        for key, spec in schema.items():
            sub = f"{path}.{key}" if path else key
            if key not in data:
                if spec.required:
                    self.fail(sub, f"a {spec.kind} (required key is missing)", None)
                if spec.default is not None:
                    out[key] = self.value(spec.default, spec, sub) if spec.kind in (
                        "table",) else spec.default
                continue
            out[key] = self.value(data[key], spec, sub)
        return out

    def value(self, v: Any, spec: Field, path: str) -> Any:
        k = spec.kind
        if k == "float":
            v = self._number(v, path)
        elif k == "int":
            if isinstance(v, bool) or not isinstance(v, int):
                self.fail(path, "an integer", v)
        elif k == "str":
            if not isinstance(v, str):
                self.fail(path, "a string", v)
            if spec.choices is not None and v not in spec.choices:
                self.fail(path, f"one of {', '.join(spec.choices)}", v)
        elif k == "bool":
            if not isinstance(v, bool):
                self.fail(path, "true or false", v)
        elif k == "vector":
            v = self._vector(v, path, spec.length)
        elif k == "number_or_vector":
            v = self._vector(v, path, None) if isinstance(v, list) else self._number(v, path)
        elif k == "int_or_str":
            if isinstance(v, bool) or not isinstance(v, int | str):
                self.fail(path, "a joint index (integer) or a joint name (string)", v)
        elif k == "point":
            if isinstance(v, list):
                if len(v) not in (2, 3):
                    self.fail(path, "a point name or an offset [px, py] / [px, py, angle]", v)
                v = self._vector(v, path, None)
            elif not isinstance(v, str):
                self.fail(path, "a point name or an offset [px, py] / [px, py, angle]", v)
        elif k == "list_str":
            if not isinstance(v, list) or not all(isinstance(s, str) for s in v):
                self.fail(path, "a list of strings", v)
        elif k == "table":
            v = self.table(v, spec.table or {}, path)
        elif k == "tables":
            if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
                self.fail(path, "an array of tables ([[...]])", v)
            v = [self.table(x, spec.table or {}, f"{path}[{i}]") for i, x in enumerate(v)]
            for i, item in enumerate(v):
                problem_at = spec.item_check(item) if spec.item_check is not None else None
                if problem_at is not None:
                    key, expected = problem_at
                    self.fail(f"{path}[{i}].{key}", expected, item.get(key))
        else:  # pragma: no cover - schema bug
            raise AssertionError(f"unknown field kind {k}")
        if spec.check is not None:
            problem = spec.check(v)
            if problem:
                self.fail(path, problem, v)
        return v

    def _number(self, v: Any, path: str) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            self.fail(path, "a number", v)
        if not math.isfinite(v):
            self.fail(path, "a finite number", v)
        return float(v)

    def _vector(self, v: Any, path: str, length: int | None) -> list[float]:
        if not isinstance(v, list):
            self.fail(path, "an array of numbers", v)
        if length is not None and len(v) != length:
            self.fail(path, f"an array of {length} numbers", v)
        return [self._number(x, f"{path}[{i}]") for i, x in enumerate(v)]


TOP_LEVEL: dict[str, Field] = {}


def register_table(name: str, spec: Field) -> None:
    """Add a top-level table to the scenario schema (used by later layers)."""
    TOP_LEVEL[name] = spec


@dataclass(frozen=True)
class ControllerKind:
    """One ``kind`` of the ``[[controllers]]`` table, declared by the format module that owns
    it and collected by :mod:`flexdyn.scenario.controller_kinds`.

    name: the ``kind`` value; fields: the keys this kind takes (besides ``kind``) and their
    specs (a key several kinds take keeps the first kind's spec, its docs joined); required:
    keys it needs; defaults: values filled in when absent; check: its own rules on a validated
    item, returning (key, expected sentence) of the first problem or None.
    """

    name: str
    fields: Mapping[str, Field]
    required: tuple[str, ...] = ()
    defaults: Mapping[str, Any] = field(default_factory=dict)
    check: Callable[[dict[str, Any]], tuple[str, str] | None] | None = None
