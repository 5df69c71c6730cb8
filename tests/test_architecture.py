"""The import rules of docs/architecture.md, checked on the source (ast, nothing imported).

Every ``import`` counts, also those inside functions and under ``if TYPE_CHECKING:``: a
lazy import hides a dependency, it does not remove it, and a typing-only import is a
dependency of the code's meaning (a knot of types is a knot).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PKG = SRC / "palpate"

#: the core and the file layer: no printing, progress bars, plots or commands
CORE = ("palpate.rod", "palpate.estimation", "palpate.sim", "palpate.imaging", "palpate.study", "palpate.io",
        "palpate.config", "palpate.units", "palpate.live", "palpate.noise", "palpate.filtering",
        "palpate.calibration", "palpate.control")
#: what each layer may import from palpate (besides itself); docs/architecture.md
_CFG = ("palpate.units", "palpate.config", "palpate.noise")
ALLOWED = {
    "palpate.units": (),
    "palpate.config": ("palpate.units",),
    "palpate.noise": ("palpate.units", "palpate.config"),  # built on the [noise] table
    "palpate.io": _CFG,
    "palpate.rod": (*_CFG, "palpate.io"),
    "palpate.filtering": (*_CFG, "palpate.io", "palpate.rod"),
    "palpate.calibration": (*_CFG, "palpate.io", "palpate.rod"),
    # the one estimation stage: a rig's set-up tables (calibration.setup) and the rod
    "palpate.estimation": (*_CFG, "palpate.io", "palpate.rod", "palpate.filtering",
                           "palpate.calibration"),
    "palpate.sim": (*_CFG, "palpate.io", "palpate.rod", "palpate.filtering"),
    # the imaging takes estimated runs: it never calls the rod itself
    "palpate.imaging": (*_CFG, "palpate.io", "palpate.filtering", "palpate.estimation"),
    "palpate.study": (*_CFG, "palpate.io", "palpate.rod", "palpate.filtering", "palpate.sim",
                      "palpate.calibration", "palpate.estimation", "palpate.imaging"),
    "palpate.live": (*_CFG, "palpate.io", "palpate.rod", "palpate.filtering", "palpate.estimation"),
    # the controller reads the base sensor through the estimation stage's pieces (the rod's
    # forward kernel, the tare); it never imports the twin: a plant is passed in (app, tests)
    "palpate.control": (*_CFG, "palpate.io", "palpate.rod", "palpate.filtering", "palpate.estimation"),
    "palpate.plot": (*_CFG, "palpate.io", "palpate.rod", "palpate.filtering", "palpate.estimation",
                     "palpate.imaging"),
}
MAX_LINES = 600


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _is_package(name: str) -> bool:
    return MODULES.get(name, Path()).name == "__init__.py"


def _imports(name: str) -> set[str]:
    """Absolute names of every module ``name`` imports (palpate's and third-party)."""
    path = MODULES[name]
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    base = name if _is_package(name) else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = base.split(".")
                parent = ".".join(parts[: len(parts) - node.level + 1])
                mod = f"{parent}.{node.module}" if node.module else parent
            else:
                mod = node.module or ""
            for a in node.names:
                sub = f"{mod}.{a.name}"
                out.add(sub if sub in MODULES else mod)
    return out


IMPORTS = {name: _imports(name) for name in MODULES}


def _layer(name: str) -> str:
    parts = name.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 else name


def test_the_walk_finds_the_package():
    assert "palpate.rod.forward" in MODULES and "palpate.app.cli.main" in MODULES
    # relative imports resolve: app/estimate.py imports palpate.estimation.batch
    assert "palpate.estimation.batch" in IMPORTS["palpate.app.estimate"]
    # typing-only imports count: estimation/types.py imports free_air under TYPE_CHECKING
    assert "palpate.estimation.free_air" in IMPORTS["palpate.estimation.types"]


def test_no_import_cycles():
    graph = {m: {i for i in deps if i in MODULES and i != m} for m, deps in IMPORTS.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert cycles == [], f"import cycles: {cycles}"


@pytest.mark.parametrize("name", sorted(m for m in MODULES if _layer(m) in CORE))
def test_core_prints_nothing_and_plots_nothing(name):
    bad = {i for i in IMPORTS[name]
           if i.split(".")[0] in ("rich", "matplotlib")
           or _layer(i) in ("palpate.app", "palpate.plot")}
    assert not bad, f"{name} imports {sorted(bad)}"


@pytest.mark.parametrize("name", sorted(m for m in MODULES if _layer(m) in ALLOWED))
def test_layers_import_only_downwards(name):
    own = _layer(name)
    allowed = set(ALLOWED[own]) | {own, "palpate._version"}
    bad = {i for i in IMPORTS[name] if i.startswith("palpate") and _layer(i) not in allowed
           and i not in allowed}
    assert not bad, f"{name} ({own}) imports {sorted(bad)}"


def test_only_app_and_plot_use_matplotlib_and_rich():
    for name, deps in IMPORTS.items():
        layer = _layer(name)
        if any(d.split(".")[0] == "matplotlib" for d in deps):
            assert layer in ("palpate.app", "palpate.plot"), name
        if any(d.split(".")[0] == "rich" for d in deps):
            assert layer == "palpate.app", name


def test_commands_follow_the_interface():
    from palpate.app.cli.commands import COMMANDS

    for cmd in COMMANDS:
        tree = ast.parse(MODULES[f"palpate.app.{cmd}"].read_text(encoding="utf-8"))
        names = {t.id for n in tree.body if isinstance(n, ast.Assign) for t in n.targets
                 if isinstance(t, ast.Name)}
        funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
        assert {"NAME", "HELP"} <= names and {"configure", "run"} <= funcs, cmd


@pytest.mark.parametrize("name", sorted(MODULES))
def test_modules_are_small(name):
    n = len(MODULES[name].read_text(encoding="utf-8").splitlines())
    assert n <= MAX_LINES, f"{name}: {n} lines"
