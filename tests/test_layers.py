"""The package's layers are one-way: the import graph of blind_cli has no cycle, the contracts sit at
the bottom, the scenario schema at the edge, and the planners and learners cannot import the truth.

The graph is read from the source (every ``import`` a module runs, at its top or inside a
function; not the ones under ``if TYPE_CHECKING:``, which only name types).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "blind_cli"

# Below the edge: what runs a planning problem, an episode, a learner, a critic. The schema
# (blind_cli.scenario) is read by the modules that turn a scenario into these (world.problems,
# world.scene, methods, demos, benchmark, commands, roadmap_cache).
CORE = (
    "blind_cli.contracts",
    "blind_cli.errors",
    "blind_cli.loop",
    "blind_cli.collision",
    "blind_cli.features",
    "blind_cli.registration",
    "blind_cli.registry",
    "blind_cli.record",
    "blind_cli.roadmap",
    "blind_cli.planners",
    "blind_cli.learners",
    "blind_cli.critics",
    "blind_cli.viz",
    "blind_cli.robot",
    "blind_cli.kinematics",
    "blind_cli.validity",
    "blind_cli.box_distance",
    "blind_cli.description",
    "blind_cli.timing",
    "blind_cli.world.cloud_files",
)
CORE += ("blind_cli.session",)  # a session's memory wraps the learners (blind_cli.session)
CORE += ("blind_cli.spherize",)  # blind spherize: meshes to spheres, below the robot description
# What the planners and learners must never import: the true scene, and whoever holds it.
TRUTH = (
    "blind_cli.world.scene",
    "blind_cli.world.problems",
    "blind_cli.critics",
    "blind_cli.demos",
    "blind_cli.scenario",
    "blind_cli.benchmark",
)


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def _type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def runtime_imports(path: Path) -> set[str]:
    """The blind_cli modules ``path`` imports when it runs (``from pkg import sub`` counts as sub)."""
    found: set[str] = set()

    def visit(node):
        if isinstance(node, ast.If) and _type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("blind_cli"))
        elif (
            isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("blind_cli") and not node.level
        ):
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                found.add(sub if sub in MODULES else node.module)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(path.read_text(), str(path)))
    return {m for m in found if m in MODULES}


GRAPH = {name: runtime_imports(path) - {name} for name, path in MODULES.items()}


def within(name: str, prefixes) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strong(w)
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
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def test_the_import_graph_has_no_cycle():
    assert cycles(GRAPH) == []


def test_the_check_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_contracts_are_at_the_bottom():
    assert GRAPH["blind_cli.contracts"] <= {"blind_cli.errors"}
    assert GRAPH["blind_cli.errors"] == set()


@pytest.mark.parametrize("name", sorted(n for n in MODULES if within(n, CORE)))
def test_the_core_does_not_read_the_scenario_schema(name):
    assert "blind_cli.scenario" not in GRAPH[name]


@pytest.mark.parametrize(
    "name", sorted(n for n in MODULES if within(n, ("blind_cli.planners", "blind_cli.learners", "blind_cli.session")))
)
def test_planners_and_learners_import_nothing_that_holds_the_truth(name):
    assert not {m for m in GRAPH[name] if within(m, TRUTH)}


def test_only_the_commands_import_the_cli():
    for name, imports in GRAPH.items():
        if not within(name, ("blind_cli.commands", "blind_cli.cli", "blind_cli.app", "blind_cli.__main__")):
            assert not {m for m in imports if within(m, ("blind_cli.commands", "blind_cli.cli", "blind_cli.app"))}, name


def test_no_library_module_picks_the_matplotlib_backend():
    """Only the command line chooses Agg (in ``cli.main``): a library user keeps their own backend."""
    for name, path in MODULES.items():
        calls = [
            n
            for n in ast.walk(ast.parse(path.read_text()))
            if isinstance(n, ast.Call)
            and isinstance(n.func, ast.Attribute)
            and n.func.attr == "use"
            and isinstance(n.func.value, ast.Name)
            and n.func.value.id == "matplotlib"
        ]
        assert not calls or name == "blind_cli.cli", name
