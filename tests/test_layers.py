"""The package's dependency direction (architecture: state -> protocol|script|physics ->
controller -> server -> app)."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "rtde_emu"

# layer rank of each top-level part of the package; siblings share a rank but may not import
# each other
RANK = {
    "state": 0,
    "config": 0,
    "geometry": 0,
    "versions": 0,
    "protocol": 1,
    "script": 1,
    "physics": 1,
    "controller": 2,
    "server": 3,
    "app": 4,
    "plan": 4,
    "plot": 4,
    "fleet": 4,
    "manifests": 4,
    "health": 4,
    "__main__": 5,
    "testing": 5,
}
# what no layer below server may import
FORBIDDEN_IN_CORE = {"asyncio", "socket", "selectors", "threading", "time", "logging"}


def _part(path: Path) -> str:
    rel = path.relative_to(PKG)
    return rel.parts[0].removesuffix(".py")


@functools.cache
def _tree(path: Path) -> ast.Module:
    """A module's syntax tree, parsed once for all the checks below."""
    return ast.parse(path.read_text(), filename=str(path))


def _imports(path: Path) -> list[str]:
    tree = _tree(path)
    names: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.extend(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            pytest.fail(f"{path}: relative import; use absolute rtde_emu imports")
    return names


MODULES = sorted(p for p in PKG.rglob("*.py") if p.name != "__init__.py" or p.parent != PKG)


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(PKG)) for p in MODULES])
def test_module_imports_only_lower_layers(path: Path) -> None:
    part = _part(path)
    if part not in RANK:
        pytest.fail(f"{path}: not assigned to a layer")
    for name in _imports(path):
        if not name.startswith("rtde_emu.") or name == "rtde_emu":
            continue
        target = name.split(".")[1]
        if target == part:
            continue
        assert target in RANK, f"{path} imports unknown part {name}"
        assert RANK[target] < RANK[part], (
            f"{path.relative_to(PKG)} (layer {part}) imports {name} (layer {target})"
        )


CORE = [p for p in MODULES if _part(p) in {"state", "protocol", "script", "physics"}]


@pytest.mark.parametrize("path", CORE, ids=[str(p.relative_to(PKG)) for p in CORE])
def test_codecs_and_core_have_no_io_or_clock(path: Path) -> None:
    for name in _imports(path):
        assert name.split(".")[0] not in FORBIDDEN_IN_CORE, f"{path} imports {name}"


def _module_name(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _module_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports: every import statement, also those under
    ``TYPE_CHECKING`` and inside functions. ``from package import submodule`` counts as the
    submodule (Python runs a package's ``__init__`` before any of its modules anyway)."""
    paths = {_module_name(p): p for p in PKG.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in paths.items():
        deps: set[str] = set()
        for node in ast.walk(_tree(path)):
            if isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module:
                for a in node.names:
                    sub = f"{node.module}.{a.name}"
                    deps.add(sub if sub in paths else node.module)
        graph[name] = {d for d in deps if d in paths and d != name}
    return graph


def test_no_import_cycle_between_modules() -> None:
    graph = _module_graph()
    done: set[str] = set()

    def visit(name: str, trail: list[str]) -> None:
        if name in trail:
            cycle = trail[trail.index(name) :] + [name]
            pytest.fail("import cycle: " + " -> ".join(cycle))
        if name in done:
            return
        for dep in sorted(graph[name]):
            visit(dep, [*trail, name])
        done.add(name)

    for name in sorted(graph):
        visit(name, [])


def _own_names(tree: ast.Module) -> set[str]:
    """What a module defines: functions, classes, names it binds, attributes it sets on
    ``self``/``cls``, and the strings of ``__slots__``."""
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif (
            isinstance(node, ast.Attribute)
            and isinstance(node.ctx, ast.Store)
            and isinstance(node.value, ast.Name)
            and node.value.id in ("self", "cls")
        ):
            names.add(node.attr)
        elif (
            isinstance(node, ast.Constant)
            and isinstance(node.value, str)
            and node.value.startswith("_")
            and node.value.isidentifier()
        ):
            names.add(node.value)  # __slots__ entries
    return names


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(PKG)) for p in MODULES])
def test_no_private_attribute_of_another_module(path: Path) -> None:
    """``obj._name`` only where ``_name`` belongs to this module: a module never reads or sets
    what another module keeps private (the controller's parts, the plant, a motion)."""
    tree = _tree(path)
    own = _own_names(tree)
    foreign = [
        f"line {node.lineno}: {ast.unparse(node)}"
        for node in ast.walk(tree)
        if isinstance(node, ast.Attribute)
        and node.attr.startswith("_")
        and not node.attr.startswith("__")
        and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))
        and node.attr not in own
    ]
    assert not foreign, f"{path.relative_to(PKG)} uses private names of other modules: {foreign}"
