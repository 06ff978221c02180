"""The layers' imports point one way, and no modules import each other in a circle.

Read from the source (AST), so a test fails the moment a module imports a layer above it,
whether at the top of the file or inside a function. Imports under `if TYPE_CHECKING:` are
left out: they never run.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("schemas", "alex_agent", "alex_platform", "devices", "services", "benchmarks")

# Each layer and the project packages it may import (its own always).
ALLOWED: dict[str, set[str]] = {
    "schemas": set(),
    "alex_agent": set(),
    "alex_platform": {"schemas"},
    "devices": {"schemas", "alex_platform"},
    "services": {"schemas", "alex_agent", "alex_platform", "devices"},
    "benchmarks": {"schemas", "alex_agent", "alex_platform", "devices", "services", "tests"},
}

# Inside services, each service and those it may import: lower ones first.
SERVICE_ORDER = (
    "router",
    "world",
    "learner",
    "tutor",
    "launcher",
    "dashboard",
    "recorder",
    "runner",
    "watch",
    "inspect_tools",
    "cli",
)


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _type_checking_only(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def imports_of(path: Path) -> set[str]:
    """Absolute names of the project modules `path` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = module_name(path)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _type_checking_only(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            found.add(prefix)
            found.update(f"{prefix}.{alias.name}" for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return {name for name in found if name.split(".")[0] in {*PACKAGES, "tests"}}


def sources() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


MODULES = {module_name(p): p for p in sources()}


def resolve(name: str) -> str | None:
    """The project module an imported name lives in (`a.b.c` may be a name in `a.b`)."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


def service_of(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "services" and len(parts) > 1 else None


def layer_violations(module: str, imported: set[str]) -> list[str]:
    layer = module.split(".")[0]
    bad = [name for name in imported if name.split(".")[0] not in ALLOWED[layer] | {layer}]
    mine = service_of(module)
    if mine in SERVICE_ORDER:
        rank = SERVICE_ORDER.index(mine)
        for name in imported:
            theirs = service_of(name)
            if theirs in SERVICE_ORDER and SERVICE_ORDER.index(theirs) > rank:
                bad.append(name)
    return sorted(bad)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_point_down(module: str) -> None:
    assert layer_violations(module, imports_of(MODULES[module])) == []


def graph() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {}
    for module, path in MODULES.items():
        targets = {resolve(name) for name in imports_of(path)}
        edges[module] = {
            t
            for t in targets
            if t
            and t != module
            and not (module.startswith(t + ".") and MODULES[t].name == "__init__.py")
        }
    return edges


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(edges):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_no_import_cycles() -> None:
    assert find_cycle(graph()) is None


def test_the_checks_can_fail() -> None:
    """The rules themselves: an upward import and a circle are both caught."""
    assert layer_violations("schemas.base", {"alex_agent.learner"}) == ["alex_agent.learner"]
    assert layer_violations("alex_agent.learner", {"schemas.base"}) == ["schemas.base"]
    assert layer_violations("services.world.core", {"services.tutor.planner"}) == [
        "services.tutor.planner"
    ]
    assert layer_violations("services.tutor.planner", {"services.world.core"}) == []
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None
