"""The package's layers (docs/architecture.md), read from the source with ``ast``.

* ``truck_env.physics`` imports only physics (and the standard library, numpy, scipy, and
  numba's ``register_jitable``, which marks a pure function as callable from compiled code
  without changing it);
* ``truck_env.core`` imports only physics and core (no Gymnasium, nothing of the env layer),
  and of third-party packages also numba (its compiled loops) and the optional threadpoolctl;
* no module of truck_env imports ``baselines``, ``agents`` or ``experiments``, not even lazily
  inside a function (controllers come in through :mod:`truck_env.controllers`);
* no import cycles among truck_env modules (imports under ``if TYPE_CHECKING:`` are not run
  and do not count as edges; they still obey the layer rules above).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "truck_env"
THIRD_PARTY_OK = {"numpy", "scipy"}
CORE_OPTIONAL = {"threadpoolctl"}
"""Optional in core: truck_env.core.blas uses it, when installed, to limit BLAS threads."""
CORE_COMPILED = {"numba"}
"""The core's compiled loops (truck_env.core.refill); the physics stays numpy and scipy."""
PHYSICS_MARKS = {"numba.extending"}
"""The one numba module physics may import: register_jitable (physics.spray's geometry on
floats, which the compiled law loop calls; in Python the functions are unchanged)."""
FORBIDDEN = {"baselines", "agents", "experiments"}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(path: Path) -> list[tuple[str, bool]]:
    """(absolute module imported, whether it runs at import time or call time) of one file;
    ``from pkg import name`` yields ``pkg.name`` too when that is a module."""
    module = _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            skip.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    out = []
    for node in ast.walk(tree):
        runs = id(node) not in skip
        if isinstance(node, ast.Import):
            out += [(a.name, runs) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.append((target, runs))
            for a in node.names:
                sub = f"{target}.{a.name}"
                if sub in MODULES:
                    out.append((sub, runs))
    return out


FILES = sorted(PACKAGE.rglob("*.py"))
MODULES = {_module_name(p) for p in FILES}
IMPORTS = {_module_name(p): _imports(p) for p in FILES}


def _top(name: str) -> str:
    return name.split(".")[0]


def _stdlib(name: str) -> bool:
    return _top(name) in sys.stdlib_module_names or name == "__future__"


def _in(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


def test_the_layers_exist() -> None:
    assert {"truck_env.physics.plant", "truck_env.core.sim", "truck_env.env"} <= MODULES


@pytest.mark.parametrize("layer, allowed, third_party", [
    ("truck_env.physics", ("truck_env.physics", *PHYSICS_MARKS), THIRD_PARTY_OK),
    ("truck_env.core", ("truck_env.physics", "truck_env.core"),
     THIRD_PARTY_OK | CORE_OPTIONAL | CORE_COMPILED),
])
def test_lower_layers_import_only_below(layer: str, allowed: tuple[str, ...],
                                        third_party: set[str]) -> None:
    bad = [(m, t) for m, imps in IMPORTS.items() if _in(m, layer) for t, _ in imps
           if not (_stdlib(t) or _top(t) in third_party or any(_in(t, a) for a in allowed))]
    assert not bad, f"{layer} may import only {allowed}, the stdlib and {third_party}: {bad}"


def test_truck_env_never_imports_the_packages_above_it() -> None:
    bad = [(m, t) for m, imps in IMPORTS.items() for t, _ in imps if _top(t) in FORBIDDEN]
    assert not bad, f"truck_env must not import {sorted(FORBIDDEN)} (even lazily): {bad}"


def test_no_import_cycles() -> None:
    graph = {m: sorted({t for t, runs in imps if runs and t in MODULES and t != m})
             for m, imps in IMPORTS.items()}
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        path.append(m)
        for t in graph[m]:
            if state.get(t) == 1:
                cycle = [*path[path.index(t):], t]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if t not in state:
                visit(t)
        path.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)



def test_no_generated_code() -> None:
    """No module of truck_env or baselines builds code at run time (exec, eval, compile):
    what runs is what the source says, and every object pickles."""
    calls = []
    for root in (PACKAGE, PACKAGE.parent / "baselines"):
        for path in sorted(root.rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                        and node.func.id in {"exec", "eval", "compile"}):
                    calls.append(f"{path.name}:{node.lineno} {node.func.id}")
    assert calls == []
