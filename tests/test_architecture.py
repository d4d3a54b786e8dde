"""The architecture of ``docs/architecture.md``, kept true: imports go one way, without
cycles, and condition names live in the condition table only."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from hfbench.conditions import CONDITIONS, channels_of

ROOT = Path(__file__).resolve().parent.parent
# Source folder of each package (pyproject.toml, [tool.setuptools] package-dir).
PACKAGES = {
    "hfbench": ROOT / "benchmark",
    "hfbench.scenarios": ROOT / "scenarios",
    "hfbench.oracles": ROOT / "oracles",
    "hfbench.encoders": ROOT / "encoders",
    "hfbench.human": ROOT / "human",
}
# What each layer must never import (``hfbench`` alone is the benchmark layer).
FORBIDDEN = {
    "hfbench.scenarios": ("hfbench", "hfbench.oracles", "hfbench.encoders", "hfbench.human"),
    "hfbench.oracles": ("hfbench", "hfbench.human"),
    "hfbench.encoders": ("hfbench", "hfbench.human"),
    "hfbench.human": ("hfbench",),
}
# Where condition names may be written as strings.
CONDITION_LITERALS_ALLOWED = ("conditions.py", "cli.py", "cmd_*.py")
# (file, string) pairs that spell a condition name but mean something else.
NOT_A_CONDITION = {("config.py", "sac")}  # RunConfig's field of SAC hyper-parameters


def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name."""
    modules = {}
    for package, folder in PACKAGES.items():
        for path in sorted(folder.glob("*.py")):
            name = package if path.stem == "__init__" else f"{package}.{path.stem}"
            modules[name] = path
    return modules


MODULES = _modules()


def _package_of(module: str) -> str:
    """The package (layer) a module belongs to."""
    for package in sorted(PACKAGES, key=len, reverse=True):
        if module == package or module.startswith(package + "."):
            return package
    raise ValueError(module)


def _type_only(tree: ast.Module) -> set[int]:
    """Ids of the import nodes under ``if TYPE_CHECKING:`` (never run)."""
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test).endswith("TYPE_CHECKING"):
            ids.update(id(inner) for stmt in node.body for inner in ast.walk(stmt))
    return ids


def _imports(path: Path, with_type_only: bool) -> set[str]:
    """hfbench modules a file imports anywhere (top level or inside functions); with
    ``with_type_only``, also those imported for annotations only."""
    tree = ast.parse(path.read_text())
    skip = set() if with_type_only else _type_only(tree)
    found = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            # ``from pkg import module`` imports the module; ``from pkg import name``, pkg.
            for alias in node.names:
                submodule = f"{node.module}.{alias.name}"
                names.append(submodule if submodule in MODULES else node.module)
        found.update(n for n in names if n in MODULES)
    return found


# Imports that run (a cycle among them is a cycle) and all imports (for the layer rule).
GRAPH = {module: _imports(path, False) - {module} for module, path in MODULES.items()}
ALL_IMPORTS = {module: _imports(path, True) - {module} for module, path in MODULES.items()}


def test_the_graph_sees_the_packages():
    assert len(MODULES) > 40
    assert "hfbench.scenarios.road" in GRAPH["hfbench.scenarios.driving_env"]
    assert "hfbench.oracles.channels" in GRAPH["hfbench.oracles.driving_expert"]
    assert "hfbench.scenarios.driving_env" in ALL_IMPORTS["hfbench.scenarios.camera"]
    assert "hfbench.scenarios.driving_env" not in GRAPH["hfbench.scenarios.camera"]


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle between modules, or None (depth-first search)."""
    state: dict[str, int] = {}  # 1 = on the stack, 2 = done
    stack: list[str] = []

    def visit(module: str) -> list[str] | None:
        state[module] = 1
        stack.append(module)
        for imported in sorted(graph[module]):
            if state.get(imported) == 1:
                return [*stack[stack.index(imported) :], imported]
            if imported not in state and (found := visit(imported)):
                return found
        stack.pop()
        state[module] = 2
        return None

    for module in sorted(graph):
        if module not in state and (found := visit(module)):
            return found
    return None


def test_the_cycle_check_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycles():
    graph = dict(GRAPH)
    cycle = _cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_layers_import_downwards_only(layer):
    wrong = [
        f"{module} imports {imported}"
        for module, imported_set in ALL_IMPORTS.items()
        if _package_of(module) == layer
        for imported in sorted(imported_set)
        if _package_of(imported) in FORBIDDEN[layer]
    ]
    assert wrong == []


def _condition_literals(path: Path) -> list[str]:
    """``file:line: text`` of every string that is, or starts a name as, a condition name."""
    names = {c.name for c in CONDITIONS}
    prefixes = tuple(f"{c}-" for t in ("pendulum", "driving") for c in channels_of(t))
    hits = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            if node.value in names and (path.name, node.value) not in NOT_A_CONDITION:
                hits.append(f"{path.name}:{node.lineno}: {node.value!r}")
        elif isinstance(node, ast.JoinedStr) and node.values:
            first = node.values[0]
            if isinstance(first, ast.Constant) and str(first.value).startswith(prefixes):
                hits.append(f"{path.name}:{node.lineno}: f{first.value!r}...")
    return hits


def test_condition_names_only_in_the_table_and_the_cli():
    hits = [
        hit
        for path in MODULES.values()
        if not any(path.match(pattern) for pattern in CONDITION_LITERALS_ALLOWED)
        for hit in _condition_literals(path)
    ]
    assert hits == []


def test_the_literal_check_finds_a_literal(tmp_path):
    sample = tmp_path / "sample.py"
    sample.write_text('A = "steer-discrete"\nB = f"head-{1}"\nC = "steering"\n')
    assert [h.split(": ")[1] for h in _condition_literals(sample)] == [
        "'steer-discrete'",
        "f'head-'...",
    ]
