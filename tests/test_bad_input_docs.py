"""docs/errors.md stays in step with the code (issue 11: "docs say, per public function, what
it raises").

The page names every exception class of humanlike, every top-level function and every CLI
verb; every function, method and class it names exists; every test its issue-11 checklist
cites exists. A renamed function, a new exception class or verb, or a removed test turns this
red until the page follows.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = (ROOT / "docs" / "errors.md").read_text(encoding="utf-8")
CODE = re.findall(r"`([^`]+)`", PAGE)  # every inline code span

# the modules whose exception classes the page must name
EXCEPTION_MODULES = [
    "humanlike.exceptions",
    "humanlike.datasets.exceptions",
    "humanlike.datasets.readers",
    "humanlike.control.exceptions",
    "humanlike.op3.exceptions",
    "humanlike.eeg.exceptions",
    "humanlike.nav.exceptions",
    "humanlike.nav.imitation.exceptions",
    "humanlike.parallel",
]
# short class names the page uses for methods (``Arm.ik``)
CLASSES = {
    "Robot": "humanlike.kinematics.Robot",
    "Arm": "humanlike.kinematics.Arm",
    "SRSArm": "humanlike.kinematics.SRSArm",
    "Demonstration": "humanlike.datasets.Demonstration",
    "ComfortPrior": "humanlike.datasets.ComfortPrior",
    "SwivelModel": "humanlike.learning.SwivelModel",
    "HumanlikeController": "humanlike.control.HumanlikeController",
    "ControllerConfig": "humanlike.control.ControllerConfig",
    "Viewer": "humanlike.viz.Viewer",
    "StepInfo": "humanlike.control.StepInfo",
}


def _resolve(dotted: str) -> object:
    """The object a dotted name refers to: the longest importable module, then attributes."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for name in parts[i:]:
            obj = getattr(obj, name)  # AttributeError: the page names what does not exist
        return obj
    raise ImportError(dotted)


def _exception_classes() -> dict[str, type]:
    from humanlike.exceptions import HumanlikeError

    out = {}
    for module in EXCEPTION_MODULES:
        m = importlib.import_module(module)
        for name, obj in vars(m).items():
            if (
                inspect.isclass(obj)
                and issubclass(obj, HumanlikeError)
                and obj.__module__ == module
            ):
                out[name] = obj
    return out


def test_every_exception_class_is_named_on_the_page():
    classes = _exception_classes()
    assert len(classes) >= 20  # the 13 of humanlike.exceptions and the subsystems' ones
    missing = sorted(name for name in classes if name not in CODE)
    assert not missing, f"docs/errors.md does not name {missing}"


def test_every_exception_class_the_page_names_exists_and_has_the_parents_it_says():
    classes = _exception_classes()
    rows = re.findall(r"^\| `(\w+)` \|(.*)$", PAGE, flags=re.M)
    assert len(rows) >= len(classes)
    for name, rest in rows:
        assert name in classes, f"the table names {name}, which is not an exception of humanlike"
        parents = [c for c in re.findall(r"`(\w+)`", rest) if c not in ("Exception",)]
        said = [p for p in parents if p in classes or p in ("ValueError", "KeyError")]
        bases = {b.__name__ for b in classes[name].__mro__[1:]}
        assert said or name == "HumanlikeError", f"the row of {name} names no parent"
        for p in said:
            assert p in bases, f"{name} is said to subclass {p}; its bases are {bases}"


def test_every_function_and_class_the_page_names_exists():
    named = set()
    for span in CODE:
        m = re.match(r"^(humanlike(?:\.\w+)+)", span)
        if m:
            named.add(m.group(1))
            continue
        m = re.match(r"^(\w+)\.(\w+)\b", span)
        if m and m.group(1) in CLASSES:
            named.add(f"{CLASSES[m.group(1)]}.{m.group(2)}")
    assert len(named) >= 60
    bad = []
    for dotted in sorted(named):
        try:
            _resolve(dotted)
        except (ImportError, AttributeError) as exc:
            bad.append(f"{dotted} ({type(exc).__name__}: {exc})")
    assert not bad, "docs/errors.md names what does not exist:\n" + "\n".join(bad)


def test_every_top_level_function_and_cli_verb_is_on_the_page():
    import humanlike
    from humanlike.cli import main
    from humanlike.cli.op3 import op3

    for name in humanlike.__all__:
        if callable(getattr(humanlike, name)) and name != "HumanlikeError":
            assert any(s.startswith(f"humanlike.{name}") for s in CODE), name
    verbs = [v for v in main.list_commands(None) if v != "op3"]  # type: ignore[arg-type]
    verbs += [f"op3 {v}" for v in op3.list_commands(None)]  # type: ignore[arg-type]
    missing = [v for v in verbs if f"humanlike {v}" not in CODE]
    assert not missing, f"docs/errors.md has no row for the verbs {missing}"


def _test_names(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}


def test_every_test_the_checklist_cites_exists():
    cited = re.findall(r"`(tests/[\w/]+\.py)::(\w+)`", PAGE)
    assert len(cited) >= 50
    missing = []
    for file, name in cited:
        path = ROOT / file
        if not path.exists() or name not in _test_names(path):
            missing.append(f"{file}::{name}")
    assert not missing, "docs/errors.md cites tests that do not exist:\n" + "\n".join(missing)


@pytest.mark.parametrize("section", ["1.", "2.", "3.", "4.", "5.", "6."])
def test_the_checklist_has_every_section_of_the_issue(section):
    assert re.search(rf"^### {re.escape(section)} ", PAGE, flags=re.M), section
