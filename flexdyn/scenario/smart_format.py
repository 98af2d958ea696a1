"""Scenario tables of smart structures: piezoelectric patches and viscoelastic layers on a beam,
active-damping controllers, and the cases of ``kind = "smart-beam"``.

```toml
[smart_beam]     name, length, E, rho, G, width, thickness (rectangular host, bending across its
                 thickness), bc (only "clamped-free": the tip metrics need a free tip),
                 elements, modes, damping_ratio (structural zeta_s of every mode),
                 tip_deflection (initial static tip deflection [m])
[[piezo]]        name, beam, kind = "collocated-pair" | "actuator" | "sensor", material =
                 "PZT-5H" | "PZT-5A" | "PVDF" | "user" (then E, d31, density, eps33), x1, x2,
                 thickness, width, face ("+y" | "-y", single patches), poling (+1 | -1),
                 voltage_limit [V] (> 0)
[[layers]]       name, beam, kind = "free" | "constrained", x1, x2, face = "top" | "bottom",
                 width; free: thickness, density; constrained: core_thickness, core_density,
                 constraining_thickness, constraining_E, constraining_rho; the core: model =
                 "zener" | "kelvin-voigt", storage_modulus [Pa] (E' of a free layer, G' of a
                 core), loss_factor (> 0), fit_frequency_hz (where the model equals
                 E' (1 + i eta); default: the bare beam's first frequency)
[[controllers]]  name, kind = "dvf" | "ppf" | "voltage-pd" | "lqg", patch (a collocated pair;
                 default: every pair), voltage_limit [V] (default: the patch's); dvf: gain
                 [V/A] or added_zeta (first-order damping added to mode 1); ppf: gain [V/C] or
                 gain_ratio (g G(0), stable below 1), filter_hz, filter_zeta; voltage-pd: kp
                 [V/V], kd [s]; lqg: n_design, target_zeta, observer_zeta
[[cases]]        name, controller (a [[controllers]] name; absent: open loop), layers (names)
```

Every number is range-checked here (a negative thickness, a patch or layer outside its beam, a
voltage limit <= 0, a loss factor < 0 are errors naming the file and the key); the
:func:`piezo_patches` and :func:`viscoelastic_layers` builders turn the validated tables into
:class:`~flexdyn.beam.piezo.Patch` and :class:`~flexdyn.beam.layers.FreeLayer` /
``ConstrainedLayer`` objects. ``[[piezo]]`` and ``[[layers]]`` name their beam (``beam``, default
the ``[smart_beam]``), so a file with ``[[beams]]`` can carry them too; only the smart-beam kind
reads them today. The active-damping kinds of ``[[controllers]]`` are declared by
:func:`controller_kinds`, which :mod:`flexdyn.scenario.controller_kinds` calls beside the
assembly format's (the keys of one kind are refused on another).
"""

from __future__ import annotations

import math
from typing import Any

from flexdyn.beam.layers import ConstrainedLayer, FreeLayer, Layer
from flexdyn.beam.piezo import MATERIALS, Patch, PiezoMaterial, collocated_pair
from flexdyn.beam.section import Material
from flexdyn.beam.viscoelastic import KelvinVoigt, Zener
from flexdyn.errors import FlexdynError, ScenarioError
from flexdyn.scenario import format as foundation  # noqa: F401  (the [scenario] table first)
from flexdyn.scenario.schema import (
    TOP_LEVEL,
    ControllerKind,
    Field,
    finite_range,
    int_range,
    nonnegative,
    positive,
    register_table,
)

__all__ = ["ACTIVE_KINDS", "CONTROLLER_KEYS", "PIEZO", "LAYER", "SMART_BEAM", "CASE",
           "controller_kinds", "piezo_patches", "viscoelastic_layers", "check_smart_tables",
           "piezo_item_patches"]

ACTIVE_KINDS = ("dvf", "ppf", "voltage-pd", "lqg")
PIEZO_KINDS = ("collocated-pair", "actuator", "sensor")

SMART_BEAM = {
    "name": Field("str", default="beam", doc="the beam's name ([[piezo]] / [[layers]] beam)"),
    "length": Field("float", required=True, check=positive, doc="L, m"),
    "E": Field("float", required=True, check=positive, doc="Young's modulus, Pa"),
    "rho": Field("float", required=True, check=positive, doc="density, kg/m^3"),
    "G": Field("float", check=positive, doc="shear modulus, Pa (default E / 2.6)"),
    "width": Field("float", required=True, check=positive, doc="b, m"),
    "thickness": Field("float", required=True, check=positive,
                       doc="h, m (bending across it; faces +y / -y at +/- h / 2)"),
    "bc": Field("str", default="clamped-free", choices=("clamped-free",),
                doc="supports; the tip metrics (tip deflection, tip response) need a free tip"),
    "elements": Field("int", default=30, check=int_range(2, 400, "dense FEM matrices"),
                      doc="about this many FEM elements (nodes added at patch / layer edges)"),
    "modes": Field("int", default=6, check=int_range(1, 40), doc="bending modes kept"),
    "damping_ratio": Field("float", default=0.0, check=finite_range(0.0, 0.5),
                           doc="structural damping ratio zeta_s of every mode"),
    "tip_deflection": Field("float", default=1e-3, check=positive,
                            doc="initial static deflection at x = L [m] (released at t = 0)"),
}

PIEZO = {
    "name": Field("str", required=True),
    "beam": Field("str", doc="the beam carrying it (default: the [smart_beam])"),
    "kind": Field("str", default="collocated-pair", choices=PIEZO_KINDS),
    "material": Field("str", default="PZT-5H", choices=(*MATERIALS, "user")),
    "E": Field("float", check=positive, doc="user material: Young's modulus, Pa"),
    "d31": Field("float", doc="user material: d31, m/V (signed, non-zero)"),
    "density": Field("float", check=positive, doc="user material: kg/m^3"),
    "eps33": Field("float", check=positive, doc="user material: permittivity, F/m"),
    "x1": Field("float", required=True, check=nonnegative, doc="m"),
    "x2": Field("float", required=True, check=positive, doc="m (> x1, <= the beam's length)"),
    "thickness": Field("float", required=True, check=positive, doc="m"),
    "width": Field("float", required=True, check=positive, doc="m"),
    "face": Field("str", default="+y", choices=("+y", "-y"),
                  doc="single patches (a pair: actuator +y, sensor -y)"),
    "poling": Field("int", default=1, check=lambda v: None if v in (1, -1) else "+1 or -1"),
    "voltage_limit": Field("float", check=positive, doc="actuator saturation |V| <= limit, V"),
    "link": Field("int_or_str", doc="kind 'flexarm': the link carrying it (0-based index or "
                                    "link name; x from the link's root)"),
}

LAYER = {
    "name": Field("str", required=True),
    "beam": Field("str", doc="the beam carrying it (default: the [smart_beam])"),
    "kind": Field("str", required=True, choices=("free", "constrained")),
    "x1": Field("float", required=True, check=nonnegative, doc="m (a node is put there)"),
    "x2": Field("float", required=True, check=positive, doc="m (> x1, <= the beam's length)"),
    "face": Field("str", default="top", choices=("top", "bottom"), doc="+y / -y"),
    "width": Field("float", required=True, check=positive, doc="m"),
    "thickness": Field("float", check=positive, doc="free layer h2, m"),
    "density": Field("float", check=positive, doc="free layer, kg/m^3"),
    "core_thickness": Field("float", check=positive, doc="constrained: core h2, m"),
    "core_density": Field("float", check=positive, doc="constrained: core, kg/m^3"),
    "constraining_thickness": Field("float", check=positive, doc="constrained: h3, m"),
    "constraining_E": Field("float", check=positive, doc="constrained: E3, Pa"),
    "constraining_rho": Field("float", check=positive, doc="constrained: rho3, kg/m^3"),
    "model": Field("str", default="zener", choices=("zener", "kelvin-voigt"),
                   doc="time-domain model of the viscoelastic material"),
    "storage_modulus": Field("float", required=True, check=positive,
                             doc="E' (free layer) or G' (core) at fit_frequency_hz, Pa"),
    "loss_factor": Field("float", required=True, check=positive,
                         doc="eta at fit_frequency_hz (> 0)"),
    "fit_frequency_hz": Field("float", check=positive,
                              doc="frequency of the fit (default: the bare beam's first)"),
}

FREE_KEYS = ("thickness", "density")
CONSTRAINED_KEYS = ("core_thickness", "core_density", "constraining_thickness",
                    "constraining_E", "constraining_rho")

CASE = {
    "name": Field("str", required=True, doc="case name (metrics.json)"),
    "controller": Field("str", doc="a [[controllers]] name (absent: open loop, V = 0)"),
    "layers": Field("list_str", default=[], doc="[[layers]] names present in this case"),
}

# --- the active-damping kinds of [[controllers]] ---------------------------------------------
CONTROLLER_KEYS: dict[str, tuple[str, ...]] = {
    "dvf": ("gain", "added_zeta"),
    "ppf": ("gain", "gain_ratio", "filter_hz", "filter_zeta"),
    "voltage-pd": ("kp", "kd"),
    "lqg": ("n_design", "target_zeta", "observer_zeta"),
}
"""The keys of each active-damping kind beyond the common ``name``, ``patch``,
``voltage_limit``."""
ACTIVE_FIELDS = {
    "name": Field("str", doc="active damping: the name [[cases]] refer to"),
    "patch": Field("str", doc="active damping: the collocated [[piezo]] pair it drives "
                              "(default: every pair)"),
    "voltage_limit": Field("float", check=positive,
                           doc="active damping: saturation [V] (default: the patch's)"),
    "gain": Field("float", check=nonnegative, doc="dvf [V/A], ppf [V/C]"),
    "added_zeta": Field("float", check=finite_range(0.0, 0.5),
                        doc="dvf: first-order damping ratio added to mode 1 (sets the gain)"),
    "gain_ratio": Field("float", check=nonnegative,
                        doc="ppf: g G(0) (the continuous loop is stable below 1)"),
    "filter_hz": Field("float", check=positive, doc="ppf: filter frequency (default mode 1)"),
    "filter_zeta": Field("float", default=None, check=finite_range(1e-3, 1.0),
                         doc="ppf: filter damping ratio (default 0.3)"),
    "kp": Field("number_or_vector", check=nonnegative, doc="voltage-pd: V/V"),
    "kd": Field("number_or_vector", check=nonnegative, doc="voltage-pd: s"),
    "n_design": Field("int", check=int_range(1, 40), doc="lqg: modes of the design model"),
    "target_zeta": Field("float", check=finite_range(1e-4, 0.9),
                         doc="lqg: closed-loop damping of the controllable design modes"),
    "observer_zeta": Field("float", check=finite_range(1e-4, 0.9),
                           doc="lqg: damping of the observer's error modes"),
}
_COMMON = ("name", "patch", "voltage_limit")


def _active_item(item: dict[str, Any]) -> tuple[str, str] | None:
    """Rules of one active-damping [[controllers]] item: (key, expected) of the first problem."""
    kind = item["kind"]
    if "name" not in item:
        return "name", f"a name (required by kind {kind!r}: [[cases]] refer to it)"
    if kind == "dvf" and ("gain" in item) == ("added_zeta" in item):
        return "gain", "exactly one of gain, added_zeta (kind 'dvf')"
    if kind == "ppf" and ("gain" in item) == ("gain_ratio" in item):
        return "gain", "exactly one of gain, gain_ratio (kind 'ppf')"
    if kind == "voltage-pd":
        for key in ("kp", "kd"):
            if isinstance(item[key], list):
                return key, "one number (kind 'voltage-pd')"
    return None


def controller_kinds() -> list[ControllerKind]:
    """The active-damping ``[[controllers]]`` kinds of this format (``dvf``, ``ppf``,
    ``voltage-pd``, ``lqg``), collected by :mod:`flexdyn.scenario.controller_kinds`."""
    required = {"dvf": (), "ppf": (), "voltage-pd": ("kp", "kd"),
                "lqg": ("n_design", "target_zeta")}
    return [ControllerKind(kind, {k: ACTIVE_FIELDS[k] for k in (*_COMMON, *keys)},
                           required=required[kind], check=_active_item)
            for kind, keys in CONTROLLER_KEYS.items()]


register_table("smart_beam", Field("table", table=SMART_BEAM))
register_table("piezo", Field("tables", default=[], table=PIEZO))
register_table("layers", Field("tables", default=[], table=LAYER))
register_table("cases", Field("tables", default=[], table=CASE))

_kind = TOP_LEVEL["scenario"].table["kind"]
if "smart-beam" not in _kind.choices:
    TOP_LEVEL["scenario"].table["kind"] = Field(  # type: ignore[index]
        _kind.kind, default=_kind.default, choices=(*_kind.choices, "smart-beam"),
        doc=_kind.doc)


# --- builders ----------------------------------------------------------------------------------
def _fail(file: str, key: str, expected: str, got: Any) -> ScenarioError:
    return ScenarioError(f"{file}: {key}: expected {expected}, got {got!r}", file=file, key=key,
                         expected=expected, got=got)


def _beam_lengths(data: dict[str, Any]) -> dict[str, float]:
    out = {b["name"]: float(b["length"]) for b in data.get("beams", [])}
    if "smart_beam" in data:
        out[data["smart_beam"]["name"]] = float(data["smart_beam"]["length"])
    return out


def _default_beam(data: dict[str, Any]) -> str | None:
    if "smart_beam" in data:
        return data["smart_beam"]["name"]
    beams = data.get("beams", [])
    return beams[0]["name"] if len(beams) == 1 else None


def _check_placement(file: str, path: str, item: dict[str, Any], lengths: dict[str, float],
                     default: str | None) -> str:
    """The beam of a [[piezo]] / [[layers]] item, its span checked against the beam."""
    beam = item.get("beam", default)
    if beam is None or beam not in lengths:
        raise _fail(file, f"{path}.beam", "the name of a beam ([smart_beam] or [[beams]]: "
                    f"{', '.join(lengths) or 'none'})", beam)
    L = lengths[beam]
    if not item["x2"] > item["x1"]:
        raise _fail(file, f"{path}.x2", f"x2 > x1 = {item['x1']:g} m", item["x2"])
    if item["x2"] > L * (1.0 + 1e-12):
        raise _fail(file, f"{path}.x2", f"a span inside the beam {beam!r} [0, {L:g}] m",
                    item["x2"])
    return beam


def check_smart_tables(data: dict[str, Any], file: str) -> None:
    """Cross-table checks of [[piezo]], [[layers]], [[controllers]] and [[cases]]: each item
    on a known beam and inside it, names unique, the keys each kind needs, a layer not under
    a patch on the same face, cases naming existing controllers and layers."""
    lengths = _beam_lengths(data)
    default = _default_beam(data)
    seen: dict[str, str] = {}
    for table in ("piezo", "layers", "cases"):
        for i, item in enumerate(data.get(table, [])):
            path = f"{table}[{i}]"
            name = item["name"]
            if (table, name) in seen:
                raise _fail(file, f"{path}.name",
                            f"a name not already used by {seen[(table, name)]}", name)
            seen[(table, name)] = path
    for i, p in enumerate(data.get("piezo", [])):
        path = f"piezo[{i}]"
        if "link" in p:
            raise _fail(file, f"{path}.link", "no 'link' here (the patches of kind 'flexarm' "
                        "sit on links; here on a beam: key 'beam')", p["link"])
        _check_placement(file, path, p, lengths, default)
        user = ("E", "d31", "density", "eps33")
        given = [k for k in user if k in p]
        if p["material"] == "user":
            missing = [k for k in user if k not in p]
            if missing:
                raise _fail(file, f"{path}.{missing[0]}", "a value (required by material "
                            "'user')", None)
            if not (math.isfinite(p["d31"]) and p["d31"] != 0.0):
                raise _fail(file, f"{path}.d31", "a non-zero d31 [m/V]", p["d31"])
        elif given:
            raise _fail(file, f"{path}.{given[0]}", f"no {given[0]!r} for material "
                        f"{p['material']!r} (its datasheet values are used; material = "
                        "'user' takes your own)", p[given[0]])
    for i, lay in enumerate(data.get("layers", [])):
        path = f"layers[{i}]"
        beam = _check_placement(file, path, lay, lengths, default)
        need, refuse = ((FREE_KEYS, CONSTRAINED_KEYS) if lay["kind"] == "free"
                        else (CONSTRAINED_KEYS, FREE_KEYS))
        for k in need:
            if k not in lay:
                raise _fail(file, f"{path}.{k}", f"a value (required by kind {lay['kind']!r})",
                            None)
        for k in refuse:
            if k in lay:
                raise _fail(file, f"{path}.{k}", f"no {k!r} for kind {lay['kind']!r}", lay[k])
        face = "+y" if lay["face"] == "top" else "-y"
        for j, p in enumerate(data.get("piezo", [])):
            if p.get("beam", default) != beam:
                continue
            faces = ("+y", "-y") if p["kind"] == "collocated-pair" else (p["face"],)
            if face in faces and lay["x1"] < p["x2"] and p["x1"] < lay["x2"]:
                raise _fail(file, f"{path}.x1", f"a span not under piezo[{j}] "
                            f"({p['name']!r}, [{p['x1']:g}, {p['x2']:g}] m) on face {face}",
                            [lay["x1"], lay["x2"]])
    names = [c.get("name") for c in data.get("controllers", []) if c.get("kind") in ACTIVE_KINDS]
    pairs = [p["name"] for p in data.get("piezo", []) if p["kind"] == "collocated-pair"]
    for i, c in enumerate(data.get("controllers", [])):
        if c.get("kind") not in ACTIVE_KINDS:
            continue
        if names.count(c["name"]) > 1:
            raise _fail(file, f"controllers[{i}].name", "a name used by one controller only",
                        c["name"])
        modes = data.get("smart_beam", {}).get("modes")
        if c["kind"] == "lqg" and modes is not None and c["n_design"] > modes:
            raise _fail(file, f"controllers[{i}].n_design", f"at most smart_beam.modes = "
                        f"{modes}", c["n_design"])
        if "patch" in c and c["patch"] not in pairs:
            raise _fail(file, f"controllers[{i}].patch", "the name of a collocated [[piezo]] "
                        f"pair ({', '.join(pairs) or 'none'})", c["patch"])
    layer_names = [lay["name"] for lay in data.get("layers", [])]
    for i, case in enumerate(data.get("cases", [])):
        if "controller" in case and case["controller"] not in names:
            raise _fail(file, f"cases[{i}].controller", "the name of an active-damping "
                        f"[[controllers]] entry ({', '.join(n for n in names if n) or 'none'})",
                        case["controller"])
        for name in case["layers"]:
            if name not in layer_names:
                raise _fail(file, f"cases[{i}].layers", "names of [[layers]] entries "
                            f"({', '.join(layer_names) or 'none'})", name)


def _material(p: dict[str, Any]) -> PiezoMaterial:
    if p["material"] != "user":
        return MATERIALS[p["material"]]
    return PiezoMaterial(p["name"], E=p["E"], d31=p["d31"], rho=p["density"], eps33=p["eps33"])


def piezo_item_patches(p: dict[str, Any], file: str, i: int) -> list[Patch]:
    """The patches of one validated [[piezo]] item ``p`` (index i): [actuator, sensor] of a
    collocated pair (:func:`~flexdyn.beam.piezo.collocated_pair`), else the single patch;
    bad values a :class:`ScenarioError` naming ``piezo[i].KEY`` and the file.

    Parameters
    ----------
    p : dict
        The item.
    file : str
        The scenario file (for the messages).
    i : int
        Its index in [[piezo]].
    """
    try:
        mat = _material(p)
        if p["kind"] == "collocated-pair":
            return list(collocated_pair(mat, p["x1"], p["x2"], p["thickness"], p["width"],
                                        voltage_limit=p.get("voltage_limit")))
        return [Patch(mat, p["x1"], p["x2"], p["thickness"], p["width"], face=p["face"],
                      poling=p["poling"], voltage_limit=p.get("voltage_limit"), name=p["name"])]
    except FlexdynError as exc:
        key = getattr(exc, "name", None) or getattr(exc, "key", None) or ""
        raise ScenarioError(f"{file}: piezo[{i}]{'.' + key if key else ''}: {exc}",
                            file=file, key=f"piezo[{i}]" + (f".{key}" if key else ""),
                            expected=getattr(exc, "expected", None),
                            got=getattr(exc, "got", None)) from exc


def piezo_patches(data: dict[str, Any], file: str, beam: str
                  ) -> tuple[list[Patch], list[int], list[int], dict[str, tuple[int, int]]]:
    """(patches, actuator indices, sensor indices, {pair name: (actuator, sensor)}) of the
    validated [[piezo]] tables on ``beam``; a collocated pair gives an actuator on +y poled
    outward and a sensor on -y poled inward (:func:`~flexdyn.beam.piezo.collocated_pair`)."""
    default = _default_beam(data)
    patches: list[Patch] = []
    act: list[int] = []
    sen: list[int] = []
    pairs: dict[str, tuple[int, int]] = {}
    for i, p in enumerate(data.get("piezo", [])):
        if p.get("beam", default) != beam:
            continue
        got = piezo_item_patches(p, file, i)
        if p["kind"] == "collocated-pair":
            pairs[p["name"]] = (len(act), len(sen))
            act.append(len(patches))
            sen.append(len(patches) + 1)
        else:
            (act if p["kind"] == "actuator" else sen).append(len(patches))
        patches += got
    return patches, act, sen, pairs


def viscoelastic_layers(data: dict[str, Any], file: str, beam: str, names: list[str],
                        default_fit_hz: float) -> list[Layer]:
    """The :class:`~flexdyn.beam.layers.FreeLayer` / ``ConstrainedLayer`` objects of the
    validated [[layers]] tables named ``names`` on ``beam``; the material is the Zener solid
    (or Kelvin-Voigt solid) equal to storage_modulus (1 + i loss_factor) at fit_frequency_hz
    (default ``default_fit_hz``)."""
    out: list[Layer] = []
    for i, lay in enumerate(data.get("layers", [])):
        if lay["name"] not in names:
            continue
        try:
            w = 2.0 * math.pi * lay.get("fit_frequency_hz", default_fit_hz)
            Ep, eta = lay["storage_modulus"], lay["loss_factor"]
            model = (Zener.fit(Ep, eta, w) if lay["model"] == "zener"
                     else KelvinVoigt(Ep, eta / w))
            if lay["kind"] == "free":
                out.append(FreeLayer(lay["x1"], lay["x2"], lay["thickness"], lay["width"],
                                     model, lay["density"], face=lay["face"]))
            else:
                E3 = lay["constraining_E"]
                out.append(ConstrainedLayer(
                    lay["x1"], lay["x2"], lay["width"], lay["core_thickness"], model,
                    lay["core_density"], lay["constraining_thickness"],
                    Material(E=E3, rho=lay["constraining_rho"], G=E3 / 2.6),
                    face=lay["face"]))
        except FlexdynError as exc:
            key = getattr(exc, "name", None) or ""
            raise ScenarioError(f"{file}: layers[{i}]{'.' + key if key else ''}: {exc}",
                                file=file, key=f"layers[{i}]" + (f".{key}" if key else ""),
                                expected=getattr(exc, "expected", None),
                                got=getattr(exc, "got", None)) from exc
    return out
