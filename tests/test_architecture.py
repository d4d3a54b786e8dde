"""The architecture of ``docs/architecture.md``, kept true: imports go one way, without
cycles, and condition names live in the condition table only."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from hfbench.protocol.conditions import CONDITIONS, channels_of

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
    "hfbench.oracles": ("hfbench", "hfbench.encoders", "hfbench.human"),
    "hfbench.encoders": ("hfbench", "hfbench.human"),
    "hfbench.human": ("hfbench", "hfbench.encoders"),
}
# The sub-packages of each layer, lowest first: a module may import its own sub-package and
# those of a lower rank. Sub-packages of one rank may not import each other. A layer's own
# ``__init__`` stands above all of them; a layer's modules outside sub-packages (encoders,
# human) are one sub-package of their own, named by the layer.
SUBLAYERS = {
    "hfbench": [
        ("protocol",),
        ("records",),
        ("training",),
        ("sweep",),
        ("analysis",),
        ("drives",),
        ("studies",),
        ("report",),
        ("cli",),
    ],
    "hfbench.scenarios": [
        ("common",),
        ("vehicle",),
        ("sumo",),
        ("road",),
        ("render",),
        ("envs",),
        ("highway",),
    ],
    "hfbench.oracles": [("controllers", "human_model"), ("experts",)],
}
# Where condition names may be written as strings.
CONDITION_LITERALS_ALLOWED = ("conditions.py", "cmd_*.py", "entry.py")
# (file, string) pairs that spell a condition name but mean something else.
NOT_A_CONDITION = {("config.py", "sac")}  # RunConfig's field of SAC hyper-parameters


def _modules(packages: dict[str, Path]) -> dict[str, Path]:
    """Every module of the packages by dotted name, sub-packages included (recursive)."""
    modules = {}
    for package, folder in packages.items():
        for path in sorted(folder.rglob("*.py")):
            parts = path.relative_to(folder).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            name = ".".join((package, *parts))
            if any(
                name.startswith(other + ".") or name == other
                for other in packages
                if other != package and other.startswith(package + ".")
            ):
                continue  # a layer nested in another's folder is its own package
            modules[name] = path
    return modules


MODULES = _modules(PACKAGES)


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
    assert "hfbench.scenarios.road.centre_line" in GRAPH["hfbench.scenarios.envs.driving_env"]
    assert "hfbench.oracles.human_model.channels" in GRAPH["hfbench.oracles.experts.driving_expert"]
    assert "hfbench.scenarios.envs.driving_env" in ALL_IMPORTS["hfbench.scenarios.render.camera"]
    assert "hfbench.scenarios.envs.driving_env" not in GRAPH["hfbench.scenarios.render.camera"]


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


def _sublayer(module: str) -> tuple[str, int | None, str]:
    """(layer, rank, sub-package) of a module; rank None for a layer's ``__init__`` (top)."""
    layer = _package_of(module)
    if module == layer:
        return layer, None, ""
    first = module[len(layer) + 1 :].split(".")[0]
    for rank, group in enumerate(SUBLAYERS.get(layer, [])):
        if first in group:
            return layer, rank, first
    if layer not in SUBLAYERS:
        return layer, 0, layer
    return layer, -1, first


def sublayer_violations(imports: dict[str, set[str]]) -> list[str]:
    """Each import inside a layer from a sub-package to one not below it."""
    wrong = []
    for module, imported_set in imports.items():
        layer, rank, sub = _sublayer(module)
        for imported in sorted(imported_set):
            other_layer, other_rank, other_sub = _sublayer(imported)
            if other_layer != layer or rank is None or sub == other_sub:
                continue
            if other_rank is None or rank == -1 or other_rank == -1 or other_rank >= rank:
                wrong.append(f"{module} imports {imported}")
    return wrong


def test_every_module_of_a_layer_with_sublayers_lives_in_one():
    loose = [module for module in MODULES if _sublayer(module)[1] == -1]
    assert loose == []


def test_sub_packages_import_downwards_only():
    # Imports that run: ``if TYPE_CHECKING:`` imports are annotations, not dependencies.
    assert sublayer_violations(GRAPH) == []


def test_the_sublayer_check_finds_an_upward_import():
    assert sublayer_violations({"hfbench.records.run_files": {"hfbench.analysis.plots"}}) == [
        "hfbench.records.run_files imports hfbench.analysis.plots"
    ]
    assert sublayer_violations(
        {"hfbench.scenarios.road.shapes": {"hfbench.scenarios.envs.registry"}}
    )
    same_rank = {
        "hfbench.oracles.controllers.pure_pursuit": {"hfbench.oracles.human_model.channels"}
    }
    assert sublayer_violations(same_rank)
    assert not sublayer_violations({"hfbench.cli.cmd_run": {"hfbench.protocol.config"}})
    assert not sublayer_violations({"hfbench": {"hfbench.scenarios.envs.registry"}})


def test_the_walk_is_recursive_and_sees_nested_packages(tmp_path):
    (tmp_path / "pkg" / "sub" / "deeper").mkdir(parents=True)
    for rel in ("__init__.py", "sub/__init__.py", "sub/deeper/__init__.py", "sub/deeper/leaf.py"):
        (tmp_path / "pkg" / rel).write_text("")
    found = _modules({"x": tmp_path / "pkg"})
    assert set(found) == {"x", "x.sub", "x.sub.deeper", "x.sub.deeper.leaf"}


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
