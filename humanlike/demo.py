"""The main job (``humanlike demo``) on the embedded synthetic data, written as one report.

1. the swivel-model comparison (DCNN, FFNN, CFNN, LSTM, leave-one-trajectory-out;
   quick by default, ``--full`` for 10 runs with the paper's schedules);
2. a DCNN fitted on all five default trajectories, saved as ``swivel_dcnn.safetensors`` (the
   report links it and says how to use it; the scenarios below use the shipped human model);
3. the three controller scenarios on the LWR4: null-space psi sweep, impedance under an unknown
   15 N push with the adaptive term on and off, and teleoperation of a demonstrated hand
   trajectory with psi_hat from the shipped human model (``load_swivel("human")``, trained on
   real people; with and without the swivel task), once with the robot upright and once on the
   human-like shoulder mount;
4. ``README.md`` in the output folder: the tables of all of it, linking the sub-reports, plots
   and (with ``--html``) the meshcat animations.

Every number in the report is read from the files the steps wrote.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import click

from humanlike._io import atomic_write_text

__all__ = ["run_demo"]

_CONTROL_KEYS = [
    ("hand_pos_rmse_m", "hand position RMSE [m]"),
    ("hand_rot_rmse_rad", "hand rotation RMSE [rad]"),
    ("swivel_rmse_rad", "swivel RMSE [rad]"),
    ("max_abs_torque_ratio", "max abs torque / limit"),
    ("joint_limit_violations", "joint-limit violations"),
    ("nan_count", "NaN count"),
    ("qp_failures", "QP failures"),
    ("step_us_median", "control cycle median [us]"),
]
_EXTRA_KEYS = {
    "impedance": [
        ("adaptive_on_hand_pos_rmse_m", "hand RMSE, adaptive on [m]"),
        ("adaptive_off_hand_pos_rmse_m", "hand RMSE, adaptive off [m]"),
        ("adaptive_rmse_reduction", "RMSE reduction by the adaptive term"),
    ],
    "teleop": [
        ("without_swivel_hand_pos_rmse_m", "hand RMSE without the swivel task [m]"),
        ("hand_error_ratio_with_vs_without", "hand RMSE ratio with / without swivel task"),
        ("psi_hat_source", "psi_hat source"),
    ],
}


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def run_demo(
    out: str | Path, full: bool = False, html: bool = False, progress: bool = True
) -> Path:
    """Run the main job and write ``<out>/README.md``; returns its path."""
    from humanlike.control.runner import run_and_save
    from humanlike.control.scenarios import ScenarioConfig
    from humanlike.learning import fit_swivel, run_comparison

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    click.echo("[1/3] swivel-model comparison on the default synthetic data ...")
    results = run_comparison(quick=not full, out_dir=out / "swivel", progress=progress)

    click.echo("[2/3] fitting a DCNN on all five default trajectories ...")
    model = fit_swivel(None, "dcnn")
    model.save(out / "swivel_dcnn.safetensors")

    click.echo("[3/3] controller scenarios on the LWR4 ...")
    control: dict[str, dict[str, Any]] = {}
    runs = {
        "nullspace": ScenarioConfig(name="nullspace"),
        "impedance": ScenarioConfig(name="impedance"),
        "teleop": ScenarioConfig(name="teleop", swivel_model="human"),
        "teleop_shoulder": ScenarioConfig(
            name="teleop", swivel_model="human", teleop_mount="shoulder"
        ),
    }
    for name, cfg in runs.items():
        control[name] = run_and_save(cfg, out / "control" / name, html=html)

    path = out / "README.md"
    wall = time.perf_counter() - t0
    atomic_write_text(path, _report(results, control, out, full, html, wall, model))
    click.echo(f"wrote {path}")
    return path


def _report(results, control, out: Path, full: bool, html: bool, wall: float, model=None) -> str:
    lines = [
        "# humanlike demo report",
        "",
        "Produced by `humanlike demo"
        + (" --full" if full else "")
        + (" --html" if html else "")
        + "` on the embedded synthetic demonstrations "
        "(a generator owned by the project, not recordings of people).",
        f"Wall time {wall:.0f} s. humanlike {results.get('version', '?')}.",
        "",
        "## 1. Swivel-angle models, leave-one-trajectory-out",
        "",
        f"{results.get('n_samples', '?')} samples, {results.get('folds', '?')} folds, "
        f"{results.get('runs', '?')} run(s) per fold"
        + (
            ""
            if full
            else " (quick run: fewer epochs, a smoke test rather than a result;"
            " `--full` for the real comparison)"
        )
        + ". Full report: [swivel/report.md](swivel/report.md).",
        "",
        "| model | RMSE [rad] | MAE [rad] | predict [us/sample] | median [us] | total time [s] "
        "| parameters |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in results.get("models", []):
        r = results[name]
        lines.append(
            f"| {name} | {r['rmse_mean']:.4f} +- {r['rmse_std']:.4f} | {r['mae_mean']:.4f} | "
            f"{r['predict_us_mean']:.2f} +- {r['predict_us_std']:.2f} | "
            f"{r['predict_us_median']:.2f} | {r['total_s_mean']:.1f} "
            f"| {r['n_params']} |"
        )
    if "baseline_mean" in results:
        b = results["baseline_mean"]
        lines.append(
            f"| training mean (baseline) | {b['rmse_mean']:.4f} +- {b['rmse_std']:.4f} | | | | | |"
        )
    if model is not None:
        lines += [
            "",
            f"A {model.kind.upper()} ({model.n_features_}-D input) fitted on all five default "
            "trajectories is saved as [swivel_dcnn.safetensors](swivel_dcnn.safetensors). "
            "Nothing in this report uses it (the control runs below take the shipped human "
            "model); to drive teleop with it: `humanlike simulate --scenario teleop "
            f"--swivel-model {out / 'swivel_dcnn.safetensors'} --out DIR`.",
        ]
    lines += [
        "",
        "## 2. Control on the LWR4",
        "",
        'The shipped human model (`humanlike.load_swivel("human")`, a DCNN ensemble trained '
        "on 12 real people, model card `humanlike/learning/shipped/human.md`) gives psi_hat in "
        "the teleop scenario; "
        "`teleop` has the LWR4 upright (its joint limits keep the elbow from the human's "
        "elbow-down posture), `teleop_shoulder` on the human-like shoulder mount "
        "(`--teleop-mount shoulder`, docs/control.md).",
        "",
        "| metric | " + " | ".join(control) + " |",
        "|---|" + "---|" * len(control),
    ]
    for key, label in _CONTROL_KEYS:
        lines.append(
            f"| {label} | " + " | ".join(_fmt(m.get(key, "n/a")) for m in control.values()) + " |"
        )
    for name in control:
        keys = _EXTRA_KEYS.get(name.split("_")[0] if name.startswith("teleop") else name)
        if not keys:
            continue
        lines += [
            "",
            f"**{name}**: "
            + "; ".join(f"{label} {_fmt(control[name].get(key, 'n/a'))}" for key, label in keys),
        ]
    lines += ["", "Plots and metrics per scenario:"]
    for name in control:
        folder = out / "control" / name
        pngs = sorted(p.name for p in folder.glob("*.png"))
        links = ", ".join(f"[{p}](control/{name}/{p})" for p in pngs)
        extra = f", [animation](control/{name}/animation.html)" if html else ""
        lines.append(f"- {name}: [metrics.json](control/{name}/metrics.json), {links}{extra}")
    lines.append("")
    return "\n".join(lines)
