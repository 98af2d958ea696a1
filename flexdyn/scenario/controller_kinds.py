"""The ``[[controllers]]`` table of scenario files, built in one place from the controller
kinds that the format modules declare.

Each format module that owns controller kinds offers a function ``controller_kinds() ->
list[ControllerKind]`` (:class:`~flexdyn.scenario.schema.ControllerKind`: the kind's keys,
required keys, defaults and own rules); :data:`PROVIDERS` lists those functions and
:func:`controllers_field` builds the table from all of them: the choices of ``kind``, the union
of the keys (a key several kinds take keeps the first kind's spec, its docs joined), and a
per-item check that refuses a key of another kind, asks for the kind's required keys, fills its
defaults and applies its rules. The table is registered when this module is imported (by the
scenario loader), so it is complete whatever else was imported before.

Adding controller kinds is one entry: the format module's function appended to
:data:`PROVIDERS`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from flexdyn.scenario import assembly_format, smart_format
from flexdyn.scenario.schema import ControllerKind, Field, register_table

__all__ = ["PROVIDERS", "controller_kinds", "controllers_field"]

PROVIDERS: list[Callable[[], list[ControllerKind]]] = [
    assembly_format.controller_kinds,  # joint-pd
    smart_format.controller_kinds,  # dvf, ppf, voltage-pd, lqg
]
"""The format modules' declarations of their controller kinds, in table order."""


def controller_kinds() -> dict[str, ControllerKind]:
    """Every declared controller kind by name (a name declared twice is a schema bug)."""
    kinds: dict[str, ControllerKind] = {}
    for provide in PROVIDERS:
        for kind in provide():
            if kind.name in kinds:  # pragma: no cover - schema bug
                raise AssertionError(f"controller kind {kind.name!r} declared twice")
            kinds[kind.name] = kind
    return kinds


def controllers_field() -> Field:
    """The ``[[controllers]]`` field (module docstring); the first kind is the default."""
    kinds = controller_kinds()
    names = tuple(kinds)
    table: dict[str, Field] = {"kind": Field("str", default=names[0], choices=names)}
    users: dict[str, list[str]] = {}
    for kind in kinds.values():
        for key, spec in kind.fields.items():
            if key not in table:
                table[key] = spec
            elif table[key].kind != spec.kind:  # pragma: no cover - schema bug
                raise AssertionError(f"controllers.{key}: kinds {users[key]} and "
                                     f"{kind.name!r} give it different types")
            users.setdefault(key, []).append(kind.name)
    for key, who in users.items():
        docs = [f"{k}: {kinds[k].fields[key].doc}" if kinds[k].fields[key].doc else k
                for k in who]
        spec = table[key]
        table[key] = Field(spec.kind, default=spec.default, choices=spec.choices,
                           length=spec.length, table=spec.table, check=spec.check,
                           doc="; ".join(docs))

    def item_check(item: dict[str, Any]) -> tuple[str, str] | None:
        name = item.get("kind", names[0])
        item["kind"] = name
        kind = kinds[name]
        allowed = {"kind", *kind.fields}
        for key in item:
            if key not in allowed:
                return key, (f"no {key!r} for kind {name!r} (its keys: "
                             f"{', '.join(sorted(allowed))})")
        for key in kind.required:
            if key not in item:
                return key, f"a value (required by kind {name!r})"
        for key, value in kind.defaults.items():
            item.setdefault(key, value)
        return kind.check(item) if kind.check is not None else None

    return Field("tables", default=[], table=table, item_check=item_check)


register_table("controllers", controllers_field())
