"""The package's import graph: no cycles, no upward imports, no private names across modules.

The layer order is stated in docs/architecture.md ("Layers"); every import counts, including
the lazy ones inside functions (they keep heavy dependencies off the import path, but they are
still dependencies).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "bctoolkit"

#: lower number = lower layer; a module may import only from its own layer or below
LAYERS = {"core": 0, "geometry": 1, "metrics": 1, "sim": 2, "likelihoods": 3, "estimators": 4,
          "policies": 5, "experiments": 6, "cli": 7}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def resolve(module: str, node: ast.ImportFrom) -> str:
    """The absolute module an ``ImportFrom`` names (relative imports resolved)."""
    if node.level == 0:
        return node.module or ""
    base = module.split(".")[: -node.level]
    return ".".join(base + ([node.module] if node.module else []))


def import_graph() -> dict[str, set[tuple[str, str]]]:
    """module -> {(imported module, imported name or "")} for every bctoolkit import."""
    graph: dict[str, set[tuple[str, str]]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        mod = module_name(path)
        edges = graph.setdefault(mod, set())
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                edges.update((a.name, "") for a in node.names if a.name.startswith("bctoolkit"))
            elif isinstance(node, ast.ImportFrom):
                target = resolve(mod, node)
                if target.startswith("bctoolkit"):
                    edges.update((target, a.name) for a in node.names)
    return graph


def layer(module: str) -> int | None:
    parts = module.split(".")
    return LAYERS.get(parts[1]) if len(parts) > 1 else None


def target_module(graph, target: str, name: str) -> str:
    """``from a.b import c``: c may itself be a module (a.b.c) or a name defined in a.b."""
    sub = f"{target}.{name}"
    return sub if sub in graph else target


GRAPH = import_graph()


def test_the_graph_sees_the_package():
    assert "bctoolkit.estimators.smc" in GRAPH
    assert any(t == "bctoolkit.core.belief" for t, _ in GRAPH["bctoolkit.estimators.smc"])
    assert all(layer(m) is not None for m in GRAPH if m.count(".") >= 1)


def test_no_upward_imports():
    upward = []
    for mod, edges in GRAPH.items():
        for target, name in edges:
            lm, lt = layer(mod), layer(target_module(GRAPH, target, name))
            if lm is not None and lt is not None and lt > lm:
                upward.append(f"{mod} -> {target}.{name}")
    assert not upward, "imports from a higher layer:\n" + "\n".join(sorted(upward))


def test_no_private_names_across_modules():
    private = []
    for mod, edges in GRAPH.items():
        for target, name in edges:
            tm = target_module(GRAPH, target, name)
            crosses = tm != mod
            if crosses and name.startswith("_") and tm == target and name != "__version__":
                private.append(f"{mod} imports {target}.{name}")
    assert not private, "\n".join(sorted(private))


def find_cycle(graph) -> list[str] | None:
    """A cycle of modules (first found, depth-first), or None."""
    adj = {m: sorted({target_module(graph, t, n) for t, n in e} & set(graph) - {m})
           for m, e in graph.items()}
    colour: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        colour[m] = 1
        stack.append(m)
        for n in adj[m]:
            if colour.get(n) == 1:
                return stack[stack.index(n):] + [n]
            if n not in colour and (c := visit(n)):
                return c
        stack.pop()
        colour[m] = 2
        return None

    for m in sorted(adj):
        if m not in colour and (c := visit(m)):
            return c
    return None


def test_no_import_cycles():
    # package __init__ modules re-export their children; they are not part of a cycle
    graph = {m: e for m, e in GRAPH.items()
             if not (PACKAGE.parent / m.replace(".", "/")).is_dir()}
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


@pytest.mark.parametrize("graph, expected", [
    ({"a": {("b", "")}, "b": {("c", "")}, "c": {("a", "")}}, ["a", "b", "c", "a"]),
    ({"a": {("b", "")}, "b": {("c", "")}, "c": set()}, None),
])
def test_cycle_finder_known_answers(graph, expected):
    assert find_cycle(graph) == expected


#: the world's own modules (its as-built instances, sensor models, the simulated robot)
WORLD_MODULES = ("bctoolkit.sim.as_built", "bctoolkit.sim.adapter", "bctoolkit.sim.noise",
                 "bctoolkit.sim.iiwa")
#: the estimators' side: what may learn of the world through observations only
MODEL_PACKAGES = ("bctoolkit.estimators", "bctoolkit.likelihoods", "bctoolkit.policies",
                  "bctoolkit.sim.contact", "bctoolkit.sim.render")


def reaches(graph, start: str) -> set[str]:
    """Every module ``start`` imports, directly or through others."""
    seen, todo = set(), [start]
    while todo:
        m = todo.pop()
        for t, n in graph.get(m, ()):
            tm = target_module(graph, t, n)
            if tm not in seen:
                seen.add(tm)
                todo.append(tm)
    return seen


def is_world(module: str) -> bool:
    return any(module == w or module.startswith(w + ".") for w in WORLD_MODULES)


def test_no_model_module_imports_the_world():
    leaks = []
    for mod in GRAPH:
        if any(mod == p or mod.startswith(p + ".") for p in MODEL_PACKAGES):
            leaks += [f"{mod} -> {t}" for t in sorted(reaches(GRAPH, mod)) if is_world(t)]
    assert not leaks, "model modules that see the world:\n" + "\n".join(leaks)


def test_the_world_leak_finder_finds_a_planted_leak():
    graph = {"bctoolkit.likelihoods.x": {("bctoolkit.core.y", "")},
             "bctoolkit.core.y": {("bctoolkit.sim.as_built", "draw_as_built")},
             "bctoolkit.sim.as_built": set()}
    assert any(is_world(t) for t in reaches(graph, "bctoolkit.likelihoods.x"))
    assert "bctoolkit.sim.as_built" in GRAPH and "bctoolkit.estimators.smc" in GRAPH
