"""Every script in examples/ and benchmarks/ runs with its small setting and does what it says.

The scripts are found by glob, so a new one is covered (and must declare ``--quick`` or
``--cycles``); ``SPECS`` says, per script, how it is made small and what it promises to print or
write. Each runs as a subprocess in a temporary folder (slow suite: ``pytest -m slow
tests/test_scripts.py``). Scripts that import the ``bench`` extra (pink, proxsuite, quadprog) or
read ``../shared/data`` skip, with the reason, where those are absent.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import math
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"
SCRIPTS = sorted((ROOT / "examples").glob("*.py")) + sorted((ROOT / "benchmarks").glob("*.py"))
SMALL_FLAGS = ("--quick", "--cycles")
BENCH_EXTRA = ("pink", "proxsuite", "quadprog")


@dataclass(frozen=True)
class Spec:
    """How a script is run small and what it must leave behind.

    Attributes:
        args: Command-line arguments; ``{out}`` is replaced by the run's output folder.
        files: Files (relative to ``{out}``) that must exist and be non-empty afterwards.
        stdout: Regular expressions that must each match somewhere in the standard output.
        json_keys: Keys of the JSON object printed as the last line of the standard output,
            each a finite number (None: no JSON line is promised).
        data: Files or folders under ``../shared/data`` the script reads.
    """

    args: tuple[str, ...] = ("--quick",)
    files: tuple[str, ...] = ()
    stdout: tuple[str, ...] = ()
    json_keys: tuple[str, ...] | None = None
    data: tuple[str, ...] = ()


SIM_FILES = ("metrics.json", "hand_error.png", "swivel.png", "torques.png")
SPECS: dict[str, Spec] = {
    "examples/compare_swivel_models.py": Spec(
        args=("--quick", "--out", "{out}"),
        files=("report.md", "results.json", "results.csv"),
        stdout=(r"\bdcnn\b.*\d\.\d{4} \+- \d\.\d{4}",),
    ),
    "examples/fit_human_assembly.py": Spec(
        stdout=(r"training mean\s+RMSE \d\.\d{4} rad", r"dcnn .*RMSE \d\.\d{4} rad"),
        data=("human_assembly",),
    ),
    "examples/nav_collision_counterfactual.py": Spec(
        args=("--quick", "--out", "{out}"),
        files=("counterfactual.json",),
        stdout=(r"what-if from 2 s before each collision", r"confidence_raw +\d+ "),
        json_keys=("wta", "confidence", "confidence_raw", "local"),
    ),
    "examples/op3_manipulation.py": Spec(
        args=("--quick", "--out", "{out}"),
        files=("op3_closed_loop.png", "op3_camera.png", "op3_manipulation.html"),
        stdout=(r"RMS deviation from the teleoperated reference",),
    ),
    "examples/sim_impedance_lwr4.py": Spec(
        args=("--quick", "--out", "{out}"),
        files=(*SIM_FILES, "hand_error_comparison.png"),
        stdout=(r'"scenario": "impedance"', r'"nan_count": 0\b'),
    ),
    "examples/sim_nullspace_lwr4.py": Spec(
        args=("--quick", "--out", "{out}"),
        files=SIM_FILES,
        stdout=(r'"scenario": "nullspace"', r'"nan_count": 0\b'),
    ),
    "examples/sim_teleop_lwr4.py": Spec(
        args=("--quick", "--out", "{out}"),
        files=SIM_FILES,
        stdout=(r'"scenario": "teleop"', r'"nan_count": 0\b'),
    ),
    "examples/sim_teleop_mounts_lwr4.py": Spec(
        stdout=(r"upright \(base z up\)", r"--teleop-mount shoulder"),
        json_keys=(),  # one object per mount, checked in _check_json
    ),
    "examples/sim_teleop_recording_lwr4.py": Spec(
        args=("--quick", "--out", "{out}"),
        files=SIM_FILES,
        stdout=(r'"swivel_vs_recorded_rmse_rad": \d', r'"nan_count": 0\b'),
        data=("human_assembly/Task1_Human1_trial1.txt",),
    ),
    "examples/swivel_error_floor.py": Spec(
        stdout=(r"training mean +\d\.\d{4} +\d\.\d{4}", r"\bffnn +\d\.\d{4}"),
        data=("ue_adl",),
    ),
    "examples/vis_lwr4_elbow_sweep.py": Spec(
        args=("--quick", "--out", "{out}/sweep.html"),
        files=("sweep.html",),
        stdout=(r"psi swept over \[-?\d+\.\d, -?\d+\.\d\] deg",),
    ),
    "benchmarks/call_overheads.py": Spec(stdout=(r"\d+\.\d\d us",), json_keys=()),
    "benchmarks/controller_step.py": Spec(
        stdout=(r"humanlike full cycle : median +\d+\.\d us",),
        json_keys=("step_us_median", "pink_us_median", "ratio"),
    ),
    "benchmarks/op3_render.py": Spec(stdout=(r"\d+x\d+",)),
    "benchmarks/qp_solvers.py": Spec(stdout=(r"\| pose \| daqp",), json_keys=()),
    "benchmarks/swivel_ik.py": Spec(
        stdout=(r"swivel_and_jacobian_us +median +\d+\.\d\d us",),
        json_keys=("swivel_and_jacobian_us", "swivel_us", "swivel_jacobian_us", "ik_us", "fk_us"),
    ),
    "benchmarks/swivel_predict.py": Spec(stdout=(r"ratio eager forward / fast predict\(x\)",)),
}


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _declared_options(path: Path) -> set[str]:
    """The option strings of every ``add_argument`` call in a script."""
    opts: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "add_argument"
        ):
            opts.update(
                a.value
                for a in node.args
                if isinstance(a, ast.Constant) and isinstance(a.value, str)
            )
    return opts


def _missing_bench_modules(path: Path) -> list[str]:
    text = path.read_text(encoding="utf-8")
    used = set(re.findall(rf"^\s*(?:import|from)\s+({'|'.join(BENCH_EXTRA)})\b", text, re.M))
    return sorted(m for m in used if importlib.util.find_spec(m) is None)


def _check_json(rel: str, spec: Spec, stdout: str) -> None:
    lines = [ln for ln in stdout.splitlines() if ln.strip()]
    assert lines, f"{rel} printed nothing"
    obj = json.loads(lines[-1])
    assert isinstance(obj, dict) and obj, f"{rel}: expected a JSON object last, got {lines[-1]!r}"
    for key in spec.json_keys or ():
        assert key in obj, f"{rel}: key {key!r} missing from {sorted(obj)}"
        assert isinstance(obj[key], (int, float)) and math.isfinite(obj[key]), (key, obj[key])
    if rel == "examples/sim_teleop_mounts_lwr4.py":
        assert len(obj) == 9  # six fixed mounts + the three --teleop-mount choices
        for row in obj.values():
            assert 0.0 <= row["feasible_in_limits"] <= 1.0


def test_scripts_are_found():
    names = {_rel(p) for p in SCRIPTS}
    assert "examples/sim_nullspace_lwr4.py" in names and "benchmarks/swivel_ik.py" in names


@pytest.mark.parametrize("script", SCRIPTS, ids=_rel)
def test_every_script_has_a_small_setting(script):
    """``--quick`` or ``--cycles`` is declared, and the slow run below uses it."""
    declared = _declared_options(script) & set(SMALL_FLAGS)
    assert declared, f"{_rel(script)}: expected an option {' or '.join(SMALL_FLAGS)}, found none"
    args = SPECS.get(_rel(script), Spec()).args
    assert declared & set(args), f"{_rel(script)}: the slow run does not use {sorted(declared)}"


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS, ids=_rel)
def test_script_runs_small(script, tmp_path):
    rel = _rel(script)
    spec = SPECS.get(rel, Spec())
    missing = _missing_bench_modules(script)
    if missing:
        pytest.skip(f"{rel} needs the bench extra (pip install -e '.[bench]'): {missing} absent")
    if rel not in SPECS and '"shared"' in script.read_text(encoding="utf-8"):
        spec = Spec(spec.args, spec.files, spec.stdout, spec.json_keys, data=("",))
    for item in spec.data:
        if not (SHARED_DATA / item).exists():
            pytest.skip(f"{rel} reads {SHARED_DATA / item}, which is absent")
    out = tmp_path / "out"
    args = [a.replace("{out}", str(out)) for a in spec.args]
    env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    env.pop("HUMANLIKE_NO_VIEWER", None)
    proc = subprocess.run(
        [sys.executable, str(script), *args],
        cwd=tmp_path,  # default output folders (out/...) land in the temporary folder
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, (
        f"{rel} {' '.join(args)} exited {proc.returncode}\n"
        f"stdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}"
    )
    for name in spec.files:
        f = out / name
        assert f.is_file() and f.stat().st_size > 0, f"{rel}: expected {name} in {out}"
    for pattern in spec.stdout:
        assert re.search(pattern, proc.stdout), f"{rel}: no {pattern!r} in\n{proc.stdout[-3000:]}"
    if spec.json_keys is not None:
        _check_json(rel, spec, proc.stdout)
