"""Run a control scenario and save what it produced: metrics.json, plots, an animation."""

from __future__ import annotations

import json
import logging
import math
import sys
from pathlib import Path

from humanlike.control.plots import plot_comparison, plot_run
from humanlike.control.scenarios import ScenarioConfig, run_scenario
from humanlike.kinematics.lwr4 import load_kuka_lwr4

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


def run_and_save(
    cfg: ScenarioConfig, out: str | Path, viewer: bool = False, html: bool = False
) -> dict:
    """Run a scenario (:class:`~humanlike.control.scenarios.ScenarioConfig`) and save its outputs.

    Writes ``metrics.json``, ``hand_error.png``, ``swivel.png``, ``torques.png``, a comparison
    plot for the scenarios that run twice, and with ``viewer``/``html`` a meshcat animation
    (``animation.html``).

    Returns:
        The metrics.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    arm = load_kuka_lwr4()
    result = run_scenario(arm, cfg)
    metrics = dict(result.metrics)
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
    (out / "metrics.json").write_text(json.dumps(_jsonable(metrics), indent=2) + "\n")
    if viewer and sys.stdin.isatty():  # keep the live viewer up until the user is done
        input("viewer running; press Enter to quit")
    return metrics
