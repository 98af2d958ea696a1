"""Finding, reading, inheriting and validating scenario files.

``load_scenario(name_or_path)`` accepts a shipped scenario name (``flexdyn list``) or a path to a
``.toml`` file and returns a :class:`Scenario` whose ``data`` is the resolved table (every base
merged in, every default filled in): writing it back gives a complete file (no ``extends``)
that reruns the same case on its own.

Inheritance: a file whose top level holds ``extends = "NAME"`` (a shipped scenario or shipped
base, see below) or ``extends = "PATH.toml"`` (relative to the extending file) is its base
merged with its own tables by :func:`flexdyn.scenario.keypath.merge` (tables merge, plain arrays
replace, arrays of named tables merge by ``name``). A base may itself extend another; a cycle is
an :class:`~flexdyn.errors.ExtendsCycleError`, a base that cannot be found an
:class:`~flexdyn.errors.UnknownBaseError`. Relative URDF paths are resolved against the file
that writes them.

Shipped files whose name starts with ``_`` are bases: they hold numbers shared by several
shipped scenarios, are found by ``extends`` but are not listed by :func:`list_scenarios` and
cannot be run.

Files are read as UTF-8; a byte-order mark, NUL bytes (UTF-16/32 text) or bytes that do not
decode are a :class:`~flexdyn.errors.ScenarioEncodingError` naming the file and the position.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import tomli_w

import flexdyn.scenario.assembly_format  # noqa: F401  (registers the assembly tables)
import flexdyn.scenario.controller_kinds  # noqa: F401  (registers the [[controllers]] table)
import flexdyn.scenario.format  # noqa: F401  (registers the foundation tables)
from flexdyn.errors import (
    ExtendsCycleError,
    KeyPathError,
    ScenarioEncodingError,
    ScenarioError,
    SimulationDivergedError,
    UnknownBaseError,
)
from flexdyn.scenario.keypath import merge, set_path
from flexdyn.scenario.schema import TOP_LEVEL, Validator
from flexdyn.scenarios import BASE_PREFIX, list_scenarios, shipped_dir

if TYPE_CHECKING:
    from flexdyn.sim.result import SimulationResult

__all__ = ["Scenario", "RunResult", "load_scenario", "loads_scenario", "list_scenarios",
           "shipped_dir", "resolve_path", "read_scenario_text", "resolve_raw", "BASE_PREFIX"]


_BOMS = ((b"\xef\xbb\xbf", "a UTF-8 byte-order mark"),
         (b"\xff\xfe\x00\x00", "a UTF-32-LE byte-order mark"),
         (b"\x00\x00\xfe\xff", "a UTF-32-BE byte-order mark"),
         (b"\xff\xfe", "a UTF-16-LE byte-order mark"),
         (b"\xfe\xff", "a UTF-16-BE byte-order mark"))


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.

    Attributes
    ----------
    name : str
        ``scenario.name`` (the default output folder name).
    path : pathlib.Path
        The file it was read from (``"<string>"`` style labels for text).
    data : dict
        The resolved tables: bases merged, defaults filled, URDF paths absolute.
    overrides : dict
        Key path -> value of every :meth:`with_overrides` applied since loading (already part
        of ``data``; kept as a record).
    """

    name: str
    path: Path
    data: dict[str, Any]
    overrides: dict[str, Any] = field(default_factory=dict)

    def to_toml(self) -> str:
        """The resolved scenario as TOML text (complete: no ``extends``; reruns alone)."""
        return tomli_w.dumps(self.data)

    def get(self, path: str) -> Any:
        """The value at key path ``path`` (:func:`flexdyn.scenario.keypath.get_path`).

        Parameters
        ----------
        path : str
            Key path such as ``"simulation.dt"``, ``"robots[name=left].q0"`` or
            ``"beams[0].E"``.
        """
        from flexdyn.scenario.keypath import get_path

        return get_path(self.data, path)

    def with_overrides(self, overrides: Mapping[str, Any]) -> Scenario:
        """A new validated scenario with values replaced at key paths; ``self`` is unchanged.

        Parameters
        ----------
        overrides : mapping of str to Any
            Key path (:mod:`flexdyn.scenario.keypath` grammar, e.g. ``"simulation.duration"``,
            ``"robots[name=left].q0"``, ``"beams[*].modes"``) -> new value. numpy arrays and
            scalars are accepted and stored as plain lists / numbers. Applied in order.

        Returns
        -------
        Scenario
            Validated against the schema like a file; ``overrides`` records what was applied.

        Raises
        ------
        KeyPathError
            A path is malformed or addresses nothing (the message names the path).
        ScenarioError
            A new value fails validation (the message names the key path, expected vs got).
        """
        data = copy.deepcopy(self.data)
        label = f"{self.path} (overrides)"
        for path, value in overrides.items():
            try:
                set_path(data, path, _plain(value))
            except KeyPathError as exc:
                raise KeyPathError(f"{label}: {exc}", file=label, **_fields(exc)) from exc
        data = Validator(label).table(data, TOP_LEVEL, "")
        return Scenario(name=data["scenario"]["name"], path=self.path, data=data,
                        overrides={**self.overrides, **{k: _plain(v)
                                                        for k, v in overrides.items()}})

    def run(self, out: str | Path | None = None, progress: bool | None = False) -> RunResult:
        """Run every case of the scenario (the runner of ``scenario.kind``).

        Parameters
        ----------
        out : str or pathlib.Path, optional
            Output folder: metrics.json, timeseries.npz, scenario.toml and the plots are written
            there as by ``flexdyn run`` (:func:`flexdyn.scenario.runner.write_outputs`). None:
            nothing is written.
        progress : bool or None
            Progress bar (None: when the output is a terminal).

        Returns
        -------
        RunResult
            The cases (name -> :class:`~flexdyn.sim.result.SimulationResult`) and their metrics.

        Raises
        ------
        SimulationDivergedError
            A case diverged; the cases computed so far are in its ``results`` field (and written
            to ``out`` when given).
        """
        from flexdyn.scenario.runner import run_scenario, write_outputs

        folder = None if out is None else Path(out)
        try:
            cases = run_scenario(self, progress=progress)
        except SimulationDivergedError as exc:
            partial = dict(getattr(exc, "results", None) or {})
            if getattr(exc, "result", None) is not None and not partial:
                partial = {"main": exc.result}
            if folder is not None and partial:
                write_outputs(folder, self, partial)
            raise
        if folder is not None:
            write_outputs(folder, self, cases)
        return RunResult(scenario=self, cases=cases, out=folder)


@dataclass(frozen=True)
class RunResult:
    """What :meth:`Scenario.run` returns.

    Attributes
    ----------
    scenario : Scenario
        The scenario that was run.
    cases : dict of str to SimulationResult
        Case name -> result (``"main"`` for single-case kinds).
    out : pathlib.Path or None
        The output folder written, or None.
    """

    scenario: Scenario
    cases: dict[str, SimulationResult]
    out: Path | None = None

    @property
    def metrics(self) -> dict[str, dict[str, Any]]:
        """Case name -> that case's metrics (as in metrics.json)."""
        return {name: dict(r.metrics) for name, r in self.cases.items()}

    def __getitem__(self, case: str) -> SimulationResult:
        return self.cases[case]


def _plain(value: Any) -> Any:
    """numpy arrays / scalars and tuples as plain TOML-representable Python values."""
    if hasattr(value, "tolist") and not isinstance(value, str | bytes):
        return value.tolist()
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _fields(exc: KeyPathError) -> dict[str, Any]:
    return {k: v for k, v in exc.fields.items() if k != "file"}


def _shipped_all() -> list[str]:
    return sorted(p.stem for p in shipped_dir().glob("*.toml"))


def resolve_path(name_or_path: str | Path) -> Path:
    """The file of a shipped scenario name or of a path; ScenarioError when neither exists."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ScenarioError(f"{p}: scenario file not found", file=str(p), key=None,
                                expected="an existing .toml file", got=str(p))
        return p
    shipped = shipped_dir() / f"{name_or_path}.toml"
    if shipped.is_file():
        return shipped
    raise ScenarioError(f"{name_or_path}: unknown scenario; shipped scenarios: "
                        f"{', '.join(list_scenarios())} (or give a path to a .toml file)",
                        file=str(name_or_path), key=None, expected=list_scenarios(),
                        got=str(name_or_path))


def read_scenario_text(path: str | Path) -> str:
    """The text of a scenario file decoded as UTF-8 (no byte-order mark, no NUL bytes).

    Raises
    ------
    ScenarioEncodingError
        Naming the file, what was found and where (byte offset, line).
    ScenarioError
        The file cannot be read.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot read the scenario file: {exc}", file=str(p), key=None,
                            expected="a readable file", got=str(exc)) from exc
    for bom, what in _BOMS:
        if raw.startswith(bom):
            raise ScenarioEncodingError(
                f"{p}: expected UTF-8 text without a byte-order mark, got {what} at byte 0 "
                "(save the file as UTF-8 without BOM)", file=str(p), key=None,
                expected="UTF-8 without BOM", got=what, position=0)
    nul = raw.find(b"\x00")
    if nul >= 0:
        line = raw.count(b"\n", 0, nul) + 1
        raise ScenarioEncodingError(
            f"{p}: expected UTF-8 text, got a NUL byte at byte {nul} (line {line}; UTF-16 or "
            "UTF-32 text?)", file=str(p), key=None, expected="UTF-8", got="NUL byte",
            position=nul)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        bad = raw[exc.start:exc.start + 4]
        raise ScenarioEncodingError(
            f"{p}: expected UTF-8 text, got byte 0x{raw[exc.start]:02x} that does not decode at "
            f"byte {exc.start} (line {line}, {bad!r}; Latin-1 or another encoding? save the "
            "file as UTF-8)", file=str(p), key=None, expected="UTF-8",
            got=f"0x{raw[exc.start]:02x}", position=exc.start) from exc


def _parse(text: str, file: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{file}: not valid TOML: {exc}", file=file, key=None,
                            expected="TOML", got=str(exc)) from exc


def _base_file(ref: Any, file: str, base_dir: Path) -> Path:
    """The file ``extends = ref`` names: a path (``.toml`` or with a ``/``) relative to
    ``base_dir``, or a shipped name (bases included)."""
    if not isinstance(ref, str) or not ref.strip():
        raise ScenarioError(f"{file}: extends: expected a shipped scenario name or a path to a "
                            f".toml file, got {ref!r}", file=file, key="extends",
                            expected="a name or a path", got=ref)
    if ref.endswith(".toml") or "/" in ref or "\\" in ref:
        p = Path(ref).expanduser()
        p = p if p.is_absolute() else base_dir / p
        if p.is_file():
            return p
        raise UnknownBaseError(f"{file}: extends: expected an existing scenario file, got "
                               f"{ref!r} (looked for {p})", file=file, key="extends",
                               expected="an existing .toml file", got=ref, valid=_shipped_all())
    shipped = shipped_dir() / f"{ref}.toml"
    if shipped.is_file():
        return shipped
    names = _shipped_all()
    raise UnknownBaseError(f"{file}: extends: expected a shipped scenario ({', '.join(names)}) "
                           f"or a path to a .toml file, got {ref!r}", file=file, key="extends",
                           expected=names, got=ref, valid=names)


def _absolute_urdfs(raw: dict[str, Any], base: Path) -> None:
    """Relative URDF paths are relative to the file that writes them; store them absolute so
    that the resolved scenario reruns from anywhere (names of shipped/example-robot-data robots
    stay names)."""
    robots = raw.get("robots")
    if not isinstance(robots, list):
        return
    for robot in robots:
        src = robot.get("urdf") if isinstance(robot, dict) else None
        if isinstance(src, str) and (src.endswith(".urdf") or "/" in src):
            p = Path(src).expanduser()
            robot["urdf"] = str(p if p.is_absolute() else (base / p).resolve())


def _resolve(raw: dict[str, Any], file: str, base_dir: Path, chain: tuple[Path, ...]
             ) -> dict[str, Any]:
    _absolute_urdfs(raw, base_dir)
    if "extends" not in raw:
        return raw
    ref = raw.pop("extends")
    base_path = _base_file(ref, file, base_dir)
    key = base_path.resolve()
    if key in chain:
        names = [str(c) for c in (*chain, key)]
        raise ExtendsCycleError(f"{file}: extends: expected a chain of bases without a cycle, "
                                f"got {' -> '.join(names)}", file=file, key="extends",
                                expected="no cycle", got=names, chain=names)
    base_raw = _parse(read_scenario_text(base_path), str(base_path))
    base = _resolve(base_raw, str(base_path), base_path.resolve().parent, (*chain, key))
    try:
        return merge(base, raw)
    except ScenarioError as exc:
        raise ScenarioError(f"{file}: extends {ref!r}: {exc}", file=file, key=exc.key,
                            expected=exc.expected, got=exc.got) from exc


def resolve_raw(path: str | Path) -> dict[str, Any]:
    """The raw (not yet validated) tables of a scenario file with its ``extends`` chain merged
    in and relative URDF paths made absolute."""
    p = Path(path)
    raw = _parse(read_scenario_text(p), str(p))
    return _resolve(raw, str(p), p.resolve().parent, (p.resolve(),))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read a scenario (shipped name or path), merge its bases, validate it.

    Parameters
    ----------
    name_or_path : str or pathlib.Path
        A name from ``flexdyn list`` or a path to a ``.toml`` file.

    Returns
    -------
    Scenario
        The validated, resolved scenario.

    Raises
    ------
    ScenarioError
        Unknown name, unreadable or invalid file (subclasses: ScenarioEncodingError,
        UnknownBaseError, ExtendsCycleError, UnknownKeyError); messages name file and key.
    """
    _register_all()
    path = resolve_path(name_or_path)
    if path.parent.resolve() == shipped_dir().resolve() and path.stem.startswith(BASE_PREFIX):
        raise ScenarioError(f"{path}: expected a runnable scenario, got a base file (it holds "
                            f"numbers other scenarios extend); runnable: "
                            f"{', '.join(list_scenarios())}", file=str(path), key=None,
                            expected=list_scenarios(), got=path.stem)
    data = Validator(str(path)).table(resolve_raw(path), TOP_LEVEL, "")
    return Scenario(name=data["scenario"]["name"], path=path, data=data)


def _register_all() -> None:
    """Import the modules that register the scenario kinds and their tables
    (:func:`flexdyn.scenario.kinds.load_kinds`; lazily: the runners import this module)."""
    from flexdyn.scenario.kinds import load_kinds

    load_kinds()


def loads_scenario(text: str, file: str = "<string>") -> Scenario:
    """Validate scenario TOML given as text (tests, notebooks); ``extends`` paths and relative
    URDF paths are relative to the current directory.

    Parameters
    ----------
    text : str
        The TOML text.
    file : str
        Name used in error messages and as the scenario's path.
    """
    _register_all()
    raw = _resolve(_parse(text, file), file, Path.cwd(), ())
    data = Validator(file).table(raw, TOP_LEVEL, "")
    return Scenario(name=data["scenario"]["name"], path=Path(file), data=data)
