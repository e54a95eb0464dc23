"""Run a control scenario and save what it produced: metrics.json, plots, an animation."""

from __future__ import annotations

import json
import logging
import math
import sys
from pathlib import Path

import numpy as np

from humanlike._io import as_path, atomic_write_text, output_dir
from humanlike.control.plots import plot_comparison, plot_run
from humanlike.control.scenarios import SCENARIOS, ScenarioConfig, check_arm, run_scenario
from humanlike.control.teleop import teleop_trajectory
from humanlike.exceptions import InvalidInputError
from humanlike.kinematics.lwr4 import load_kuka_lwr4
from humanlike.swivel.angles import angle_rmse

__all__ = ["run_and_save"]

log = logging.getLogger(__name__)


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if hasattr(x, "item"):
        return _jsonable(x.item())
    return x


def _confidence_metrics(arm, cfg: ScenarioConfig, runs: dict) -> dict:
    """Teleop with a psi_hat std: the robot's psi against the human's where the model is
    confident (``psi_std <= swivel_std_min``) and where it is not, per run.
    """
    main = runs["main"]
    std = main.psi_std
    if cfg.name != "teleop" or main.t.size < 2 or not np.any(np.isfinite(std)):
        return {}
    dt = float(main.t[1] - main.t[0])
    _, psi_rec, _ = teleop_trajectory(arm, cfg, float(main.t[-1]) + dt)
    out: dict = {"swivel_std_min_rad": cfg.controller.swivel_std_min}
    out["swivel_std0_rad"] = cfg.controller.swivel_std0
    for key, res in runs.items():
        if key == "main":
            continue
        rec = np.array([psi_rec(float(t)) for t in res.t])
        ok = np.isfinite(res.psi)
        confident = ok & (res.psi_std <= cfg.controller.swivel_std_min)
        unsure = ok & ~(res.psi_std <= cfg.controller.swivel_std_min)
        out[f"{key}_confident_fraction"] = float(np.mean(confident[ok])) if ok.any() else None
        for name, mask in (("confident", confident), ("unsure", unsure)):
            out[f"{key}_swivel_vs_recorded_{name}_rmse_rad"] = (
                float(angle_rmse(res.psi[mask], rec[mask])) if mask.any() else None
            )
    return out


def run_and_save(
    cfg: ScenarioConfig,
    out: str | Path,
    viewer: bool = False,
    html: bool = False,
    arm=None,
) -> dict:
    """Run a scenario (:class:`~humanlike.control.scenarios.ScenarioConfig`) and save its outputs.

    Writes ``metrics.json``, ``hand_error.png``, ``swivel.png``, ``torques.png``, a comparison
    plot for the scenarios that run twice, and with ``viewer``/``html`` a meshcat animation
    (``animation.html``). For teleop with a psi_hat std it adds the robot's psi against the
    human's where the model is confident and where it is not (``*_confident_*``,
    ``*_unsure_*``).

    Args:
        cfg: The scenario.
        out: Output folder.
        viewer: Open a meshcat viewer.
        html: Write ``animation.html``.
        arm: The arm (``humanlike.load_robot(name)``); default the LWR4.

    Returns:
        The metrics.

    The scenario, the arm and ``out`` are checked before the output folder is made (missing
    parent folders included); where the run then refuses (a non-finite ``force``, a missing
    ``swivel_model`` file, ...) or fails, the folders this call made are removed again if they
    are still empty.

    Raises:
        InvalidInputError: ``cfg`` is not a :class:`ScenarioConfig` or names an unknown
            scenario; ``out`` is not a file name, is an existing file, or lies under a file or
            in a folder that cannot be written (``Expected the parent folder of out 'f.txt/o'
            to exist, got no folder 'f.txt'``); and what :func:`run_scenario` refuses.
        RobotModelError: ``arm`` is not a 7-DoF arm (as :func:`run_scenario`).
    """
    if not isinstance(cfg, ScenarioConfig):
        raise InvalidInputError(f"Expected cfg as a ScenarioConfig, got {type(cfg).__name__}")
    if cfg.name not in SCENARIOS:
        raise InvalidInputError(f"Expected scenario in {SCENARIOS}, got {cfg.name!r}")
    out = as_path(out, "out")
    if arm is None:
        arm = load_kuka_lwr4()
    check_arm(arm, cfg.name)  # before the output folder is made
    with output_dir(out, "out", parents=True) as folder:  # removed again while empty on failure
        return _run_and_save(cfg, folder, viewer, html, arm)


def _run_and_save(cfg: ScenarioConfig, out: Path, viewer: bool, html: bool, arm) -> dict:
    name = arm.name
    result = run_scenario(arm, cfg)
    metrics = dict(result.metrics)
    metrics.update(_confidence_metrics(arm, cfg, result.runs))
    metrics["robot"] = name
    metrics["scenario"] = cfg.name
    metrics["seed"] = cfg.seed
    metrics["solver"] = cfg.controller.solver
    main = result.runs["main"]
    plot_run(main, out, title=cfg.name)
    others = {k: v for k, v in result.runs.items() if k != "main"}
    if len(others) > 1:
        plot_comparison(others, out / "hand_error_comparison.png", title=cfg.name)
    if viewer or html:
        try:
            from humanlike.viz import Viewer

            stride = max(1, int(round(0.02 / cfg.controller.dt)))  # 50 frames per second
            v = Viewer(arm, enabled=True, open_browser=viewer)
            v.animate(main.q[::stride], dt=stride * cfg.controller.dt)
            if viewer and v.url:
                print(f"meshcat viewer: {v.url}")
            p = v.export_html(out / "animation.html")
            metrics["animation_html"] = str(p) if p else None
            if not viewer:
                v.close()
        except Exception as exc:  # the viewer is optional: never lose the run for it
            log.warning("animation not written: %s", exc)
            metrics["animation_html"] = None
            metrics["animation_error"] = str(exc)
    atomic_write_text(out / "metrics.json", json.dumps(_jsonable(metrics), indent=2) + "\n")
    if viewer and sys.stdin.isatty():  # keep the live viewer up until the user is done
        input("viewer running; press Enter to quit")
    return metrics
