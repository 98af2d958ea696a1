"""Key paths into scenario tables, and the merge rule of scenario inheritance (``extends``).

A key path addresses a value inside a scenario's nested tables (TOML tables are dicts, arrays
are lists). Grammar (the project's one definition; sweeps and overrides use it)::

    path     := step ("." step)*
    step     := key selector*
    key      := one or more of A-Z a-z 0-9 _ -          (a TOML bare key)
    selector := "[" index "]"                            (0-based position in an array)
              | "[" "*" "]"                              (every element of an array)
              | "[" field "=" value "]"                  (the table of an array of tables whose
                                                          ``field`` equals ``value``; value may be
                                                          quoted with " or ')

Examples: ``simulation.duration``, ``world.gravity[1]``, ``robots[0].q0``,
``robots[name=left].q0``, ``controllers[robot=left].kp``, ``beams[*].modes``.

A ``[field=value]`` selector must match exactly one table. :func:`get_path` returns a list
(one entry per element) when the path holds a ``[*]``; :func:`set_path` sets every element a
``[*]`` reaches. Setting creates a missing last key and missing intermediate tables; it never
creates array elements. Errors (:class:`~flexdyn.errors.KeyPathError`) name the path and the
step that failed and say what was expected there.

Merge rule (:func:`merge`, used for ``extends``): tables merge key by key (recursively); an array
of tables whose every table has a ``name`` (in base and child) merges by name (a child table
with a base table's name merges into it at its place, new names are appended in the child's
order); any other array, and any other value, in the child replaces the base's.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from flexdyn.errors import KeyPathError, ScenarioError

__all__ = ["Step", "parse_path", "get_path", "set_path", "merge", "format_path"]

_KEY = re.compile(r"[A-Za-z0-9_-]+")
_INDEX = re.compile(r"\d+")


@dataclass(frozen=True)
class Step:
    """One step of a key path: a table ``key`` followed by array ``selectors``.

    Each selector is ``("index", int)``, ``("all", None)`` or ``("match", (field, value))``.
    """

    key: str
    selectors: tuple[tuple[str, Any], ...] = ()

    def __str__(self) -> str:
        out = self.key
        for kind, arg in self.selectors:
            out += _selector_text(kind, arg)
        return out


def _selector_text(kind: str, arg: Any) -> str:
    if kind == "index":
        return f"[{arg}]"
    if kind == "all":
        return "[*]"
    fld, value = arg
    if not _KEY.fullmatch(value):  # quote values that are not bare keys
        q = "'" if '"' in value else '"'
        value = f"{q}{value}{q}"
    return f"[{fld}={value}]"


def _brief(got: Any) -> str:
    """A short description of what was found (arrays and tables are not printed whole)."""
    if isinstance(got, list):
        kind = "tables" if got and all(isinstance(x, dict) for x in got) else "values"
        return f"an array of {len(got)} {kind}"
    if isinstance(got, dict):
        return f"a table with keys {', '.join(sorted(got)) or 'none'}"
    text = repr(got)
    return text if len(text) <= 60 else text[:57] + "..."


def _bad(path: str, at: str, expected: str, got: Any) -> KeyPathError:
    brief = _brief(got)
    return KeyPathError(f"key path {path!r}: {at}: expected {expected}, got {brief}", path=path,
                        key=path, step=at, expected=expected, got=brief)


def parse_path(path: str) -> tuple[Step, ...]:
    """Parse a key path (module docstring grammar) into its steps.

    Parameters
    ----------
    path : str
        For example ``"robots[name=left].q0"``.

    Returns
    -------
    tuple of Step
        One :class:`Step` per dotted component.

    Raises
    ------
    KeyPathError
        The text does not follow the grammar (the message gives the character position).
    """
    if not isinstance(path, str) or not path:
        raise _bad(str(path), "the path", "a non-empty string such as 'simulation.duration'",
                   path)
    steps: list[Step] = []
    i, n = 0, len(path)
    while True:
        m = _KEY.match(path, i)
        if m is None:
            raise _bad(path, f"character {i}", "a key (letters, digits, '_' or '-')",
                       path[i:i + 1] or "end of path")
        key = m.group()
        i = m.end()
        sels: list[tuple[str, Any]] = []
        while i < n and path[i] == "[":
            close = _find_close(path, i)
            if close < 0:
                raise _bad(path, f"character {i}", "a closing ']'", path[i:])
            inner = path[i + 1:close].strip()
            sels.append(_selector(path, i, inner))
            i = close + 1
        steps.append(Step(key, tuple(sels)))
        if i == n:
            return tuple(steps)
        if path[i] != ".":
            raise _bad(path, f"character {i}", "'.', '[' or the end of the path", path[i])
        i += 1


def _find_close(path: str, i: int) -> int:
    quote = None
    for j in range(i + 1, len(path)):
        c = path[j]
        if quote:
            if c == quote:
                quote = None
        elif c in "\"'":
            quote = c
        elif c == "]":
            return j
    return -1


def _selector(path: str, i: int, inner: str) -> tuple[str, Any]:
    if inner == "*":
        return ("all", None)
    if _INDEX.fullmatch(inner):
        return ("index", int(inner))
    if "=" in inner:
        fld, value = (s.strip() for s in inner.split("=", 1))
        if _KEY.fullmatch(fld) and value:
            if len(value) >= 2 and value[0] == value[-1] and value[0] in "\"'":
                value = value[1:-1]
            return ("match", (fld, value))
    raise _bad(path, f"selector at character {i}",
               "[index >= 0], [*] or [field=value] (for example [name=left])", f"[{inner}]")


def format_path(steps: tuple[Step, ...]) -> str:
    """The text of parsed ``steps`` (inverse of :func:`parse_path` up to quoting/spaces)."""
    return ".".join(str(s) for s in steps)


def _select(node: Any, kind: str, arg: Any, path: str, at: str) -> list[tuple[Any, Any]]:
    """(container, index) pairs a selector picks in the array ``node``."""
    if not isinstance(node, list):
        raise _bad(path, at, "an array", node)
    if kind == "all":
        return [(node, k) for k in range(len(node))]
    if kind == "index":
        if arg >= len(node):
            raise _bad(path, at, f"an index in 0..{len(node) - 1}" if node else
                       "an index into a non-empty array (the array is empty)", arg)
        return [(node, arg)]
    fld, value = arg
    tables = [x for x in node if isinstance(x, dict)]
    if len(tables) != len(node):
        raise _bad(path, at, f"an array of tables to select [{fld}=...] in", node)
    hits = [k for k, x in enumerate(node) if fld in x and str(x[fld]) == value]
    if len(hits) != 1:
        have = [str(x[fld]) for x in node if fld in x]
        what = f"exactly one table with {fld} = {value!r} (have: {', '.join(have) or 'none'})"
        raise _bad(path, at, what, f"{len(hits)} matches")
    return [(node, hits[0])]


def _walk(data: Any, steps: tuple[Step, ...], path: str, create: bool
          ) -> list[tuple[Any, Any]]:
    """(container, key) pairs addressed by ``steps`` (the last step's key not looked up)."""
    frontier: list[tuple[Any, Any]] = [(None, data)]  # (container, key) or (None, root)
    done: list[str] = []
    for s, step in enumerate(steps):
        last = s == len(steps) - 1
        nxt: list[tuple[Any, Any]] = []
        for cont, k in frontier:
            node = data if cont is None else cont[k]
            at = ".".join(done + [step.key]) if done else step.key
            if not isinstance(node, dict):
                hint = " (an array: select with [i], [name=...] or [*])" if isinstance(
                    node, list) else ""
                raise _bad(path, ".".join(done) or "top level", f"a table{hint}", node)
            if step.key not in node:
                if last and not step.selectors and create:
                    nxt.append((node, step.key))
                    continue
                if create and not step.selectors:
                    node[step.key] = {}
                else:
                    valid = ", ".join(sorted(node)) or "none"
                    raise _bad(path, at, f"an existing key (keys here: {valid})", step.key)
            pairs = [(node, step.key)]
            text = step.key
            for kind, arg in step.selectors:
                text += _selector_text(kind, arg)
                sel = []
                for c, kk in pairs:
                    sel += _select(c[kk], kind, arg, path, ".".join(done + [text]))
                pairs = sel
            nxt += pairs
        frontier = nxt
        done.append(str(step))
    return frontier


def _has_wildcard(steps: tuple[Step, ...]) -> bool:
    return any(kind == "all" for st in steps for kind, _ in st.selectors)


def get_path(data: Mapping[str, Any], path: str) -> Any:
    """The value at ``path`` in ``data``.

    Parameters
    ----------
    data : dict
        Nested tables (a scenario's ``data`` or a raw TOML document).
    path : str
        A key path (module docstring).

    Returns
    -------
    Any
        The value; a list of values (one per element, in order) when the path holds ``[*]``.

    Raises
    ------
    KeyPathError
        A key is missing, an index is out of range, a ``[field=value]`` does not match exactly
        one table, or a step expects a table/array and finds something else.
    """
    steps = parse_path(path)
    pairs = _walk(data, steps, path, create=False)
    values = []
    for cont, k in pairs:
        if cont is None:  # pragma: no cover - a path always has a key
            values.append(data)
        elif isinstance(cont, dict) and k not in cont:
            valid = ", ".join(sorted(cont)) or "none"
            raise _bad(path, path, f"an existing key (keys here: {valid})", k)
        else:
            values.append(cont[k])
    return values if _has_wildcard(steps) else values[0]


def set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set the value at ``path`` in ``data`` in place (every element a ``[*]`` reaches).

    A missing last key and missing intermediate tables are created; array elements are never
    created. ``value`` is deep-copied at every place it is stored.

    Parameters
    ----------
    data : dict
        Nested tables, modified in place.
    path : str
        A key path (module docstring).
    value : Any
        The new value (TOML-representable: numbers, strings, booleans, lists, dicts).

    Raises
    ------
    KeyPathError
        As :func:`get_path`, except that a missing key is created; also when a ``[*]`` reaches
        no element (an empty array).
    """
    steps = parse_path(path)
    pairs = _walk(data, steps, path, create=True)
    if not pairs:
        raise _bad(path, path, "at least one element to set (a [*] over an empty array)", [])
    for cont, k in pairs:
        cont[k] = copy.deepcopy(value)


def _named(items: list[Any]) -> bool:
    return bool(items) and all(isinstance(x, dict) and isinstance(x.get("name"), str)
                               for x in items)


def merge(base: Mapping[str, Any], child: Mapping[str, Any], where: str = "") -> dict[str, Any]:
    """``child`` merged over ``base`` (new objects; the inputs are not modified).

    Tables merge key by key; arrays of tables in which every table has a ``name`` (in both)
    merge by name; anything else in ``child`` replaces the value in ``base``.

    Parameters
    ----------
    base, child : dict
        Raw scenario tables (base first).
    where : str
        Key path of these tables (for error messages).

    Returns
    -------
    dict
        The merged tables.

    Raises
    ------
    ScenarioError
        Two tables of one array share a name (merging by name would be ambiguous).
    """
    out = copy.deepcopy(dict(base))
    for key, cv in child.items():
        sub = f"{where}.{key}" if where else key
        bv = out.get(key)
        if isinstance(bv, dict) and isinstance(cv, dict):
            out[key] = merge(bv, cv, sub)
        elif isinstance(bv, list) and isinstance(cv, list) and _named(bv) and _named(cv):
            out[key] = _merge_named(bv, cv, sub)
        else:
            out[key] = copy.deepcopy(cv)
    return out


def _merge_named(base: list[dict], child: list[dict], where: str) -> list[dict]:
    for side, items in (("base", base), ("child", child)):
        names = [x["name"] for x in items]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ScenarioError(f"{where}: expected unique names to merge by name ({side}), got "
                                f"{', '.join(dup)} more than once", key=where,
                                expected="unique names", got=dup)
    out = copy.deepcopy(base)
    index = {x["name"]: k for k, x in enumerate(out)}
    for x in child:
        k = index.get(x["name"])
        if k is None:
            out.append(copy.deepcopy(x))
        else:
            out[k] = merge(out[k], x, f"{where}[name={x['name']}]")
    return out
