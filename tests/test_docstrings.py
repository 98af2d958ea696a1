"""Every public name is documented, in the style of python-control's docstring tests.

The public names are ``flexdyn.__all__`` and the ``__all__`` of every public package below
``flexdyn`` that declares one. For each class and function among them (constants carry no
docstring of their own at run time and are described by their module):

- the object has a docstring;
- every parameter of a function, of a class's ``__init__`` and of each public method defined in
  flexdyn appears in the numpydoc ``Parameters`` section (``numpydoc.docscrape``) of that
  function, of the class (or its ``__init__``) or of the method; a data class or named tuple may
  list its fields under ``Attributes`` instead, the numpydoc place for them;
- a parameter named in ``Parameters`` exists in the signature (no stale entries);
- public methods and properties defined in flexdyn have a docstring.

A method is checked once, on the class that defines it (an inherited method is not checked again
under each subclass), and a name exported by several packages once, under its first name.
Parameters whose name starts with ``_`` are private and not checked. Names are collected by
importing the packages: the walk sees what a user sees (``flexdyn.control`` is installed from the
``control/`` folder, so it is named explicitly rather than found below ``flexdyn/``).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import warnings
from collections.abc import Callable, Iterator

import pytest
from numpydoc.docscrape import NumpyDocString

import flexdyn

SKIP_PARAMS = {"self", "cls"}

#: Public names whose docstrings are not yet in numpydoc form, with the reason. Each is an
#: expected failure that must fail (strict): once its docstring is fixed, remove it here.
PENDING: dict[str, str] = {}


def public_packages() -> list[str]:
    """``flexdyn`` and every importable public package below it that declares ``__all__``."""
    candidates = [info.name for info in pkgutil.walk_packages(flexdyn.__path__, "flexdyn.")
                  if info.ispkg and not any(part.startswith("_") for part in info.name.split("."))]
    names = ["flexdyn"]
    for name in sorted({*candidates, "flexdyn.control"}):
        if hasattr(importlib.import_module(name), "__all__"):
            names.append(name)
    return names


def public_objects() -> dict[str, object]:
    """Qualified public name -> object, for the classes and functions in the ``__all__`` lists;
    an object exported by several packages is checked once, under its first name."""
    found: dict[str, object] = {}
    seen: set[int] = set()
    for pkg_name in public_packages():
        pkg = importlib.import_module(pkg_name)
        for name in pkg.__all__:
            obj = getattr(pkg, name)
            if not (inspect.isclass(obj) or inspect.isfunction(obj)) or id(obj) in seen:
                continue
            seen.add(id(obj))
            found[f"{pkg_name}.{name}"] = obj
    return found


PUBLIC = public_objects()


def method_owners() -> dict[str, list[type]]:
    """Public class name -> the classes whose own methods are checked under that name: the class
    itself and its flexdyn base classes not checked under another (earlier) public name."""
    claimed = {id(obj) for obj in PUBLIC.values() if inspect.isclass(obj)}
    owners: dict[str, list[type]] = {}
    for qualname in sorted(PUBLIC):
        cls = PUBLIC[qualname]
        if not inspect.isclass(cls):
            continue
        owners[qualname] = [cls]
        for base in flexdyn_bases(cls)[1:]:
            if id(base) not in claimed:
                claimed.add(id(base))
                owners[qualname].append(base)
    return owners


def parse(doc: str | None, where: str) -> NumpyDocString:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an unknown or malformed section is a failure
        try:
            return NumpyDocString(doc or "")
        except Warning as exc:
            pytest.fail(f"{where}: malformed numpydoc docstring: {exc}")


def section_names(doc: NumpyDocString, section: str) -> set[str]:
    """Parameter names listed in ``section`` (``a, b : float`` names two; stars dropped)."""
    out: set[str] = set()
    for p in doc[section]:
        for name in p.name.split(","):
            out.add(name.strip().lstrip("*"))
    return out


def signature_names(func: Callable) -> list[str]:
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    return [p for p in sig.parameters if p not in SKIP_PARAMS and not p.startswith("_")]


def has_var_keyword(func: Callable) -> bool:
    """True when ``func`` takes ``**kwargs`` (whose keys its Parameters section may list)."""
    try:
        params = inspect.signature(func).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params)


def own_methods(cls: type) -> Iterator[tuple[str, object]]:
    """Public methods and properties that ``cls`` defines itself (``module.Class.name``)."""
    for name, raw in vars(cls).items():
        if name.startswith("_"):
            continue
        where = f"{cls.__module__}.{cls.__qualname__}.{name}"
        if isinstance(raw, (staticmethod, classmethod)):
            yield where, raw.__func__
        elif isinstance(raw, property) or inspect.isfunction(raw):
            yield where, raw


def flexdyn_bases(cls: type) -> list[type]:
    """``cls`` and its base classes defined in flexdyn, most derived first."""
    return [k for k in cls.__mro__ if k.__module__.startswith("flexdyn")]


def field_names(cls: type) -> set[str]:
    if dataclasses.is_dataclass(cls):
        return {f.name for f in dataclasses.fields(cls)}
    return set(getattr(cls, "_fields", ()))


def check_function(func: Callable, where: str, problems: list[str],
                   documented: set[str] | None = None) -> None:
    doc_text = inspect.getdoc(func) if not isinstance(func, property) else func.__doc__
    if not doc_text:
        problems.append(f"{where}: no docstring")
        return
    if isinstance(func, property):
        return
    doc = parse(doc_text, where)
    listed = section_names(doc, "Parameters") | (documented or set())
    names = signature_names(func)
    problems.extend(f"{where}: parameter {p!r} not in Parameters" for p in names
                    if p not in listed)
    if not has_var_keyword(func):  # otherwise extra entries document keyword arguments
        problems.extend(f"{where}: Parameters lists {p!r}, not in the signature"
                        for p in section_names(doc, "Parameters") if p not in names)


def check_class(cls: type, where: str, problems: list[str]) -> None:
    """Check the class docstring against ``__init__`` and the methods of ``OWNERS[where]``."""
    cls_doc_text = cls.__doc__ if "__doc__" in vars(cls) else None
    if not cls_doc_text:
        problems.append(f"{where}: no docstring")
        return
    doc = parse(inspect.cleandoc(cls_doc_text), where)
    init = vars(cls).get("__init__")
    fields = field_names(cls)
    listed = section_names(doc, "Parameters")
    if fields:
        listed |= section_names(doc, "Attributes") & fields
    if init is not None and inspect.isfunction(init):
        init_doc = parse(inspect.getdoc(init), f"{where}.__init__") if init.__doc__ else None
        if init_doc is not None:
            listed |= section_names(init_doc, "Parameters")
        names = signature_names(init)
    elif fields:
        names = sorted(fields)
    else:
        names = []
    problems.extend(f"{where}: __init__ parameter {p!r} not in Parameters" for p in names
                    if p not in listed)
    if init is None or not has_var_keyword(init):
        problems.extend(f"{where}: Parameters lists {p!r}, not in the signature"
                        for p in section_names(doc, "Parameters") if names and p not in names)
    for klass in OWNERS[where]:
        for qual, meth in own_methods(klass):
            check_function(meth, qual, problems)


OWNERS = method_owners()


def test_public_names_found():
    """The walk sees the curated API (the lazy top level included)."""
    assert "flexdyn.Assembly" in PUBLIC and "flexdyn.load_scenario" in PUBLIC
    assert len(PUBLIC) > 50


def test_pending_are_public():
    """Every pending name is still public (a stale entry would hide nothing)."""
    assert set(PENDING) <= set(PUBLIC)


@pytest.mark.parametrize("qualname", [
    pytest.param(q, marks=pytest.mark.xfail(strict=True, reason=PENDING[q])) if q in PENDING
    else q for q in sorted(PUBLIC)])
def test_documented(qualname):
    obj = PUBLIC[qualname]
    problems: list[str] = []
    if inspect.isclass(obj):
        check_class(obj, qualname, problems)
    else:
        check_function(obj, qualname, problems)
    assert not problems, "\n".join(problems)


def test_checker_flags_missing_stale_and_undocumented():
    """The checks themselves: a missing parameter, a stale entry and a missing docstring are
    each reported (so a passing walk means something)."""

    def documented(a, b, c=1):
        """Summary.

        Parameters
        ----------
        a : int
            First.
        d : int
            Not a parameter.
        """

    def bare(a):
        pass

    problems: list[str] = []
    check_function(documented, "documented", problems)
    check_function(bare, "bare", problems)
    assert problems == ["documented: parameter 'b' not in Parameters",
                        "documented: parameter 'c' not in Parameters",
                        "documented: Parameters lists 'd', not in the signature",
                        "bare: no docstring"]
