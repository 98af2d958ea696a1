"""Compiled kernels: numba's ``njit`` with an on-disk cache that is invalidated whenever ANY
kernel source of flexdyn changes.

numba's own cache (``cache=True``) keys each function's machine code on the content of the
file that defines it. A kernel that calls a kernel defined in another file is compiled with the
callee inlined or linked in, so after an edit of the callee the caller's cached code is stale and
numba still loads it. flexdyn's kernels therefore use :func:`njit` from this
module: its cache locator stamps every kernel's cache entry with one hash over the sources of
all the package's kernel files (the ``.py`` files under the flexdyn package, ``flexdyn.control``
included, that import numba or this module at module level; a lazy import inside a
function does not make a kernel file). Any edit of any kernel file recompiles every kernel
once; an edit of a file without kernels recompiles nothing; the cache stays where numba puts it
(``__pycache__`` beside the sources, or ``NUMBA_CACHE_DIR``).

Compilation is lazy (at the first call with a new type signature); the constants of a model
(chain geometry, modal tables) are kernel ARGUMENTS, so a new robot or beam compiles nothing
once the cache is warm.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
from numba.core import caching

__all__ = ["njit", "kernel_roots", "kernel_source_stamp"]

_MARK = "_flexdyn_kernel"
# a kernel file imports numba or this module at module level (an unindented import statement:
# not a word in a docstring, not a lazy import inside a function such as the compile clock's)
_KERNEL_IMPORT = re.compile(rb"^(import numba|from numba|from flexdyn\.jit import|"
                            rb"from flexdyn import jit|import flexdyn\.jit)", re.M)


def kernel_roots() -> tuple[Path, ...]:
    """The directories holding flexdyn's kernel sources: the package and ``flexdyn.control``
    (installed from the top-level ``control/`` folder; the same directory in a wheel)."""
    roots = [Path(__file__).resolve().parent]
    spec = importlib.util.find_spec("flexdyn.control")
    if spec is not None and spec.submodule_search_locations:
        roots += [Path(p).resolve() for p in spec.submodule_search_locations]
    out: list[Path] = []
    for r in roots:
        if not any(r == o or o in r.parents for o in out):
            out.append(r)
    return tuple(out)


def _kernel_files(roots: tuple[Path, ...]) -> list[Path]:
    files = []
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            try:
                text = path.read_bytes()
            except OSError:
                continue
            if _KERNEL_IMPORT.search(text):
                files.append(path)
    return files


@functools.lru_cache(maxsize=1)
def kernel_source_stamp() -> str:
    """SHA-256 over the paths and contents of every kernel file (module docstring), computed
    once per process (a kernel file edited while a process runs takes effect in the next)."""
    h = hashlib.sha256()
    for path in _kernel_files(kernel_roots()):
        h.update(str(path).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


class _PackageStamp:
    """Mixin for numba's cache locators: the package-wide source stamp, and only for the
    functions decorated by :func:`njit` (others fall through to numba's own locators)."""

    def get_source_stamp(self) -> Any:
        return ("flexdyn-kernels", kernel_source_stamp())

    @classmethod
    def from_function(cls, py_func: Callable, py_file: str) -> Any:
        if not getattr(py_func, _MARK, False):
            return None
        return super().from_function(py_func, py_file)  # type: ignore[misc]


class _KernelCacheLocator(_PackageStamp, caching.InTreeCacheLocator):
    """``__pycache__`` beside the source, with the package-wide stamp."""


class _KernelUserWideLocator(_PackageStamp, caching.UserWideCacheLocator):
    """numba's user-wide cache folder when ``__pycache__`` is not writable."""


class _KernelUserProvidedLocator(_PackageStamp, caching.UserProvidedCacheLocator):
    """``NUMBA_CACHE_DIR`` when the user sets it."""


def _register() -> None:
    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # renamed in numba 0.6x
    classes = impl._locator_classes
    for cls in (_KernelUserWideLocator, _KernelCacheLocator, _KernelUserProvidedLocator):
        if cls not in classes:
            classes.insert(0, cls)


_register()


def njit(func: Callable | None = None, **options: Any) -> Any:
    """``numba.njit`` with ``cache=True`` and the package-wide source stamp (module
    docstring). Use as ``@njit`` or ``@njit(fastmath=False, ...)``; every numba option is
    passed through."""
    options.setdefault("cache", True)

    def wrap(f: Callable) -> Any:
        setattr(f, _MARK, True)
        return numba.njit(**options)(f)

    return wrap if func is None else wrap(func)

