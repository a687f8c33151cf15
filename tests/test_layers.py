"""The package's layers: no import circle, and no import from a higher layer into a lower one.

The imports are read from the source with :mod:`ast`, every one of them: at module level,
inside functions and methods, and under ``if TYPE_CHECKING:``. ``from package import name``
counts as an import of ``package.name`` when that is a module of ours, else of ``package``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "slipplan"

#: The layers, lowest first; a module may import only from its own layer and the ones before.
#: A module belongs to the longest prefix listed; the root package (``slipplan/__init__.py``,
#: the curated public API) and ``__main__`` are the top.
LAYERS: tuple[tuple[str, ...], ...] = (
    (
        "slipplan.errors",
        "slipplan._validate",
        "slipplan._io",
        "slipplan._version",
        "slipplan.limits",
    ),
    ("slipplan.geometry",),
    ("slipplan.robots", "slipplan.terrain"),
    ("slipplan.model",),
    ("slipplan.problem",),
    ("slipplan.planner",),
    ("slipplan.motion",),
    ("slipplan.verification",),
    ("slipplan.plots",),
    ("slipplan.pipeline", "slipplan.batch", "slipplan.atlas"),
    ("slipplan.commands", "slipplan.cli"),
    ("slipplan", "slipplan.__main__"),
)


def module_name(path: Path, root: Path) -> str:
    """Dotted module name of a source file under ``root`` (a package is its ``__init__``)."""
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def read_modules(root: Path) -> dict[str, ast.Module]:
    """Every module of the package at ``root``, parsed."""
    return {
        module_name(path, root): ast.parse(path.read_text(encoding="utf-8"), str(path))
        for path in sorted(root.rglob("*.py"))
    }


def _resolve(target: str, known: set[str]) -> str | None:
    """The longest known module that ``target`` names or lies in."""
    parts = target.split(".")
    for end in range(len(parts), 0, -1):
        name = ".".join(parts[:end])
        if name in known:
            return name
    return None


def import_graph(modules: dict[str, ast.Module]) -> dict[str, set[str]]:
    """Module -> the package's modules it imports (anywhere in its source)."""
    known = set(modules)
    root = min(known, key=len)
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, tree in modules.items():
        is_package = any(other.startswith(name + ".") for other in known) or name == root
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = name.split(".") if is_package else name.split(".")[:-1]
                    anchor = anchor[: len(anchor) - (node.level - 1)]
                    base = ".".join([*anchor, base] if base else anchor)
                targets = [f"{base}.{alias.name}" for alias in node.names]
            for target in targets:
                found = _resolve(target, known)
                if found is not None and found != name:
                    graph[name].add(found)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle ``[a, b, ..., a]``, or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (found := visit(nxt)) is not None:
                return found
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (cycle := visit(start)) is not None:
            return cycle
    return None


def layer_of(module: str) -> int:
    """Index in :data:`LAYERS` of the longest prefix of ``module``."""
    best, best_len = -1, -1
    for index, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            matches = module == prefix or (prefix != "slipplan" and module.startswith(prefix + "."))
            if matches and len(prefix) > best_len:
                best, best_len = index, len(prefix)
    if best < 0:
        raise KeyError(module)
    return best


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    """Every import from a module into a higher layer than its own."""
    return sorted(
        f"{src} (layer {layer_of(src)}) imports {dst} (layer {layer_of(dst)})"
        for src, dsts in graph.items()
        for dst in dsts
        if layer_of(dst) > layer_of(src)
    )


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return import_graph(read_modules(PACKAGE))


def test_every_module_has_a_layer(graph: dict[str, set[str]]) -> None:
    unplaced = []
    for module in graph:
        try:
            layer_of(module)
        except KeyError:
            unplaced.append(module)
    assert not unplaced, f"modules in no layer of LAYERS: {unplaced}"


def test_no_import_cycle(graph: dict[str, set[str]]) -> None:
    cycle = find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle or [])


def test_no_import_from_a_higher_layer(graph: dict[str, set[str]]) -> None:
    wrong = upward_imports(graph)
    assert not wrong, "imports against the layer order:\n" + "\n".join(wrong)


def test_the_walker_sees_imports_inside_functions_and_finds_circles(tmp_path: Path) -> None:
    """The checks themselves on a made-up package: a circle closed by an import inside a
    function, a relative import, and an import from a lower module into a higher one."""
    pkg = tmp_path / "slipplan"
    (pkg / "model").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "errors.py").write_text("def f():\n    from slipplan.model import stance\n")
    (pkg / "model" / "__init__.py").write_text("")
    (pkg / "model" / "stance.py").write_text("from ..errors import f\n")
    found = import_graph(read_modules(pkg))
    assert found["slipplan.errors"] == {"slipplan.model.stance"}
    assert found["slipplan.model.stance"] == {"slipplan.errors"}
    assert find_cycle(found) == ["slipplan.errors", "slipplan.model.stance", "slipplan.errors"]
    assert upward_imports(found) == [
        "slipplan.errors (layer 0) imports slipplan.model.stance (layer 3)"
    ]
    found["slipplan.errors"].clear()
    assert find_cycle(found) is None and upward_imports(found) == []


#: Folders whose modules the README's layout table lists one by one (``commands/`` is "one
#: module per command").
MAPPED = ("model", "problem", "planner", "motion", "verification", "verification/simulate",
          "plots", "batch", "atlas")  # fmt: skip
#: A module may hold about this many lines (the style rule: one concept per module).
MAX_MODULE_LINES = 420


def _layout_rows() -> list[str]:
    text = (PACKAGE.parent / "README.md").read_text(encoding="utf-8")
    start = text.index("\nLayout:")
    return [line for line in text[start:].splitlines() if line.startswith("| ")]


@pytest.mark.parametrize("folder", MAPPED)
def test_the_readme_layout_table_names_every_module(folder: str) -> None:
    name = folder.rsplit("/", 1)[-1]
    rows = [row for row in _layout_rows() if f"`{name}/`" in row]
    assert len(rows) == 1, f"one row of the README's layout table holds `{name}/`"
    stems = sorted(p.stem for p in (PACKAGE / folder).glob("*.py") if p.stem != "__init__")
    missing = [stem for stem in stems if f"`{stem}`" not in rows[0]]
    assert not missing, f"README's layout table does not name {folder}/{missing}"


def test_no_module_is_much_over_400_lines() -> None:
    long = {
        str(path.relative_to(PACKAGE.parent)): count
        for path in sorted(PACKAGE.rglob("*.py"))
        if (count := len(path.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES
    }
    assert not long, f"modules over {MAX_MODULE_LINES} lines (split along concept lines): {long}"
