"""The package's shape (ARCHITECTURE.md): the layer order of its folders (a folder imports
only folders below it, function-level imports included), no import loop between modules,
no module far over 400 lines, and every compiled module under the content-checked cache."""

from __future__ import annotations

import ast
from pathlib import Path

import handover_sim

PACKAGE = Path(handover_sim.__file__).parent
MAX_LINES = 420

#: The layers, bottom first (ARCHITECTURE.md): a folder (or top-level module) imports only
#: its own and those of lower layers. Within the bottom layer modules may import each
#: other (no loop: `test_no_import_loop_even_through_function_level_imports`).
LAYERS: tuple[tuple[str, ...], ...] = (
    ("blas", "errors", "paths", "physics", "config", "numba_ext", "mjdata", "versions"),
    ("robot",),
    ("sensing",),
    ("rig",),
    ("objects",),
    ("human", "policy"),
    ("trial",),
    ("viz",),
    ("experiment",),
    ("env", "dataset"),
    ("training",),
    ("bench",),
    ("commands",),
    ("cli", "handover_sim"),
)
RANK = {unit: rank for rank, units in enumerate(LAYERS) for unit in units}


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        name = ".".join(("handover_sim", *path.relative_to(PACKAGE).with_suffix("").parts))
        out[name.removesuffix(".__init__")] = path
    return out


def _graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text())):  # every import, at any depth
            if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("handover_sim"):
                for alias in node.names:
                    full = f"{node.module}.{alias.name}"
                    graph[name].add(full if full in modules else node.module)
            elif isinstance(node, ast.Import):
                graph[name] |= {a.name for a in node.names if a.name.startswith("handover_sim")}
        graph[name] = {t for t in graph[name] if t in modules and t != name}
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def _unit(module: str) -> str:
    """The folder (or top-level module) a module belongs to: its layer unit."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def _against_the_layers(graph: dict[str, set[str]]) -> list[str]:
    """Every import of a module from a unit of its own layer or a higher one (but within
    its own unit, or within the bottom layer)."""
    wrong = []
    for source, targets in graph.items():
        for target in targets:
            a, b = _unit(source), _unit(target)
            if a != b and not (RANK[a] == RANK[b] == 0) and RANK[b] >= RANK[a]:
                wrong.append(f"{source} ({a}, layer {RANK[a]}) imports {target} ({b}, layer {RANK[b]})")
    return sorted(wrong)


def test_every_folder_has_a_layer():
    assert {_unit(name) for name in _modules()} <= set(RANK), sorted({_unit(n) for n in _modules()} - set(RANK))


def test_folders_import_only_lower_layers_even_inside_functions():
    assert _against_the_layers(_graph(_modules())) == []


def test_no_folder_imports_a_folder_that_imports_it_back():
    folders: dict[str, set[str]] = {}
    for source, targets in _graph(_modules()).items():
        folders.setdefault(_unit(source), set()).update(_unit(t) for t in targets if _unit(t) != _unit(source))
    assert [(a, b) for a in folders for b in folders[a] if a in folders.get(b, ())] == []


def test_the_layer_check_finds_a_back_pointing_import():
    graph = {"handover_sim.sensing.ft": {"handover_sim.robot.model"}, "handover_sim.robot.model": set(),
             "handover_sim.trial.run": {"handover_sim.viz.recorder"}, "handover_sim.viz.recorder": set(),
             "handover_sim.human.hand": {"handover_sim.policy.interface"}, "handover_sim.policy.interface": set(),
             "handover_sim.config": {"handover_sim.errors"}, "handover_sim.errors": set()}
    assert _against_the_layers(graph) == [
        "handover_sim.human.hand (human, layer 5) imports handover_sim.policy.interface (policy, layer 5)",
        "handover_sim.trial.run (trial, layer 6) imports handover_sim.viz.recorder (viz, layer 7)"]


def test_every_compiled_module_uses_the_content_checked_cache():
    """A module that compiles with numba does it through `numba_ext.kernel` (whose import
    first drops caches built from other sources), never with numba's own decorators."""
    from handover_sim.numba_ext import kernel_sources

    def imports_numba(path: Path) -> bool:
        return any((isinstance(n, ast.ImportFrom) and (n.module or "").split(".")[0] == "numba")
                   or (isinstance(n, ast.Import) and any(a.name.split(".")[0] == "numba" for a in n.names))
                   for n in ast.walk(ast.parse(path.read_text())))

    compiled = {p for p in PACKAGE.rglob("*.py") if p.name != "numba_ext.py" and imports_numba(p)}
    sources = set(kernel_sources())
    assert compiled <= sources
    assert len(sources) >= 10  # the controller's, the gripper's, the F/T sensor's, the hand's, …
    assert [p.name for p in sources if "njit" in p.read_text() and p.name != "numba_ext.py"] == []


def test_no_import_loop_even_through_function_level_imports():
    assert _cycle(_graph(_modules())) is None


def test_the_cycle_finder_finds_a_loop():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]


def test_no_module_far_over_400_lines():
    long = {name: n for name, path in _modules().items() if (n := len(path.read_text().splitlines())) > MAX_LINES}
    assert not long, long
