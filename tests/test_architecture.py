"""The package's structure: no import cycles between dynid's modules, imports inside functions too.

The import graph is built from the source (ast), not by importing: an edge a → b for every
``import dynid.b`` / ``from dynid.b import x`` / ``from . import b`` anywhere in module a,
function bodies and ``if TYPE_CHECKING:`` blocks included: a type a module names is a dependency
even where it is not imported at run time, and a cycle through one is a layering mistake.
``from dynid.p import name`` points at the submodule ``dynid.p.name`` when there is one, else at
the package ``dynid.p`` (its ``__init__``).
"""

import ast
from pathlib import Path

import pytest

import dynid

SRC = Path(dynid.__file__).resolve().parent


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in SRC.rglob("*.py")}


def _imports(tree: ast.AST, module: str, is_package: bool, modules: set[str]) -> set[str]:
    """The dynid modules that ``tree`` imports, anywhere in it."""
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                package = module if is_package else module.rsplit(".", 1)[0]
                for _ in range(node.level - 1):
                    package = package.rsplit(".", 1)[0]
                base = f"{package}.{node.module}" if node.module else package
            else:
                base = node.module or ""
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.add(sub if sub in modules else base)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return {m for m in found if m in modules and m != module}


def import_graph() -> dict[str, set[str]]:
    modules = _modules()
    names = set(modules)
    return {
        name: _imports(
            ast.parse(path.read_text(encoding="utf-8")), name, path.name == "__init__.py", names
        )
        for name, path in modules.items()
    }


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as a list of modules (first repeated at the end), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if nxt not in state:
                found = dfs(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = dfs(node)
            if found:
                return found
    return None


def test_the_graph_sees_imports_inside_functions_and_under_type_checking():
    tree = ast.parse(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from dynid.model.robot import Robot\n"
        "def f():\n    from dynid.identification import fit\n    import dynid.logs\n"
    )
    names = _imports(
        tree, "dynid.x", False, {"dynid.identification.fit", "dynid.logs", "dynid.model.robot"}
    )
    assert names == {"dynid.identification.fit", "dynid.logs", "dynid.model.robot"}


def test_find_cycle_finds_a_planted_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


@pytest.mark.slow
def test_no_import_cycles_in_dynid():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


#: The layers of docs/architecture.md, lowest first: a package may import its own layer and the
#: layers below it, never one above. ``dynid`` itself (the face) and ``dynid.__main__`` sit on
#: top of everything.
LAYERS = (
    ("exceptions", "_version", "_util"),
    ("dynamics",),
    ("model",),
    ("logs", "filters"),
    ("simulation", "plots", "viz"),
    ("identification",),
    ("workflow",),
    ("payload",),
    ("excite",),
    ("paper",),
    ("fleet",),
    ("cli",),
)


def _layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1 or parts[1] == "__main__":
        return len(LAYERS)
    for index, names in enumerate(LAYERS):
        if parts[1] in names:
            return index
    raise AssertionError(f"{module} is in no layer of LAYERS: add its package there")


def test_every_package_is_in_a_layer_and_imports_only_its_own_or_lower_layers():
    graph = import_graph()
    upward = sorted(
        f"{a} -> {b}" for a, deps in graph.items() for b in deps if _layer(b) > _layer(a)
    )
    assert not upward, "imports of a higher layer:\n" + "\n".join(upward)


def test_the_top_level_holds_at_most_six_modules():
    flat = sorted(p.name for p in SRC.glob("*.py"))
    assert len(flat) <= 6, flat
