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
    "examples/eeg_mains.py": Spec(
        stdout=(
            r"data: (subject S001 of \S+|synthetic runs \(\S+ is absent\))",
            r"\n +4 +\d+\.\d\d",
        ),
    ),
    "examples/eeg_held_out_runs.py": Spec(
        stdout=(r"\| 12 \| \[4, 8\] \|", r"all held-out runs: \d+ false in \d+\.\d\d min"),
        data=("eegmmidb",),
    ),
    "examples/eeg_inner_epochs.py": Spec(
        stdout=(r"pooled cnn_lstm, chosen epochs: window accuracy 0\.\d{3}, trial 0\.\d{3}",),
        data=("eegmmidb",),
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
    "examples/nav_explore.py": Spec(
        args=("--quick", "--out", "{out}"),
        files=("map.png", "depth.png"),
        stdout=(r"world 3: \d+\.\d m in 20 s, \d+ collisions",),
    ),
    "examples/nav_labels.py": Spec(
        stdout=(r"explore=view: \d+ frames", r"label=intent +0\.\d{3}"),
        json_keys=("load_average",),
    ),
    "examples/op3_manipulation.py": Spec(
        args=("--quick", "--out", "{out}"),
        files=("op3_closed_loop.png", "op3_camera.png", "op3_manipulation.html"),
        stdout=(r"RMS deviation from the teleoperated reference",),
    ),
    "examples/prior_ue_adl.py": Spec(
        stdout=(r"\| pooled \(all\) \| \d+ \| 0\.\d{4} \| 0\.\d{4} \|",),
        json_keys=("subject_mean_pooled", "subject_prior_pooled"),
        data=("ue_adl",),
    ),
    "examples/select_swivel_defaults.py": Spec(
        stdout=(r"\| dcnn sincos 15 ep 5 Hz residual on the prior \| 0\.\d{4} \|",),
        data=("ue_adl",),
    ),
    "examples/ship_human_model.py": Spec(
        args=("--quick", "--out", "{out}"),
        files=("human.safetensors", "human.md"),
        data=("ue_adl",),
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
    "examples/swivel_confidence.py": Spec(
        stdout=(r"std percentiles \[rad\]: p0 0\.\d{3}",), data=("ue_adl",)
    ),
    "examples/swivel_error_floor.py": Spec(
        stdout=(r"training mean +\d\.\d{4} +\d\.\d{4}", r"\bffnn +\d\.\d{4}"),
        data=("ue_adl",),
    ),
    "examples/swivel_people.py": Spec(
        stdout=(r"offset\+finetune +0\.\d{4}",),
        json_keys=("loso_rmse_pooled", "loso_within_1sd_coverage"),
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
    "benchmarks/eeg_decision.py": Spec(
        stdout=(r"median of 50 calls", r"tangent_space \(all of it\) +\d+\.\d{3} ms"),
        json_keys=("preprocessing_wall_ms", "tangent_space_cpu_ms"),
    ),
    "benchmarks/imitation_step.py": Spec(
        stdout=(r"small +smil-lstm +\d+\.\d\d ms per step +\(\d+\.\dx small SMIL\)",)
    ),
    "benchmarks/nav_decision.py": Spec(
        stdout=(r"frozen +one decision: median +\d", r"ratio eager / frozen \(medians\) \d"),
        json_keys=("frozen_ms_median", "eager_ms_median"),
    ),
    "benchmarks/nav_render.py": Spec(
        stdout=(r"exact +median +\d", r"ratio reference / compiled exact depth: \d+x"),
        json_keys=("exact_ms", "image_ms", "env_step_ms", "reference_ms"),
    ),
    "benchmarks/op3_render.py": Spec(stdout=(r"\d+x\d+",)),
    "benchmarks/parallel_speedup.py": Spec(stdout=(r"local +2 +\d+\.\d\d +\d+\.\d\dx",)),
    "benchmarks/qp_solvers.py": Spec(
        stdout=(r"\| pose \| daqp", r"range: median / daqp's: daqp/levels \d+\.\dx"),
        json_keys=(),
    ),
    "benchmarks/swivel_ik.py": Spec(
        stdout=(r"swivel_and_jacobian_us +median +\d+\.\d\d us",),
        json_keys=("swivel_and_jacobian_us", "swivel_us", "swivel_jacobian_us", "ik_us", "fk_us"),
    ),
    "benchmarks/swivel_predict.py": Spec(stdout=(r"ratio eager forward / fast predict\(x\)",)),
}

# Bad options each script refuses with argparse's usage line, "error: <what was expected>" and
# exit code 2 (no traceback): (script, arguments, a fragment of the message). The cheap ones run
# in the default suite (a second or two each, the script exits before its heavy imports or
# right after them); the rest in the slow one.
BAD_OPTIONS_FAST = [
    ("benchmarks/call_overheads.py", ("--n", "0"), "--n: expected a positive number of calls"),
    ("examples/eeg_held_out_runs.py", ("--min-correct", "-1"), "--min-correct: expected a rate"),
    ("examples/vis_lwr4_elbow_sweep.py", ("--frames", "2"), "--frames: expected at least 4"),
]
BAD_OPTIONS_SLOW = [
    ("examples/eeg_held_out_runs.py", ("--decoder", "x"), "--decoder: expected one of cnn_lstm"),
    ("benchmarks/controller_step.py", ("--cycles", "100"), "more than the 200 warm-up cycles"),
    ("benchmarks/controller_step.py", ("--quick", "--robot", "nope"), "unknown robot 'nope'"),
    ("benchmarks/eeg_decision.py", ("--decoders", "nope"), "--decoders: expected some of"),
    ("benchmarks/imitation_step.py", ("--sizes", "60by80"), "--sizes: expected sizes like"),
    ("benchmarks/nav_decision.py", ("--repeats", "0"), "--repeats: expected a positive"),
    ("benchmarks/nav_render.py", ("--poses", "0"), "--poses: expected a positive integer"),
    ("benchmarks/parallel_speedup.py", ("--workers", "1,x"), "--workers: expected worker"),
    ("benchmarks/qp_solvers.py", ("--cycles", "0"), "expected positive integers, got 0, 3"),
    ("benchmarks/swivel_ik.py", ("--n", "0"), "--n: expected a positive number of calls"),
    ("benchmarks/swivel_predict.py", ("--model", "nope"), "--model: nope: no such model file"),
    ("examples/eeg_inner_epochs.py", ("--epochs", "0"), "expected counts >= 1, got 60, 0"),
    ("examples/fit_human_assembly.py", ("--epochs", "0"), "--epochs: expected a positive"),
    ("examples/nav_labels.py", ("--seconds", "0"), "--seconds: expected a positive"),
    ("examples/prior_ue_adl.py", ("--jobs", "0"), "--jobs: expected a positive number"),
    ("examples/swivel_confidence.py", ("--every", "0"), "--every: expected a positive"),
    ("examples/swivel_people.py", ("--folds", "1"), "--folds: expected at least 2, got 1"),
    ("examples/eeg_mains.py", ("--data", "no/such/folder"), "--data: expected the EEGMMIDB"),
    (
        "examples/nav_collision_counterfactual.py",
        ("--worlds", "5-1", "--model", __file__),
        "--worlds: expected seeds like 100-114",
    ),  # fmt: skip
    ("examples/nav_explore.py", ("--seconds", "0"), "--seconds: expected at least 0.1 s"),
    ("examples/select_swivel_defaults.py", ("--only", "no such setting"), "--only: expected"),
    ("examples/sim_teleop_mounts_lwr4.py", ("--duration", "0"), "--duration: expected at least"),
    ("examples/compare_swivel_models.py", ("--quick", "--data", "no/such"), "--data: expected a"),
    ("examples/nav_explore.py", ("--out", f"{__file__}/out"), "--out: expected a folder that can"),
    (
        "examples/sim_nullspace_lwr4.py",
        ("--quick", "--out", f"{__file__}/out"),
        "Expected the parent folder of --out",
    ),
    ("examples/sim_teleop_lwr4.py", ("--quick", "--swivel-model", "nope"), "no such model file"),
]

# Scripts that read ../shared/data and, where it is absent, say so in one line and exit with
# status 1 (no traceback); each runs from a copy outside the checkout, where no data lie beside
# it: (script, a fragment of the message).
NO_DATA_FAST = [
    ("examples/eeg_held_out_runs.py", "no EEGMMIDB folder at"),
    ("examples/eeg_inner_epochs.py", "no EEGMMIDB folder at"),
    ("examples/prior_ue_adl.py", "no ue_adl recordings at"),
]
NO_DATA_SLOW = [
    ("examples/fit_human_assembly.py", "human_assembly recordings not found at"),
    ("examples/select_swivel_defaults.py", "needs the ue_adl recordings at"),
    ("examples/ship_human_model.py", "needs the ue_adl recordings at"),
    ("examples/sim_teleop_recording_lwr4.py", "recording not found:"),
    ("examples/swivel_confidence.py", "no recordings under"),
    ("examples/swivel_error_floor.py", "needs recordings at"),
    ("examples/swivel_people.py", "expected the ue_adl recordings at"),
]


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


def _run_script(path: Path, args, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1", "HUMANLIKE_NO_VIEWER": "1"}
    return subprocess.run(
        [sys.executable, str(path), *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def _params(rows, slow: bool):
    marks = [pytest.mark.slow] if slow else []
    return [pytest.param(*row, marks=marks, id=f"{row[0]} {' '.join(row[1])}") for row in rows]


@pytest.mark.parametrize("script", SCRIPTS, ids=_rel)
def test_every_script_says_what_it_does(script):
    """A module docstring, and an ArgumentParser whose description (``--help``) is given."""
    tree = ast.parse(script.read_text(encoding="utf-8"))
    doc = ast.get_docstring(tree)
    assert doc and len(doc.split()) > 10, f"{_rel(script)}: expected a module docstring"
    parsers = [
        n
        for n in ast.walk(tree)
        if isinstance(n, ast.Call)
        and isinstance(n.func, ast.Attribute | ast.Name)
        and getattr(n.func, "attr", getattr(n.func, "id", None)) == "ArgumentParser"
    ]
    assert parsers, f"{_rel(script)}: expected an argparse.ArgumentParser"
    for call in parsers:
        kw = {k.arg for k in call.keywords}
        assert "description" in kw, f"{_rel(script)}: ArgumentParser() without a description"


@pytest.mark.parametrize(
    ("rel", "args", "message"),
    _params(BAD_OPTIONS_FAST, slow=False) + _params(BAD_OPTIONS_SLOW, slow=True),
)
def test_bad_option_is_refused_without_a_traceback(rel, args, message, tmp_path):
    proc = _run_script(ROOT / rel, args, tmp_path)
    assert proc.returncode == 2, (proc.returncode, proc.stdout[-2000:], proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith(f"{Path(rel).name}: error: ") and message in last, last


@pytest.mark.parametrize(
    ("rel", "message"),
    [pytest.param(*r, id=r[0]) for r in NO_DATA_FAST]
    + [pytest.param(*r, marks=pytest.mark.slow, id=r[0]) for r in NO_DATA_SLOW],
)
def test_absent_data_is_said_in_one_line(rel, message, tmp_path):
    """Run from a copy at tmp/main/<rel>, so that ../shared/data resolves to tmp/shared/data."""
    copy = tmp_path / "main" / rel
    copy.parent.mkdir(parents=True)
    copy.write_text((ROOT / rel).read_text(encoding="utf-8"), encoding="utf-8")
    assert not (tmp_path / "shared").exists()
    proc = _run_script(copy, ("--quick",), tmp_path)
    assert proc.returncode == 1, (proc.returncode, proc.stdout[-2000:], proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and str(tmp_path / "shared") in lines[0], lines
