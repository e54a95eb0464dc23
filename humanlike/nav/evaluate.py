"""Evaluation of a trained TaiNet in worlds never used for training, against the operator.

:func:`run_evaluation` (``humanlike nav eval``) measures, for a model file:

1. **Classification** on the unseen worlds' frames (balanced, and every kept frame with the
   natural class mix): accuracy, class-mean accuracy, the confusion matrix (rows: operator's
   class, columns: the network's), the opposite-direction confusions (a left class taken for a
   right one or back), and the expected calibration error of the raw softmax and after the
   fitted temperature.
2. **Angular velocity against the operator on a route with junctions** (the paper's Figure 5):
   the operator drives a route through at least two junctions of an unseen world; on every
   frame it saw, the network's command (both rules) is compared with the operator's
   ``omega``: the mean absolute difference [rad/s] over all frames, and over 500 evenly spaced
   samples as the paper did.
3. **Closed-loop exploration** in each unseen world for ``explore_seconds``, for the operator
   and for the network with each rule (the same start poses): distance driven before the first
   collision [m], collisions per 100 m, and coverage, the fraction of the free floor (cells of
   0.2 m whose centre the robot's footprint fits) that came within 0.5 m of the robot's centre.
   After a collision the robot restarts at the next start pose of a seeded sequence.

It writes ``report.md``, ``results.json``, ``trajectories.png`` (the runs over the map of the
first unseen world), ``angular_velocity.png`` (operator and network over the route),
``confusion.png`` and ``run.html`` (a meshcat animation of the confidence rule's run).
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from humanlike._io import atomic_path, atomic_write_text
from humanlike.exceptions import InvalidInputError
from humanlike.nav.collision import clearance
from humanlike.nav.decision import (
    TaiNetPolicy,
    confidence_command,
    winner_take_all,
)
from humanlike.nav.env import NavEnv
from humanlike.nav.operator import CLASS_NAMES, HumanOperator, route_between
from humanlike.nav.tainet import TaiNet, load_tainet
from humanlike.nav.train import TrainPreset, classification_metrics, predict_logits, unseen_frames
from humanlike.nav.world import World, generate_world

__all__ = [
    "coverage",
    "junction_route",
    "route_comparison",
    "explore",
    "run_evaluation",
    "CONTROLLERS",
    "label_consistency",
    "plot_map",
]


def coverage(
    world: World,
    xy: NDArray[np.float64],
    radius: float,
    height: float,
    cell: float = 0.2,
    reach: float = 0.5,
) -> float:
    """Fraction of the free floor cells (footprint of ``radius`` fits) within ``reach`` [m] of
    any point of the path ``xy`` [m], shape ``(n, 2)``.
    """
    W, H = world.size
    xs, ys = np.arange(cell / 2, W, cell), np.arange(cell / 2, H, cell)
    free = np.array([[clearance(world.obstacles, x, y, height) >= radius for y in ys] for x in xs])
    seen = np.zeros_like(free)
    r = int(math.ceil(reach / cell))
    for px, py in np.asarray(xy).reshape(-1, 2)[::2]:
        i, j = int(px / cell), int(py / cell)
        i0, i1, j0, j1 = (
            max(i - r, 0),
            min(i + r + 1, len(xs)),
            max(j - r, 0),
            min(j + r + 1, len(ys)),
        )
        gx, gy = np.meshgrid(xs[i0:i1], ys[j0:j1], indexing="ij")
        seen[i0:i1, j0:j1] |= (gx - px) ** 2 + (gy - py) ** 2 <= reach**2
    return float((seen & free).sum() / max(free.sum(), 1))


def junction_route(world: World, min_junctions: int = 2) -> list[int]:
    """The longest shortest route between two nodes that passes at least ``min_junctions``
    junctions (nodes of three or more corridors) on its way (ties: lowest node indices).
    """
    deg = np.bincount(world.edges.ravel(), minlength=len(world.nodes))
    best: list[int] = []
    for a in range(len(world.nodes)):
        for b in range(a + 1, len(world.nodes)):
            r = route_between(world, a, b)
            if sum(deg[i] >= 3 for i in r[1:-1]) >= min_junctions and len(r) > len(best):
                best = r
    if not best:
        best = route_between(world, 0, len(world.nodes) - 1)
    return best


def route_comparison(
    net: TaiNet, world: World, route: list[int], seed: int = 0, time_limit: float = 300.0
) -> dict[str, Any]:
    """The operator drives ``route``; the network judges every frame it saw (module docstring).

    Returns:
        ``t`` [s], ``omega_operator``, ``omega_wta``, ``omega_confidence`` [rad/s] (lists), the
        poses, and ``mad_*`` (all frames) and ``mad500_*`` (500 evenly spaced samples) [rad/s].
    """
    env = NavEnv(world, seed=seed)
    op = HumanOperator(world, env.base, route=route, seed=seed)
    obs = env.reset([*world.nodes[route[0]], _heading(world, route)])
    depth, w_op, poses = [], [], []
    while not op.done and obs.t < time_limit and not obs.collided:
        cmd = op(obs)
        depth.append(obs.depth)
        w_op.append(cmd.omega)
        poses.append(obs.pose)
        obs = env.step(cmd.omega)
    z = predict_logits_array(net, np.stack(depth))
    T = float(net.temperature)
    conf = _softmax(z / T)
    w_op_a = np.array(w_op)
    out: dict[str, Any] = {
        "route": route,
        "t": (np.arange(len(w_op)) * env.dt).tolist(),
        "omega_operator": w_op_a.tolist(),
        "poses": np.array(poses).tolist(),
        "completed": bool(op.done),
        "operator_collided": bool(obs.collided),
    }
    for rule, fn in (("wta", winner_take_all), ("confidence", confidence_command)):
        w = fn(conf)
        out[f"omega_{rule}"] = w.tolist()
        out[f"mad_{rule}"] = float(np.mean(np.abs(w - w_op_a)))
        idx = np.linspace(0, len(w) - 1, 500).round().astype(int)
        out[f"mad500_{rule}"] = float(np.mean(np.abs(w[idx] - w_op_a[idx])))
    out["mad_confidence_uncalibrated"] = float(
        np.mean(np.abs(confidence_command(_softmax(z)) - w_op_a))
    )
    out["mad_always_straight"] = float(np.mean(np.abs(w_op_a)))  # the scale of the numbers
    return out


def _heading(world: World, route: list[int]) -> float:
    if len(route) < 2:
        return 0.0
    d = world.nodes[route[1]] - world.nodes[route[0]]
    return float(math.atan2(d[1], d[0]))


def _softmax(z: NDArray) -> NDArray[np.float64]:
    e = np.exp(z - z.max(axis=1, keepdims=True))
    return e / e.sum(axis=1, keepdims=True)


def predict_logits_array(net: TaiNet, depth: NDArray[np.float32], batch: int = 64) -> NDArray:
    """Class scores of depth images [m], shape ``(n, 120, 160)`` -> ``(n, 5)``."""
    import torch

    from humanlike.nav.tainet import prepare

    out = []
    with torch.inference_mode():
        for s in range(0, len(depth), batch):
            out.append(net(prepare(depth[s : s + batch], batch=True)).double().numpy())
    return np.concatenate(out)


def label_consistency(world_seeds: list[int], seconds: float, seed: int = 0) -> dict[str, Any]:
    """How often the operator's logged class equals the class of its own noise-free intent at
    the same moment (no camera; the operator explores each world for ``seconds``).

    The human part (delay, lag, over-steer, hesitation, tremor) and the route choices are not
    in a single image, so this agreement bounds what a single-frame classifier of the intent
    could reach on the operator's labels. Returns the overall agreement, the class-mean
    agreement and the per-class agreements (by logged class).
    """
    from humanlike.nav.operator import OMEGA_FULL, discretise

    labels, intents = [], []
    for ws in world_seeds:
        w = generate_world(int(ws))
        env = NavEnv(w, seed=seed * 100003 + int(ws), render=False)
        op = HumanOperator(w, env.base, seed=seed * 7919 + int(ws))
        obs = env.reset()
        op.reset(obs.pose)
        for _ in range(int(round(seconds / env.dt))):
            cmd = op(obs)
            labels.append(cmd.label)
            intents.append(int(discretise(op.last_intent / OMEGA_FULL)))
            obs = env.step(cmd.omega)
            if obs.collided:
                obs = env.reset()
                op.reset(obs.pose)
    y, k = np.array(labels), np.array(intents)
    per = [float(np.mean(k[y == c] == c)) if np.any(y == c) else float("nan") for c in range(5)]
    return {
        "frames": int(len(y)),
        "agreement": float(np.mean(y == k)),
        "class_mean_agreement": float(np.nanmean(per)),
        "per_class_agreement": per,
    }


CONTROLLERS = ("operator", "wta", "confidence", "confidence_speed")
"""The closed-loop controllers: the operator, the two rules, and the confidence rule with the
confidence-scaled speed."""


def explore(
    world: World, controller: str, net: TaiNet | None, seconds: float, seed: int = 0
) -> dict[str, Any]:
    """A closed-loop exploration run (module docstring) of one of :data:`CONTROLLERS`.

    Returns:
        Distance [m], collisions, distance before the first collision [m] (the whole distance
        when there was none, flagged by ``collision_free``), collisions per 100 m, coverage,
        the poses and omegas, and the mean decision time [ms] for the network.
    """
    from humanlike.nav.base import DiffDriveBase

    if controller not in CONTROLLERS:
        raise InvalidInputError(f"Expected a controller in {CONTROLLERS}, got {controller!r}")
    scaled = controller == "confidence_speed"
    base = DiffDriveBase(constant_speed=None) if scaled else DiffDriveBase()
    env = NavEnv(world, base=base, seed=seed, render=controller != "operator")
    obs = env.reset()
    op = HumanOperator(world, env.base, seed=seed) if controller == "operator" else None
    if op is not None:
        op.reset(obs.pose)
    pol = None
    if op is None:
        if net is None:
            raise InvalidInputError(
                f"Expected a network for the controller {controller!r}, got None"
            )
        pol = TaiNetPolicy(net, rule="confidence" if scaled else controller, scale_speed=scaled)
    poses, omegas, first = [obs.pose], [], None
    distance, decide_s = 0.0, 0.0
    n = int(round(seconds / env.dt))
    for _ in range(n):
        if op is not None:
            obs = env.step(op(obs).omega)
        else:
            t0 = time.perf_counter()
            d = pol.decide(obs.depth)  # type: ignore[union-attr]
            decide_s += time.perf_counter() - t0
            obs = env.step(d.omega, d.v if scaled else None)
        omegas.append(obs.omega)
        poses.append(obs.pose)
        if obs.collided:
            if first is None:
                first = distance + obs.distance
            distance += obs.distance
            obs = env.reset()
            if op is not None:
                op.reset(obs.pose)
            poses.append(np.full(3, np.nan))
            poses.append(obs.pose)
    distance += obs.distance
    P = np.array(poses)
    ok = np.all(np.isfinite(P), axis=1)
    n_col = int(np.count_nonzero(~ok))
    return {
        "controller": controller,
        "seconds": seconds,
        "distance_m": distance,
        "collisions": n_col,
        "collisions_per_100m": 100.0 * n_col / max(distance, 1e-9),
        "distance_before_first_collision_m": distance if first is None else first,
        "collision_free": first is None,
        "coverage": coverage(world, P[ok, :2], env.base.radius, env.base.height),
        "decision_ms_mean": 1e3 * decide_s / n if pol is not None else None,
        "poses": P.tolist(),
        "omega": omegas,
    }


def plot_map(ax: Any, world: World) -> None:
    """Draw the floor plan on a matplotlib axis: walls grey, solids below 0.5 m red, higher
    ones cyan.
    """
    from matplotlib.patches import Circle, Rectangle

    for k, (kind, cx, cy, a, b, yaw, z0, _z1) in enumerate(world.obstacles):
        col = "0.35" if world.tags[k] == "wall" else ("tab:red" if z0 < 0.5 else "tab:cyan")
        if int(kind) == 0:
            c, s = math.cos(yaw), math.sin(yaw)
            corner = (cx - c * a + s * b, cy - s * a - c * b)
            ax.add_patch(Rectangle(corner, 2 * a, 2 * b, angle=math.degrees(yaw), color=col))
        else:
            ax.add_patch(Circle((cx, cy), a, color=col))
    ax.set_xlim(0, world.size[0])
    ax.set_ylim(0, world.size[1])
    ax.set_aspect("equal")


def _save_fig(fig: Any, path: Path) -> None:
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)


def run_evaluation(
    model: str | Path,
    out: str | Path,
    explore_seconds: float = 120.0,
    test_worlds: tuple[int, ...] | None = None,
    html: bool = True,
    log: Any = None,
    threads: int = 1,
) -> dict[str, Any]:
    """Evaluate the model file ``model`` (module docstring); write the report into ``out``.

    Args:
        model: A TaiNet file (``humanlike nav train`` writes ``tainet.safetensors``).
        out: Output folder (created).
        explore_seconds: Length of each closed-loop run [s].
        test_worlds: Unseen world seeds (default: the model's preset's test worlds).
        html: Write the meshcat animation.
        log: Progress callback (a string each stage).
        threads: ``torch.set_num_threads`` for the run (one decision at a time: 1).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import torch

    say = log or (lambda s: None)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(int(threads))
    net, meta = load_tainet(model)
    preset = TrainPreset(
        **{
            **meta["preset"],
            "train_worlds": tuple(meta["preset"]["train_worlds"]),
            "test_worlds": tuple(meta["preset"]["test_worlds"]),
        }
    )
    if test_worlds is not None:
        preset = TrainPreset(**{**preset.__dict__, "test_worlds": tuple(test_worlds)})
    overlap = set(preset.test_worlds) & set(preset.train_worlds)
    t0 = time.perf_counter()
    res: dict[str, Any] = {
        "model": str(model),
        "preset": preset.name,
        "test_worlds": list(preset.test_worlds),
        "train_worlds": list(preset.train_worlds),
        "test_worlds_overlap_training": sorted(overlap),
        "temperature": float(net.temperature),
    }
    T = float(net.temperature)
    balanced, every = unseen_frames(preset)
    for name, fr in (("unseen_balanced", balanced), ("unseen_all", every)):
        z = predict_logits(net, fr)
        m = classification_metrics(z, fr.label, T)
        m["ece_uncalibrated"] = classification_metrics(z, fr.label)["ece"]
        res[name] = m
        say(f"{name}: accuracy {m['accuracy']:.3f}, class mean {m['class_mean_accuracy']:.3f}")
    res["label_consistency"] = label_consistency(
        list(preset.test_worlds), preset.test_seconds, seed=preset.seed + 2
    )
    say(f"label consistency: {res['label_consistency']['class_mean_agreement']:.3f} class mean")
    worlds = {s: generate_world(s) for s in preset.test_worlds}
    w0 = worlds[preset.test_worlds[0]]
    route = junction_route(w0)
    rc = route_comparison(net, w0, route, seed=preset.seed)
    res["route"] = {k: v for k, v in rc.items() if not isinstance(v, list) or k == "route"}
    res["route"]["n_frames"] = len(rc["t"])
    say(f"route {route}: MAD wta {rc['mad_wta']:.4f}, confidence {rc['mad_confidence']:.4f} rad/s")
    runs: dict[str, list[dict]] = {c: [] for c in CONTROLLERS}
    for s, w in worlds.items():
        for c in runs:
            r = explore(w, c, net if c != "operator" else None, explore_seconds, seed=preset.seed)
            r["world"] = s
            runs[c].append(r)
            say(
                f"world {s} {c}: {r['distance_m']:.1f} m, {r['collisions']} collisions, "
                f"coverage {r['coverage']:.3f}"
            )
    res["explore"] = {}
    for c, rs in runs.items():
        dist = sum(r["distance_m"] for r in rs)
        cols = sum(r["collisions"] for r in rs)
        res["explore"][c] = {
            "distance_m": dist,
            "collisions": cols,
            "collisions_per_100m": 100.0 * cols / max(dist, 1e-9),
            "distance_before_first_collision_m": [
                r["distance_before_first_collision_m"] for r in rs
            ],
            "collision_free_runs": sum(r["collision_free"] for r in rs),
            "coverage": [r["coverage"] for r in rs],
            "coverage_mean": float(np.mean([r["coverage"] for r in rs])),
            "decision_ms_mean": (
                None
                if rs[0]["decision_ms_mean"] is None
                else float(np.mean([r["decision_ms_mean"] for r in rs]))
            ),
        }
    res["explore_seconds"] = explore_seconds
    # ---------------------------------------------------------------- plots
    fig, axs = plt.subplots(1, 4, figsize=(20, 5))
    for ax, c in zip(axs, runs, strict=True):
        plot_map(ax, w0)
        P = np.array(runs[c][0]["poses"])
        ax.plot(P[:, 0], P[:, 1], lw=0.8, color="tab:blue")
        e = res["explore"][c]
        ax.set_title(
            f"{c}: {runs[c][0]['distance_m']:.0f} m, {runs[c][0]['collisions']} coll., "
            f"cov. {runs[c][0]['coverage']:.2f}"
        )
        del e
    rp = np.array(rc["poses"])
    axs[0].plot(rp[:, 0], rp[:, 1], lw=1.5, color="tab:green", label="junction route")
    axs[0].legend(loc="lower right", fontsize=7)
    fig.suptitle(f"world {preset.test_worlds[0]} (unseen), {explore_seconds:.0f} s each")
    _save_fig(fig, out / "trajectories.png")
    fig, ax = plt.subplots(figsize=(12, 4))
    ax.plot(rc["t"], rc["omega_operator"], label="operator", color="k", lw=1.2)
    ax.plot(rc["t"], rc["omega_wta"], label=f"TaiNet WTA (MAD {rc['mad_wta']:.3f})", lw=0.8)
    ax.plot(
        rc["t"],
        rc["omega_confidence"],
        label=f"TaiNet <Omega*, c> (MAD {rc['mad_confidence']:.3f})",
        lw=0.8,
    )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("omega [rad/s] (left +)")
    ax.legend(fontsize=8)
    ax.set_title(f"route {route} through junctions, world {preset.test_worlds[0]} (unseen)")
    _save_fig(fig, out / "angular_velocity.png")
    fig, ax = plt.subplots(figsize=(5, 4.5))
    cm = np.array(res["unseen_balanced"]["confusion"])
    ax.imshow(cm, cmap="Greens")
    for i in range(5):
        for j in range(5):
            ax.text(j, i, str(cm[i, j]), ha="center", va="center", fontsize=8)
    ax.set_xticks(range(5), CLASS_NAMES, rotation=45, fontsize=7)
    ax.set_yticks(range(5), CLASS_NAMES, fontsize=7)
    ax.set_xlabel("TaiNet")
    ax.set_ylabel("operator")
    _save_fig(fig, out / "confusion.png")
    if html:
        from humanlike.nav.scene import export_run_html

        P = np.array(runs["confidence"][0]["poses"])
        P = P[np.all(np.isfinite(P), axis=1)]
        res["html"] = str(export_run_html(w0, P, 0.1, out / "run.html"))
    res["seconds"] = time.perf_counter() - t0
    res["load_average_end"] = os.getloadavg()[0]
    atomic_write_text(out / "results.json", json.dumps(res, indent=1))
    atomic_write_text(out / "report.md", _report(res))
    return res


def _fmt_cm(cm: list[list[int]]) -> str:
    head = "| operator \\ TaiNet | " + " | ".join(CLASS_NAMES) + " |\n|---|" + "---|" * 5 + "\n"
    return head + "".join(
        f"| {CLASS_NAMES[i]} | " + " | ".join(str(v) for v in row) + " |\n"
        for i, row in enumerate(cm)
    )


def _report(res: dict[str, Any]) -> str:
    b, a = res["unseen_balanced"], res["unseen_all"]
    r = res["route"]
    lines = [
        "# TaiNet in unseen worlds (humanlike nav eval)",
        "",
        f"Model `{res['model']}` (preset `{res['preset']}`, temperature {res['temperature']:.3f}); "
        f"unseen worlds {res['test_worlds']}, training worlds {res['train_worlds']}.",
        "",
        "## Classification (paper: 80.2 % accuracy, 79.76 % class mean on 354 test images)",
        "",
        "| frames | n | accuracy | class mean | left/right confusions | ECE raw | ECE calibrated |",
        "|---|---|---|---|---|---|---|",
        f"| unseen, balanced | {b['n']} | {b['accuracy']:.3f} | {b['class_mean_accuracy']:.3f} | "
        f"{b['left_right_confusions']} | {b['ece_uncalibrated']:.3f} | {b['ece']:.3f} |",
        f"| unseen, every kept frame | {a['n']} | {a['accuracy']:.3f} | "
        f"{a['class_mean_accuracy']:.3f} | {a['left_right_confusions']} | "
        f"{a['ece_uncalibrated']:.3f} | {a['ece']:.3f} |",
        "",
        f"The operator's own consistency (its logged class against the class of its noise-free "
        f"intent at the same moment, same unseen worlds, "
        f"{res['label_consistency']['frames']} frames): "
        f"{res['label_consistency']['agreement']:.3f} overall, "
        f"{res['label_consistency']['class_mean_agreement']:.3f} class mean.",
        "",
        "Confusion matrix (unseen, balanced):",
        "",
        _fmt_cm(b["confusion"]),
        "## Angular velocity against the operator on a route with junctions "
        "(paper: 0.1114 and 0.1408 rad/s)",
        "",
        f"Route {r['route']} ({r['n_frames']} frames, completed: {r['completed']}).",
        "",
        "| rule | MAD all frames [rad/s] | MAD 500 samples [rad/s] |",
        "|---|---|---|",
        f"| winner-take-all | {r['mad_wta']:.4f} | {r['mad500_wta']:.4f} |",
        f"| <Omega*, c>, calibrated | {r['mad_confidence']:.4f} | {r['mad500_confidence']:.4f} |",
        f"| <Omega*, c>, raw softmax | {r['mad_confidence_uncalibrated']:.4f} | |",
        f"| always straight (scale) | {r['mad_always_straight']:.4f} | |",
        "",
        f"## Closed-loop exploration ({res['explore_seconds']:.0f} s per world)",
        "",
        "| controller | distance [m] | collisions | per 100 m | before 1st collision [m] | "
        "coverage | decision [ms] |",
        "|---|---|---|---|---|---|---|",
    ]
    for c, e in res["explore"].items():
        before = ", ".join(f"{d:.1f}" for d in e["distance_before_first_collision_m"])
        ms = "" if e["decision_ms_mean"] is None else f"{e['decision_ms_mean']:.1f}"
        lines.append(
            f"| {c} | {e['distance_m']:.1f} | {e['collisions']} | {e['collisions_per_100m']:.2f} | "
            f"{before} | {e['coverage_mean']:.3f} | {ms} |"
        )
    lines += [
        "",
        "Plots: `trajectories.png`, `angular_velocity.png`, `confusion.png`; "
        "animation: `run.html`.",
        f"Evaluation took {res['seconds']:.0f} s (load average {res['load_average_end']:.1f}).",
        "",
    ]
    return "\n".join(lines)
