"""The package layout is the architecture: imports flow one way, with no hidden cycles.

Every ``import`` of a ``humanlike`` module is read from the source (function-level imports and
``TYPE_CHECKING`` blocks included, since a function-level import only hides a dependency), and
checked against the layer order of the README's layout section.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "humanlike"

# lowest first; a module may import its own layer and the layers before it
LAYERS = [
    {"_version", "_jit", "_checks", "_io", "exceptions", "parallel"},
    {"swivel"},
    {"kinematics"},
    {"datasets", "viz"},  # viz draws robots and arrays; it knows kinematics only
    {"learning"},
    {"control", "op3", "nav", "eeg"},  # nav: indoor world, depth camera, TaiNet (torch, no
    # learning); eeg: EEG decoders and the gripper episode, which runs the controller
    {"robots", "demo", "__init__"},
    {"cli"},
]
# imports that name a module only for static types (never run)
TYPE_ONLY = {("robots", "op3"), ("robots", "kinematics")}


def _layer(top: str) -> int:
    for i, names in enumerate(LAYERS):
        if top in names:
            return i
    raise AssertionError(f"humanlike.{top} is in no layer of this test; add it to LAYERS")


def _module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("humanlike")}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.startswith("humanlike"):
                out.add(node.module)
                # "from humanlike.x import y" may import the submodule humanlike.x.y
                out |= {f"{node.module}.{a.name}" for a in node.names}
    return out


def _graph() -> dict[str, set[str]]:
    files = {_module_name(p): p for p in PKG.rglob("*.py")}
    graph = {}
    for name, path in files.items():
        graph[name] = {m for m in _imports(path) if m in files and m != name}
    return graph


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_no_module_imports_from_a_layer_above_its_own():
    bad = []
    for mod, deps in _graph().items():
        for dep in deps:
            a, b = _top(mod), _top(dep)
            if (a, b) in TYPE_ONLY:
                continue
            if _layer(b) > _layer(a):
                bad.append(f"{mod} -> {dep}")
    assert not bad, "imports against the layer order:\n" + "\n".join(sorted(bad))


def test_no_import_cycles_between_modules():
    graph = _graph()
    # a package __init__ re-exporting its submodules is not a cycle of theirs
    edges = {m: {d for d in deps if not m.startswith(d + ".")} for m, deps in graph.items()}
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(edges[m]):
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d) :] + [d])
            elif d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m)
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


@pytest.mark.parametrize("layer", ["swivel", "kinematics", "datasets"])
def test_lower_layers_do_not_import_torch(layer):
    for path in (PKG / layer).rglob("*.py"):
        tree = ast.parse(path.read_text())
        names = {
            a.name.split(".")[0]
            for n in ast.walk(tree)
            if isinstance(n, ast.Import)
            for a in n.names
        } | {
            n.module.split(".")[0]
            for n in ast.walk(tree)
            if isinstance(n, ast.ImportFrom) and n.module
        }
        assert "torch" not in names, path
