"""The kernels' on-disk cache never loads code compiled from other sources (issue 20, item 6).

numba checks only a kernel's own file, so a caller cached with an old callee from another
file used to load stale. :class:`palpate.rod._jit.KeyedCache` stamps each entry with the
package version and a hash of every package module the kernel's module imports. The tests
build a two-module package in a temporary folder, run it in fresh processes, edit the
callee and watch the caller.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from palpate.io import _jit

CALLEE = """
from palpate.rod._jit import kernel


@kernel
def f(x):
    return x + {inc}
"""

CALLER = """
from {jit} import kernel
from .callee import f


@kernel
def g(x):
    return 2.0 * f(x)
"""

RUN = """
import json
from kpkg.caller import g
v = g(1.0)
print(json.dumps(dict(value=v, hits=sum(g.stats.cache_hits.values()),
                      misses=sum(g.stats.cache_misses.values()))))
"""


def _package(root: Path, jit: str = "palpate.rod._jit") -> Path:
    pkg = root / "kpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "callee.py").write_text(CALLEE.format(inc="1.0"))
    (pkg / "caller.py").write_text(CALLER.format(jit=jit))
    return pkg


def _run(root: Path, cache_dir: Path | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = str(root) + os.pathsep + env.get("PYTHONPATH", "")
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    out = subprocess.run([sys.executable, "-c", RUN], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def _edit_callee(pkg: Path) -> None:
    (pkg / "callee.py").write_text(CALLEE.format(inc="2.0"))


@pytest.mark.parametrize("env_dir", [False, True], ids=["in-tree cache", "NUMBA_CACHE_DIR"])
def test_editing_a_callee_recompiles_its_caller(tmp_path, env_dir):
    root = tmp_path / "src"
    root.mkdir()
    pkg = _package(root)
    cache_dir = tmp_path / "numba-cache" if env_dir else None
    first = _run(root, cache_dir)
    assert first == dict(value=4.0, hits=0, misses=1)
    again = _run(root, cache_dir)
    assert again == dict(value=4.0, hits=1, misses=0)  # the cache is used when nothing changed
    _edit_callee(pkg)
    edited = _run(root, cache_dir)
    assert edited == dict(value=6.0, hits=0, misses=1)  # 2 * (1 + 2): recompiled, not stale
    assert _run(root, cache_dir) == dict(value=6.0, hits=1, misses=0)
    in_tree = list(pkg.glob("__pycache__/*.nbi"))
    if env_dir:
        assert not in_tree and list(cache_dir.rglob("caller.g-*.nbi"))  # NUMBA_CACHE_DIR is honoured
    else:
        assert [p.name.split("-")[0] for p in sorted(in_tree)] == ["callee.f", "caller.g"]


def test_plain_numba_cache_would_run_the_stale_caller(tmp_path):
    """The control: with numba's own ``cache=True`` the same edit leaves the caller stale,
    so the test above tests something."""
    root = tmp_path / "src"
    root.mkdir()
    jit = root / "plainjit.py"
    jit.write_text("from numba import njit\nkernel = njit(cache=True)\n")
    pkg = _package(root, jit="plainjit")
    assert _run(root, None)["value"] == 4.0
    _edit_callee(pkg)
    assert _run(root, None)["value"] == 4.0  # stale: numba did not notice callee.py


def test_dependencies_follow_imports_within_the_package():
    deps = _jit.dependencies("palpate.rod.forward")
    for name in ("palpate.rod.forward", "palpate.rod.integrators", "palpate.rod.model",
                 "palpate.rod.stretch", "palpate.rod.params", "palpate.rod.state", "palpate.rod._jit",
                 "palpate._version"):
        assert name in deps and Path(deps[name]).is_file()
    assert not any(n.startswith("palpate.app") for n in deps)
    assert "palpate.rod.forward" not in _jit.dependencies("palpate.rod.model")


def test_source_key_changes_with_the_version(monkeypatch):
    before = _jit.source_key("palpate.rod.model")
    _jit.source_key.cache_clear()
    monkeypatch.setattr(_jit, "__version__", "0.0.0-other")
    try:
        assert _jit.source_key("palpate.rod.model") != before
    finally:
        _jit.source_key.cache_clear()


