"""Sweep files: a base scenario, a parameter space over its key paths, the metrics to collect.

A sweep file (TOML)::

    [sweep]
    name = "s0-gains"                  # output folder name (letters, digits, - _ .)
    scenario = "s0"                    # a shipped scenario name or a path (relative to this file)
    metrics = ["coupled_composite.settle_time_s"]   # CASE.METRIC or METRIC (the only case);
                                       # empty: every metric of every case
    repetitions = 1                    # runs per point over the generic seed (see below)
    description = "..."

    [sweep.fixed]                      # overrides applied to every point (key path -> value)
    "s0_study.cases" = ["coupled_composite"]

    [space]
    kind = "grid"                      # grid | list | zip | random | sobol
    samples = 16                       # random, sobol: number of points
    seed = 1                           # random, sobol: the generator's seed

    [[parameters]]
    path = "s0_study.Kp[*]"            # a key path (flexdyn.scenario.keypath grammar)
    name = "Kp"                        # the column name (default: the path)
    values = [100.0, 400.0, 900.0]     # grid, zip: the values
    # or: range = [lo, hi], num = N, scale = "linear" | "log"     (grid, zip: N values)
    # random: distribution = "uniform" | "log-uniform" (range = [lo, hi])
    #         | "normal" (mean = m, std = s)
    # sobol: range = [lo, hi], scale = "linear" | "log"
    integer = false                    # round sampled values to integers

    [[points]]                         # kind = "list": one table per point, column -> value
    Kp = 400.0

Spaces: ``grid`` the Cartesian product of every parameter's values (first parameter slowest);
``zip`` the i-th values of every parameter together (equal lengths); ``list`` the ``[[points]]``
tables; ``random`` independent draws from each parameter's distribution
(``numpy.random.default_rng(seed)``, parameters drawn in file order); ``sobol`` a scrambled
Sobol sequence (``scipy.stats.qmc.Sobol(d, seed=seed)``, Owen 1998, "Scrambling Sobol' and
Niederreiter-Xing points") mapped onto each range (linearly or in log10).

Repetitions: a point runs ``repetitions`` times with the generic seed 0, 1, ... set on the
scenario's random source. The scenario schema has no ``simulation.seed`` and each kind names its
own random source, so :data:`SEED_KEYS` maps a kind to the key path the generic seed sets and to
a test of whether anything is random; ``repetitions > 1`` on a scenario with nothing random is a
:class:`~flexdyn.errors.NothingRandomError`.

``point_id``: the first 16 hex digits of the SHA-256 of the canonical JSON of the point's
resolved overrides (sorted keys) and seed, so the same point has the same id in every sweep.
Errors in a sweep file are :class:`~flexdyn.errors.SweepFileError` naming the file and the key.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flexdyn.errors import FlexdynError, NothingRandomError, SweepFileError

__all__ = ["Parameter", "Point", "SweepSpec", "load_sweep", "loads_sweep", "point_id",
           "SEED_KEYS", "SPACES", "shipped_sweeps", "resolve_sweep_path"]

SPACES = ("grid", "list", "zip", "random", "sobol")
DISTRIBUTIONS = ("uniform", "normal", "log-uniform")
SCALES = ("linear", "log")


def _s3_random(data: dict[str, Any]) -> bool:
    st = data.get("s3", {})
    return (any(float(x) != 0.0 for x in st.get("noise_std", ()))
            and any(c.endswith("_noisy") for c in st.get("cases", ())))


#: scenario kind -> (key path set by the generic seed, whether the resolved scenario draws
#: random numbers at all)
SEED_KEYS: dict[str, tuple[str, Callable[[dict[str, Any]], bool]]] = {
    "s3-study": ("s3.noise_seed", _s3_random),
}


@dataclass(frozen=True)
class Parameter:
    """One swept key path (column ``name``) with its values or its distribution."""

    path: str
    name: str
    values: tuple[Any, ...] | None = None
    low: float | None = None
    high: float | None = None
    scale: str = "linear"
    distribution: str | None = None
    mean: float | None = None
    std: float | None = None
    integer: bool = False


@dataclass(frozen=True)
class Point:
    """One run of a sweep: column -> value (``params``), key path -> value (``overrides``,
    the fixed ones included), the generic ``seed`` (None without repetitions), ``point_id``."""

    params: dict[str, Any]
    overrides: dict[str, Any]
    seed: int | None
    point_id: str


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file.

    Attributes
    ----------
    name, description : str
    path : pathlib.Path
        The sweep file (``"<string>"`` labels for text).
    scenario : str
        The base scenario as given (a shipped name or a path resolved against the file).
    metrics : tuple of str
        ``CASE.METRIC`` or ``METRIC`` names; empty: every metric.
    fixed : dict
        Key path -> value applied to every point.
    space : str
        One of :data:`SPACES`.
    parameters : tuple of Parameter
    points : tuple of Point
        Every run, repetitions included, in sweep order.
    repetitions : int
        Runs per parameter point, each with its own ``seed`` (1: no seeds).
    text : str
        The file's text (its SHA-256 is :attr:`digest`).
    """

    name: str
    description: str
    path: Path
    scenario: str
    metrics: tuple[str, ...]
    fixed: dict[str, Any]
    space: str
    parameters: tuple[Parameter, ...]
    points: tuple[Point, ...] = field(repr=False)
    repetitions: int = 1
    text: str = field(default="", repr=False)

    @property
    def digest(self) -> str:
        """SHA-256 (hex) of the sweep file's text: ``--resume`` refuses a changed file."""
        return hashlib.sha256(self.text.encode()).hexdigest()

    @property
    def columns(self) -> tuple[str, ...]:
        """The parameter columns of the rows, in file order."""
        if self.space == "list":
            seen: dict[str, None] = {}
            for p in self.points:
                seen.update(dict.fromkeys(p.params))
            return tuple(seen)
        return tuple(p.name for p in self.parameters)

    def load_base(self) -> Any:
        """The base :class:`~flexdyn.scenario.loader.Scenario` with the fixed overrides."""
        from flexdyn.scenario.loader import load_scenario

        return load_scenario(self.scenario).with_overrides(self.fixed)


def point_id(overrides: dict[str, Any], seed: int | None) -> str:
    """Hash of the resolved overrides and the seed (16 hex digits of SHA-256)."""
    doc = json.dumps({"overrides": overrides, "seed": seed}, sort_keys=True,
                     separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(doc.encode()).hexdigest()[:16]


def shipped_sweeps() -> list[str]:
    """Names of the sweep files shipped in ``flexdyn/sweeps/``."""
    return sorted(p.stem for p in _shipped_dir().glob("*.toml"))


def _shipped_dir() -> Path:
    import flexdyn.sweeps

    return Path(flexdyn.sweeps.__file__).parent


def resolve_sweep_path(name_or_path: str | Path) -> Path:
    """A sweep file: an existing path, or the name of a shipped sweep."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    shipped = _shipped_dir() / f"{name_or_path}.toml"
    if shipped.is_file():
        return shipped
    raise SweepFileError(f"{name_or_path}: expected a sweep file or a shipped sweep "
                         f"({', '.join(shipped_sweeps())}), got neither", file=str(p), key=None,
                         expected=shipped_sweeps(), got=str(name_or_path))


def load_sweep(name_or_path: str | Path) -> SweepSpec:
    """Read and validate a sweep file (a path or a shipped sweep name).

    Parameters
    ----------
    name_or_path : str or pathlib.Path
        Path of a sweep TOML file, or the name of a sweep shipped in ``flexdyn/sweeps/``
        (:func:`shipped_sweeps`); a relative scenario path in it is resolved against the
        file's folder.

    Returns
    -------
    SweepSpec

    Raises
    ------
    SweepFileError
        Unreadable file, unknown or ill-typed key (the message names the file and the key).
    NothingRandomError
        ``repetitions > 1`` on a scenario that draws no random numbers.
    """
    path = resolve_sweep_path(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeError) as exc:
        raise SweepFileError(f"{path}: expected a readable UTF-8 sweep file, got {exc}",
                             file=str(path), key=None, expected="a UTF-8 TOML file",
                             got=str(exc)) from exc
    return loads_sweep(text, file=str(path), base_dir=path.resolve().parent)


def loads_sweep(text: str, file: str = "<string>", base_dir: Path | None = None) -> SweepSpec:
    """Validate sweep TOML given as text; a relative scenario path is resolved against
    ``base_dir`` (default: the current directory).

    Parameters
    ----------
    text : str
        The sweep file's TOML text.
    file : str, optional
        Label of the text in error messages and :attr:`SweepSpec.path`.
    base_dir : pathlib.Path or None, optional
        Folder a relative ``scenario`` path is resolved against; None: the current directory.

    Returns
    -------
    SweepSpec

    Raises
    ------
    SweepFileError
        Not TOML, unknown or ill-typed key (the message names ``file`` and the key).
    NothingRandomError
        ``repetitions > 1`` on a scenario that draws no random numbers.
    """
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepFileError(f"{file}: expected TOML, got {exc}", file=file, key=None,
                             expected="TOML", got=str(exc)) from exc
    return _Reader(file, base_dir or Path.cwd()).spec(raw, text)


class _Reader:
    def __init__(self, file: str, base_dir: Path) -> None:
        self.file = file
        self.base_dir = base_dir

    def fail(self, key: str, expected: Any, got: Any) -> SweepFileError:
        return SweepFileError(f"{self.file}: {key}: expected {expected}, got {got!r}",
                              file=self.file, key=key, expected=expected, got=got)

    def keys(self, table: dict, allowed: Sequence[str], where: str) -> None:
        for k in table:
            if k not in allowed:
                key = f"{where}.{k}" if where else k
                raise self.fail(key, f"one of {', '.join(allowed)}", k)

    def typed(self, table: dict, key: str, kind: type | tuple, where: str, default: Any = None,
              required: bool = False) -> Any:
        full = f"{where}.{key}" if where else key
        if key not in table:
            if required:
                raise self.fail(full, "a value", None)
            return default
        v = table[key]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if bool in kinds or not isinstance(v, bool):
            if isinstance(v, kinds):
                return v
        names = " or ".join(k.__name__ for k in kinds)
        raise self.fail(full, f"a {names}", v)

    def number(self, table: dict, key: str, where: str, required: bool = True) -> float | None:
        v = self.typed(table, key, (int, float), where, required=required)
        if v is not None and not math.isfinite(v):
            raise self.fail(f"{where}.{key}", "a finite number", v)
        return None if v is None else float(v)

    def spec(self, raw: dict, text: str) -> SweepSpec:
        self.keys(raw, ("sweep", "space", "parameters", "points"), "")
        sw = self.typed(raw, "sweep", dict, "", required=True)
        self.keys(sw, ("name", "description", "scenario", "metrics", "repetitions", "fixed"),
                  "sweep")
        name = self.typed(sw, "name", str, "sweep", required=True)
        if not name or not all(c.isalnum() or c in "-_." for c in name) or name[0] == ".":
            raise self.fail("sweep.name", "a name of letters, digits, '-', '_' or '.'", name)
        scenario = self.typed(sw, "scenario", str, "sweep", required=True)
        if scenario.endswith(".toml") and not Path(scenario).is_absolute():
            scenario = str((self.base_dir / scenario).resolve())
        metrics = self.typed(sw, "metrics", list, "sweep", default=[])
        for i, m in enumerate(metrics):
            if not isinstance(m, str) or not m or m.count(".") > 1:
                raise self.fail(f"sweep.metrics[{i}]", "a name CASE.METRIC or METRIC", m)
        reps = self.typed(sw, "repetitions", int, "sweep", default=1)
        if reps < 1:
            raise self.fail("sweep.repetitions", "an integer >= 1", reps)
        fixed = self.typed(sw, "fixed", dict, "sweep", default={})
        space_t = self.typed(raw, "space", dict, "", default={})
        self.keys(space_t, ("kind", "samples", "seed"), "space")
        space = self.typed(space_t, "kind", str, "space", default="grid")
        if space not in SPACES:
            raise self.fail("space.kind", f"one of {', '.join(SPACES)}", space)
        params = tuple(self.parameter(p, i, space)
                       for i, p in enumerate(self.typed(raw, "parameters", list, "",
                                                        default=[])))
        names = [p.name for p in params]
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise self.fail("parameters", "distinct parameter names", dup)
        if space == "list":
            if params:
                raise self.fail("parameters", "no [[parameters]] with space.kind = 'list' (the "
                                "[[points]] tables hold key paths)", len(params))
            tables = self.typed(raw, "points", list, "", required=True)
            combos = []
            for i, t in enumerate(tables):
                if not isinstance(t, dict) or not t:
                    raise self.fail(f"points[{i}]", "a table of key path -> value", t)
                combos.append(dict(t))
            columns: list[Parameter] = []
            paths: list[dict[str, str]] = [{k: k for k in c} for c in combos]
        else:
            if "points" in raw:
                raise self.fail("points", "[[points]] only with space.kind = 'list'", space)
            if not params:
                raise self.fail("parameters", "at least one [[parameters]] table", 0)
            combos = self.combinations(params, space, space_t)
            columns = list(params)
            paths = [{p.name: p.path for p in params}] * len(combos)
        n_samples = space_t.get("samples")
        if space in ("grid", "list", "zip") and n_samples is not None:
            raise self.fail("space.samples", "samples only with kind random or sobol", n_samples)
        base = self._base(scenario, fixed)
        kind = base.data["scenario"]["kind"]
        seed_key = None
        if reps > 1:
            source = SEED_KEYS.get(kind)
            if source is None or not source[1](base.data):
                raise NothingRandomError(
                    f"{self.file}: sweep.repetitions: expected 1 for scenario "
                    f"{base.name!r} (kind {kind!r} draws no random numbers"
                    + ("" if source is None else f" with these settings; its seed is "
                       f"{source[0]}") + f"), got {reps}", file=self.file,
                    key="sweep.repetitions", expected=1, got=reps)
            seed_key = source[0]
        points = []
        for combo, pmap in zip(combos, paths, strict=True):
            for r in range(reps):
                ov = dict(fixed)
                for col, value in combo.items():
                    ov[pmap[col]] = value
                seed = r if reps > 1 else None
                if seed_key is not None:
                    ov[seed_key] = seed
                points.append(Point(params=dict(combo), overrides=ov, seed=seed,
                                    point_id=point_id(ov, seed)))
        ids = [p.point_id for p in points]
        if len(set(ids)) != len(ids):
            raise self.fail("parameters", "distinct points (the same overrides twice)",
                            len(ids) - len(set(ids)))
        return SweepSpec(name=name, description=self.typed(sw, "description", str, "sweep",
                                                           default=""),
                         path=Path(self.file), scenario=scenario, metrics=tuple(metrics),
                         fixed=fixed, space=space, parameters=tuple(columns),
                         points=tuple(points), repetitions=reps, text=text)

    def _base(self, scenario: str, fixed: dict) -> Any:
        from flexdyn.scenario.loader import load_scenario

        try:
            return load_scenario(scenario).with_overrides(fixed)
        except FlexdynError as exc:
            raise SweepFileError(f"{self.file}: sweep.scenario / sweep.fixed: {exc}",
                                 file=self.file, key="sweep.scenario",
                                 expected="a valid scenario", got=scenario) from exc

    def parameter(self, t: Any, i: int, space: str) -> Parameter:
        where = f"parameters[{i}]"
        if not isinstance(t, dict):
            raise self.fail(where, "a table", t)
        self.keys(t, ("path", "name", "values", "range", "num", "scale", "distribution",
                      "mean", "std", "integer"), where)
        path = self.typed(t, "path", str, where, required=True)
        from flexdyn.scenario.keypath import parse_path

        try:
            parse_path(path)
        except FlexdynError as exc:
            raise self.fail(f"{where}.path", "a key path (a.b, t[i].k, t[name=x].k, t[*].k)",
                            path) from exc
        name = self.typed(t, "name", str, where, default=path)
        integer = self.typed(t, "integer", bool, where, default=False)
        scale = self.typed(t, "scale", str, where, default="linear")
        if scale not in SCALES:
            raise self.fail(f"{where}.scale", f"one of {', '.join(SCALES)}", scale)
        rng = self.typed(t, "range", list, where)
        low = high = None
        if rng is not None:
            if (len(rng) != 2 or not all(isinstance(x, int | float) and not isinstance(x, bool)
                                         for x in rng) or not rng[0] < rng[1]):
                raise self.fail(f"{where}.range", "[low, high] with low < high", rng)
            low, high = float(rng[0]), float(rng[1])
            if scale == "log" and low <= 0:
                raise self.fail(f"{where}.range", "positive bounds with scale = 'log'", rng)
        values = self.typed(t, "values", list, where)
        dist = self.typed(t, "distribution", str, where)
        if space in ("grid", "zip"):
            if dist is not None:
                raise self.fail(f"{where}.distribution", "no distribution with space.kind "
                                f"{space!r} (use values or range + num)", dist)
            if values is None:
                if low is None:
                    raise self.fail(f"{where}.values", "a list of values (or range + num)", None)
                num = self.typed(t, "num", int, where, required=True)
                if num < 1:
                    raise self.fail(f"{where}.num", "an integer >= 1", num)
                import numpy as np

                grid = (np.geomspace(low, high, num) if scale == "log"
                        else np.linspace(low, high, num))
                values = [float(x) for x in grid]
            elif not values:
                raise self.fail(f"{where}.values", "at least one value", values)
            if integer:
                values = [int(round(v)) for v in values]
            return Parameter(path=path, name=name, values=tuple(values), low=low, high=high,
                             scale=scale, integer=integer)
        if values is not None:
            raise self.fail(f"{where}.values", f"no values with space.kind {space!r} (a range "
                            "or a distribution)", values)
        if space == "sobol":
            if low is None:
                raise self.fail(f"{where}.range", "[low, high]", None)
            return Parameter(path=path, name=name, low=low, high=high, scale=scale,
                             integer=integer)
        if dist not in DISTRIBUTIONS:
            raise self.fail(f"{where}.distribution", f"one of {', '.join(DISTRIBUTIONS)}", dist)
        if dist == "normal":
            mean = self.number(t, "mean", where)
            std = self.number(t, "std", where)
            if std <= 0:
                raise self.fail(f"{where}.std", "a positive number", std)
            return Parameter(path=path, name=name, distribution=dist, mean=mean, std=std,
                             integer=integer)
        if low is None:
            raise self.fail(f"{where}.range", "[low, high]", None)
        if dist == "log-uniform" and low <= 0:
            raise self.fail(f"{where}.range", "positive bounds for a log-uniform distribution",
                            rng)
        return Parameter(path=path, name=name, distribution=dist, low=low, high=high,
                         integer=integer)

    def combinations(self, params: tuple[Parameter, ...], space: str, space_t: dict
                     ) -> list[dict[str, Any]]:
        if space == "grid":
            return [dict(zip([p.name for p in params], vals, strict=True))
                    for vals in itertools.product(*(p.values for p in params))]
        if space == "zip":
            n = {len(p.values) for p in params}
            if len(n) != 1:
                raise self.fail("parameters", "values of equal lengths with space.kind = 'zip'",
                                [len(p.values) for p in params])
            return [dict(zip([p.name for p in params], vals, strict=True))
                    for vals in zip(*(p.values for p in params), strict=True)]
        import numpy as np

        samples = self.typed(space_t, "samples", int, "space", required=True)
        if samples < 1:
            raise self.fail("space.samples", "an integer >= 1", samples)
        seed = self.typed(space_t, "seed", int, "space", required=True)
        if space == "random":
            rng = np.random.default_rng(seed)
            cols = []
            for p in params:
                if p.distribution == "normal":
                    cols.append(rng.normal(p.mean, p.std, samples))
                elif p.distribution == "uniform":
                    cols.append(rng.uniform(p.low, p.high, samples))
                else:
                    cols.append(np.exp(rng.uniform(math.log(p.low), math.log(p.high),
                                                   samples)))
        else:
            from scipy.stats import qmc

            u = qmc.Sobol(d=len(params), scramble=True, seed=seed).random(samples)
            cols = []
            for j, p in enumerate(params):
                if p.scale == "log":
                    lo, hi = math.log10(p.low), math.log10(p.high)
                    cols.append(10.0 ** (lo + (hi - lo) * u[:, j]))
                else:
                    cols.append(p.low + (p.high - p.low) * u[:, j])
        out = []
        for k in range(samples):
            out.append({p.name: (int(round(c[k])) if p.integer else float(c[k]))
                        for p, c in zip(params, cols, strict=True)})
        return out
