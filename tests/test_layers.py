"""The package's imports flow one way (docs/architecture.md): no module imports a higher layer, and
no chain of imports, lazy ones inside functions included, comes back to where it started."""

from __future__ import annotations

import ast
import re
import tomllib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "siege_mj"

# Lowest first. A module may import its own layer and the layers below it.
LAYERS = (
    (
        "siege_mj.config",
        "siege_mj.cores",
        "siege_mj.geometry",
        "siege_mj.files",
        "siege_mj.resources",
    ),
    ("siege_mj.sim",),
    ("siege_mj.task",),
    ("siege_mj.envs",),
    ("siege_mj.control", "siege_mj.policies"),
    ("siege_mj.algorithms",),
    ("siege_mj.evaluation",),
    ("siege_mj.training",),
    ("siege_mj.sim2real", "siege_mj.reporting", "siege_mj.sweep"),
    # Other libraries' frameworks over the envs (BenchMARL's tasks): nothing below imports them.
    ("siege_mj.cli", "siege_mj.integrations"),
)
# Network architectures see tensors only: nothing of the simulator, task or envs.
SELF_CONTAINED = ("siege_mj.policies",)


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}


def layer_of(module: str) -> int:
    for index, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return index
    raise AssertionError(f"{module} belongs to no layer: add it to LAYERS in {Path(__file__).name}")


# A dotted name in a string (``importlib.import_module("siege_mj.x")``, ``"siege_mj.x.y:Class"``
# in a registry entry or an entry point) is a dependency too, resolved at run time.
NAME_IN_STRING = re.compile(r"siege_mj(?:\.\w+)+(?::\w+)?")


def named_module(text: str) -> str | None:
    """The siege_mj module a whole string names (``pkg.mod``, ``pkg.mod:attr``, ``pkg.mod.attr``),
    or None when the string is not such a name."""
    if not NAME_IN_STRING.fullmatch(text):
        return None
    parts = text.split(":")[0].split(".")
    for end in range(len(parts), 1, -1):
        if (name := ".".join(parts[:end])) in MODULES:
            return name
    return None


def imports_of(module: str, source: str | None = None) -> set[str]:
    """siege_mj modules that ``module`` imports anywhere (top level or inside functions) or names
    in a string constant."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(MODULES[module].read_text() if source is None else source)):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            if (named := named_module(node.value)) is not None:
                found.add(named)
            continue
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            # ``from a.b import c`` imports a.b, and a.b.c when c is a module.
            names = [node.module, *(f"{node.module}.{alias.name}" for alias in node.names)]
        else:
            continue
        found |= {name for name in names if name in MODULES and name != "siege_mj"}
    return found - {module}


GRAPH = {module: imports_of(module) for module in MODULES if module != "siege_mj"}


def test_every_module_has_a_layer():
    for module in GRAPH:
        layer_of(module)


def test_names_in_strings_count_as_imports():
    source = (
        'import importlib\nimportlib.import_module("siege_mj.training.run")\n'
        'ENTRY = "siege_mj.training.team:TeamSACRun"\nTEXT = "see siege_mj.cli for more"\n'
    )
    found = imports_of("siege_mj.algorithms", source)
    assert found == {"siege_mj.training.run", "siege_mj.training.team"}


def test_entry_points_name_existing_modules_of_the_top_layer():
    project = tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())["project"]
    for entry, target in project["scripts"].items():
        module = named_module(target)
        assert module is not None, f"[project.scripts] {entry} = {target!r}: no such module"
        assert layer_of(module) == len(LAYERS) - 1, f"{entry} -> {module}: not the CLI layer"


def test_no_module_imports_a_higher_layer():
    upward = [
        f"{module} (layer {layer_of(module)}) imports {target} (layer {layer_of(target)})"
        for module, targets in GRAPH.items()
        for target in targets
        if layer_of(target) > layer_of(module)
    ]
    assert not upward, "\n".join(upward)


def test_policies_see_tensors_only():
    outside = [
        f"{module} imports {target}"
        for module, targets in GRAPH.items()
        if module.startswith(SELF_CONTAINED)
        for target in targets
        if not target.startswith(SELF_CONTAINED)
    ]
    assert not outside, "\n".join(outside)


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a list of modules, or None (depth-first search with colours)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_no_import_cycles():
    # A package's __init__ may re-export its own modules; that is not a circle between modules.
    graph = {m: {t for t in targets if not m.startswith(t + ".")} for m, targets in GRAPH.items()}
    cycle = find_cycle(graph)
    assert cycle is None, " -> ".join(cycle or [])


def test_the_cycle_finder_finds_cycles():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None
