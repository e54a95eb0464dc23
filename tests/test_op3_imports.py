"""Which op3 modules load torch: the package docstring's list, held true."""

import ast
import subprocess
import sys
from pathlib import Path

import humanlike.op3

OP3 = Path(humanlike.op3.__file__).parent
TORCH_FREE = ("paper", "robot", "scene", "render", "teleop", "dataset", "report", "exceptions")
WITH_TORCH = ("augment", "models", "train", "closed_loop")


def _top_level_imports(module: str) -> set[str]:
    tree = ast.parse((OP3 / f"{module}.py").read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in tree.body:  # module level only: imports inside functions are lazy
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def _imports_torch(module: str, seen: frozenset[str] = frozenset()) -> bool:
    names = _top_level_imports(module)
    if any(n == "torch" or n.startswith("torch.") for n in names):
        return True
    inner = {n.removeprefix("humanlike.op3.") for n in names if n.startswith("humanlike.op3.")}
    return any(_imports_torch(m, seen | {module}) for m in inner - seen)


def test_the_docstring_names_exactly_the_modules_that_import_torch():
    modules = sorted(p.stem for p in OP3.glob("*.py") if p.stem != "__init__")
    assert sorted(TORCH_FREE + WITH_TORCH) == modules
    doc = " ".join(humanlike.op3.__doc__.split())
    torch_part = doc[doc.index("Torch is imported by") :]
    for m in modules:
        assert _imports_torch(m) == (m in WITH_TORCH), m
        assert (f"humanlike.op3.{m}`" in torch_part) == (m in WITH_TORCH), m


def test_torch_free_modules_and_load_robot_do_not_import_torch():
    imports = "\n".join(f"import humanlike.op3.{m}" for m in TORCH_FREE)
    code = f"import sys, humanlike\nhumanlike.load_robot('op3')\n{imports}\n"
    code += "print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split()[-1] == "False"
