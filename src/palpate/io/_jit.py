"""The one compilation setting for every kernel in the package and its on-disk cache.

It lives in the lowest layer that has kernels (the CSV formatter); :mod:`palpate.rod._jit`
re-exports it with the rod's variants and :func:`borrowed`.

``error_model="numpy"`` gives IEEE division (inf/nan instead of a Python exception
check on every division); failures are caught as non-finite state.

**The cache.** Compiled code is kept on disk between runs (numba's cache: beside the
sources in ``__pycache__``, or under ``NUMBA_CACHE_DIR`` when that is set). numba itself
checks only the kernel's own file, so a caller compiled with an old copy of a callee in
another file would be loaded stale (an in-place upgrade could run one). Here every
kernel's cache entry is stamped with the package version and a hash of the source of
every module of the package its module imports, directly or not (:func:`source_key`):
change any of them and the kernel recompiles, and its old entry is overwritten.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
from functools import cache

from numba import njit
from numba.core.caching import FunctionCache, IndexDataCacheFile

from .._version import __version__

__all__ = ["kernel", "nogil_kernel", "cached_njit", "cached_cfunc", "source_key", "dependencies",
           "KeyedCache"]


def _module_file(top_dir: str, top: str, name: str) -> str | None:
    """The source file of module ``name`` (dotted) of the package ``top`` at ``top_dir``."""
    parts = name.split(".")
    if parts[0] != top:
        return None
    base = os.path.join(top_dir, *parts[1:])
    for path in (base + ".py", os.path.join(base, "__init__.py")):
        if os.path.isfile(path):
            return path
    return None


_FROM = re.compile(r"^[ \t]*from[ \t]+(\.*)([\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)", re.M)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([^\n]+)", re.M)


@cache
def _imports(path: str, module: str, is_package: bool) -> tuple[str, ...]:
    """Dotted names of the modules ``path`` imports (absolute and relative), and for
    ``from X import a`` also ``X.a`` (which may be a submodule). A text scan, not a parse
    (a parse of the package costs a quarter of a second): it may list more, never less."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    pkg = module if is_package else module.rpartition(".")[0]
    out = []
    for m in _FROM.finditer(text):
        dots, name, names = m.groups()
        if dots:
            base = pkg.split(".")
            base = base[: len(base) - len(dots) + 1]
            name = ".".join(base + ([name] if name else []))
        out.append(name)
        for a in re.findall(r"\w+", names.split("#")[0] if "(" not in names else names):
            out.append(f"{name}.{a}")
    for m in _IMPORT.finditer(text):
        out.extend(a.strip().split(" ")[0] for a in m.group(1).split("#")[0].split(","))
    return tuple(out)


def dependencies(module: str) -> dict[str, str]:
    """Module name -> source file of ``module`` and of every module of its top-level package
    that it imports, directly or through others ({} when the package has no files)."""
    top = module.partition(".")[0]
    pkg = sys.modules.get(top)
    if pkg is None or not getattr(pkg, "__file__", None):
        return {}
    top_dir = os.path.dirname(os.path.abspath(pkg.__file__))
    seen: dict[str, str] = {}
    files: set[str] = set()
    todo = [module]
    while todo:
        name = todo.pop()
        path = _module_file(top_dir, top, name)
        if path is None or path in files:
            continue
        seen[name] = path
        files.add(path)
        todo.extend(_imports(path, name, path.endswith("__init__.py")))
    return seen


@cache
def source_key(module: str) -> str:
    """sha256 of the package version and of the sources of :func:`dependencies` of ``module``
    (a superset of what a kernel defined there can call or compile in as a constant)."""
    h = hashlib.sha256(f"palpate {__version__}\n".encode())
    deps = dependencies(module)
    for name in sorted(deps):
        with open(deps[name], "rb") as f:
            h.update(name.encode() + b"\0" + hashlib.sha256(f.read()).digest() + b"\n")
    return h.hexdigest()


class KeyedCache(FunctionCache):
    """numba's per-function cache, its index stamped with numba's own stamp of the kernel's
    file and :func:`source_key` of its module: an entry made from other sources is not loaded
    (numba then compiles and overwrites it)."""

    def __init__(self, py_func):
        super().__init__(py_func)
        stamp = (self._impl.locator.get_source_stamp(), source_key(py_func.__module__))
        self._cache_file = IndexDataCacheFile(cache_path=self._cache_path,
                                              filename_base=self._impl.filename_base, source_stamp=stamp)


def cached_njit(**options):
    """numba's ``njit(**options)`` with the :class:`KeyedCache` on disk."""

    def decorate(fn):
        dispatcher = njit(**options)(fn)
        dispatcher._cache = KeyedCache(dispatcher.py_func)
        return dispatcher

    return decorate


def cached_cfunc(sig, **options):
    """numba's ``cfunc(sig, **options)`` (a C callback, compiled when defined) with the
    :class:`KeyedCache` on disk."""
    from numba.core import sigutils
    from numba.core.ccallback import CFunc

    def decorate(fn):
        cf = CFunc(fn, sigutils.normalize_signature(sig), locals={}, options=options)
        cf._cache = KeyedCache(fn)
        cf.compile()
        return cf

    return decorate


kernel = cached_njit(error_model="numpy")

#: the same without the GIL, for an entry point that threads call side by side
nogil_kernel = cached_njit(error_model="numpy", nogil=True)
