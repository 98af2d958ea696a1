"""Optional dependency groups: ``flexdyn.extras.EXTRAS`` agrees with pyproject's
``[project.optional-dependencies]`` (each module an extra lists is provided by a distribution of
that group, ``test`` includes the extras the suite needs), and a missing extra is one named
error: :class:`~flexdyn.errors.MissingExtraError` naming the extra and the module, exit status 2
from the command line. A missing module is simulated in a subprocess by a ``sitecustomize``
that sets ``sys.modules[NAME] = None`` (an import of NAME then fails as if it were absent)."""

from __future__ import annotations

import importlib.metadata as md
import os
import re
import subprocess
import sys
import tomllib
from functools import cache
from pathlib import Path

import pytest
from packaging.requirements import Requirement

from flexdyn.extras import EXTRAS, missing
from helpers import REPO

GROUPS: dict[str, list[str]] = tomllib.loads((REPO / "pyproject.toml").read_text())[
    "project"]["optional-dependencies"]
# the extras that the test command installs through ``.[test]`` (the suite needs them), each
# checked once pyproject declares it
IN_TEST = tuple(e for e in ("sweep", "docs", "browser") if e in GROUPS)


@cache
def _provided() -> dict[str, list[str]]:
    return md.packages_distributions()


def _canon(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _names(reqs: list[str]) -> set[str]:
    """Distribution names of a group, nested ``flexdyn[a,b]`` groups expanded."""
    out: set[str] = set()
    for r in map(Requirement, reqs):
        if _canon(r.name) == "flexdyn":
            for extra in r.extras:
                out |= _names(GROUPS[extra])
        else:
            out.add(_canon(r.name))
    return out


@pytest.mark.parametrize("extra", [e for e in EXTRAS if e in GROUPS])
def test_extra_modules_come_from_the_group(extra: str) -> None:
    provided = _provided()
    group = _names(GROUPS[extra])
    for module in EXTRAS[extra]:
        if module in missing(extra):
            continue  # not installed here: nothing to compare
        dists = {_canon(d) for d in provided.get(module, [])}
        assert dists & group, f"extra {extra!r}: module {module!r} comes from {dists}, " \
                              f"not from the group's distributions {sorted(group)}"


def test_groups_i_own_exist_and_test_includes_them() -> None:
    for extra in ("browser", "peers"):
        assert extra in GROUPS and extra in EXTRAS, extra
    nested = {e for r in map(Requirement, GROUPS["test"]) if _canon(r.name) == "flexdyn"
              for e in r.extras}
    assert set(IN_TEST) <= nested, nested
    assert "peers" not in nested  # the peer simulators stay optional for the suite


def _blocked(tmp_path: Path, modules: tuple[str, ...]) -> dict[str, str]:
    """Environment whose interpreter cannot import ``modules``."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(
        "import sys\n" + "".join(f"sys.modules[{m!r}] = None\n" for m in modules))
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


@pytest.mark.parametrize("extra", sorted(EXTRAS))
def test_require_names_the_missing_extra(tmp_path: Path, extra: str) -> None:
    code = ("from flexdyn.errors import MissingExtraError\n"
            "from flexdyn.extras import require\n"
            "try:\n"
            f"    require({extra!r}, 'the feature')\n"
            "except MissingExtraError as exc:\n"
            "    print(exc.extra, exc.module, isinstance(exc, ImportError))\n"
            "    print(exc)\n")
    proc = subprocess.run([sys.executable, "-P", "-c", code], cwd=tmp_path, text=True,
                          capture_output=True, env=_blocked(tmp_path, EXTRAS[extra]), timeout=120)
    assert proc.returncode == 0, proc.stderr
    first, message = proc.stdout.splitlines()[:2]
    assert first == f"{extra} {EXTRAS[extra][0]} True"  # the first module named
    assert f"'{extra}' extra" in message and f'pip install "flexdyn[{extra}]"' in message


# command lines of features that need an extra (run only where the command exists)
CLI_FEATURES = {"sweep": ["sweep", "any.toml"]}


@pytest.mark.parametrize("extra", sorted(CLI_FEATURES))
def test_cli_feature_without_its_extra_exits_2(tmp_path: Path, extra: str) -> None:
    from flexdyn.cli import build_parser

    argv = CLI_FEATURES[extra]
    commands = build_parser()._subparsers._group_actions[0].choices  # noqa: SLF001
    if argv[0] not in commands:
        pytest.skip(f"no 'flexdyn {argv[0]}' command in this build")
    proc = subprocess.run([sys.executable, "-P", "-m", "flexdyn.cli", *argv], cwd=tmp_path,
                          text=True, capture_output=True,
                          env=_blocked(tmp_path, EXTRAS[extra]), timeout=120)
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and "MissingExtraError" in err[0] and f"'{extra}' extra" in err[0]
