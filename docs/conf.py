"""Sphinx configuration of the flexdyn documentation site.

Pages: the markdown pages of ``docs/`` (myst-parser), the notebooks of ``notebooks/`` (myst-nb,
never executed here: ``nb_execution_mode = "off"``; the test suite executes them once and points
``FLEXDYN_DOCS_NOTEBOOKS`` at the executed copies, a plain build renders the stored, stripped
files) and an API reference generated from ``flexdyn.__all__`` and the ``__all__`` of every
public package (autodoc, docstrings in numpydoc form).

Build: ``sphinx-build -W --keep-going docs docs/_build/html`` (the generated ``api/`` and
``notebooks/`` folders below this one are rebuilt each time and not tracked).
"""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import re
import shutil
from pathlib import Path

import flexdyn

HERE = Path(__file__).resolve().parent
NOTEBOOKS_SOURCE = Path(os.environ.get("FLEXDYN_DOCS_NOTEBOOKS",
                                       HERE.parent / "notebooks"))

project = "flexdyn"
author = "the flexdyn authors"
copyright = "2026, the flexdyn authors"  # noqa: A001 - the name Sphinx reads
release = version = flexdyn.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_nb",
]
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "**/.ipynb_checkpoints"]
html_theme = "pydata_sphinx_theme"
html_theme_options = {"navigation_with_keys": False}
html_static_path: list[str] = []
html_title = "flexdyn"

# notebooks: rendered from their stored outputs, never executed during the build
nb_execution_mode = "off"
nb_merge_streams = True
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3

autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the numpydoc Parameters sections say types, shapes and units
autodoc_default_options = {"members": True, "undoc-members": False}
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()


_LITERAL = re.compile(r"(``.*?``|`[^`]*`)")


def escape_bars(app: object, what: str, name: str, obj: object, options: object,
                lines: list[str]) -> None:
    """Escape ``|`` in docstrings (``autodoc-process-docstring``): the library writes norms and
    absolute values as ``|x|`` in plain text, which reStructuredText would read as substitution
    references. Inline literals, roles and literal blocks are left as they are."""
    block_indent: int | None = None
    for k, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if block_indent is not None:
            if line.strip() and indent <= block_indent:
                block_indent = None
            else:
                continue
        if "|" in line:
            parts = _LITERAL.split(line)
            lines[k] = "".join(p if i % 2 else p.replace("|", "\\|")
                               for i, p in enumerate(parts))
        if line.rstrip().endswith("::"):
            block_indent = indent


def setup(app: object) -> None:
    """Register :func:`escape_bars`."""
    app.connect("autodoc-process-docstring", escape_bars)  # type: ignore[attr-defined]


def public_packages() -> list[str]:
    """``flexdyn`` and the public packages below it that declare ``__all__``.

    Returns
    -------
    list of str
        Package names, ``flexdyn`` first.
    """
    found = {info.name for info in pkgutil.walk_packages(flexdyn.__path__, "flexdyn.")
             if info.ispkg and not any(p.startswith("_") for p in info.name.split("."))}
    # flexdyn.control is installed from the control/ folder: not below flexdyn/ in a checkout
    names = ["flexdyn"]
    for name in sorted(found | {"flexdyn.control"}):
        if hasattr(importlib.import_module(name), "__all__"):
            names.append(name)
    return names


def _directive(obj: object) -> str:
    if inspect.isclass(obj):
        return "autoclass"
    if inspect.isfunction(obj) or callable(obj):
        return "autofunction"
    return "autodata"


def write_api_pages(out: Path) -> None:
    """One page per public package: every name of its ``__all__``, documented once (a name
    re-exported by a later package links to its first page)."""
    if out.exists():
        shutil.rmtree(out)
    out.mkdir()
    documented: dict[int, str] = {}
    pages = []
    for pkg_name in public_packages():
        pkg = importlib.import_module(pkg_name)
        summary = (inspect.getdoc(pkg) or "").split("\n\n")[0].replace("\n", " ")
        lines = [pkg_name, "=" * len(pkg_name), "", f".. py:module:: {pkg_name}",
                 # flexdyn itself, and a package whose name is already an object's (the
                 # function flexdyn.sweep beside the package flexdyn.sweep), are not indexed
                 "   :no-index:" if pkg_name == "flexdyn" or pkg_name in documented.values()
                 else "", "", summary, ""]
        for name in sorted(pkg.__all__, key=str.lower):
            obj = getattr(pkg, name)
            first = documented.get(id(obj)) if not isinstance(obj, (str, int, float)) else None
            if first is not None:
                lines += [f".. rubric:: {name}", "", f"Re-export of :py:obj:`{first}`.", ""]
                continue
            full = f"{pkg_name}.{name}"
            if not isinstance(obj, (str, int, float, tuple)):
                documented[id(obj)] = full
            lines += [f".. {_directive(obj)}:: {full}", ""]
        page = pkg_name.replace(".", "_")
        (out / f"{page}.rst").write_text("\n".join(lines))
        pages.append(page)
    index = ["API reference", "=============", "",
             "Generated from ``flexdyn.__all__`` and the ``__all__`` of each public package.",
             "", ".. toctree::", "   :maxdepth: 1", "", *[f"   {p}" for p in pages], ""]
    (out / "index.rst").write_text("\n".join(index))


def copy_notebooks(out: Path) -> None:
    """The notebooks to render (executed copies when ``FLEXDYN_DOCS_NOTEBOOKS`` is set)."""
    if out.exists():
        shutil.rmtree(out)
    out.mkdir()
    for nb in sorted(NOTEBOOKS_SOURCE.glob("*.ipynb")):
        shutil.copy2(nb, out / nb.name)


def write_scenario_and_python(out: Path) -> None:
    """A page with the shipped ``s0-passive`` scenario (and the base file it extends) beside
    the same system written in Python (``flexdyn.studies.s0.python_form``), read from the
    installed package, so that the page always shows the files the tests run."""
    pkg = Path(flexdyn.__file__).resolve().parent
    scenario = (pkg / "scenarios" / "s0-passive.toml").read_text(encoding="utf-8")
    base = (pkg / "scenarios" / "_s0-system.toml").read_text(encoding="utf-8")
    python = (pkg / "studies" / "s0" / "python_form.py").read_text(encoding="utf-8")
    fence = "`" * 3
    page = [
        "# A scenario file and the same system in Python", "",
        "`flexdyn run s0-passive` and the Python code below build the same system: two S0 "
        "arms welded to the flexible S0 beam, released under gravity. "
        "`tests/test_public_api.py` runs both and compares their metrics to round-off.", "",
        "## The scenario file (`s0-passive.toml`)", "",
        f"{fence}toml", scenario.rstrip(), fence, "", "It extends the base file "
        "`_s0-system.toml`, which holds the arms, their layout and the beam once:", "",
        f"{fence}toml", base.rstrip(), fence, "",
        "## The same system in Python (`flexdyn.studies.s0.python_form`)", "",
        f"{fence}python", python.rstrip(), fence, "", "Run it with "
        "`flexdyn.simulate(system, 10.0, q0=q0, dt=2e-4, output_dt=1e-3, integrator='rk4')`.",
        ""]
    out.write_text("\n".join(page), encoding="utf-8")


write_api_pages(HERE / "api")
copy_notebooks(HERE / "notebooks")
write_scenario_and_python(HERE / "scenario_and_python.md")
