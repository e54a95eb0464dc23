"""Evaluation of a trained TaiNet in worlds never used for training, against the operator.

:func:`run_evaluation` (``humanlike nav eval``) measures, for a model file:

1. **Classification** on the unseen worlds' frames (balanced, and every kept frame with the
   natural class mix): accuracy, class-mean accuracy, the confusion matrix (rows: operator's
   class, columns: the network's), the opposite-direction confusions (a left class taken for a
   right one or back), and the expected calibration error of the raw softmax and after the
   fitted temperature.
2. **Angular velocity against the operator on a route with junctions** (the paper's Figure 5):
   the operator drives a route through at least two junctions of each unseen world; on every
   frame it saw, the network's command (both rules) is compared with the operator's
   ``omega``: the mean absolute difference [rad/s] over all frames, and over 500 evenly spaced
   samples as the paper did. The same for the operator *exploring* as it did for the training
   data (the paper's human explored) from the route's start for ``compare_seconds``, with the
   junctions it passed counted. Both per world and pooled over the worlds' frames (the
   plots show the first world).
3. **Closed-loop exploration** in each unseen world for ``explore_seconds``, for the operator
   and for the network with each rule (the paper's two, Eq. 3 both on the calibrated and on
   the raw softmax, the local confidence rule, and the confidence rule with the
   confidence-scaled speed; the same start poses): distance driven
   before the first collision [m], collisions per 100 m, and coverage, the fraction of the free
   floor (cells of 0.2 m whose centre the robot's footprint fits) that came within 0.5 m of the
   robot's centre. After a collision the robot restarts at the next start pose of a seeded
   sequence. For the network, the fraction of decisions *torn between the sides*
   (:data:`SPLIT`), over all steps and in the second before each collision. Collisions per
   100 m carry a 95 % bootstrap interval over the worlds, and each rule's difference to
   winner-take-all a paired one (:func:`rate_interval`, :func:`rate_difference_interval`):
   with a few worlds, one collision more or less is not a difference between the rules.

It writes ``report.md``, ``results.json``, ``trajectories.png`` (the runs over the map of the
first unseen world), ``angular_velocity.png`` (operator and network over the route),
``angular_velocity_explore.png`` (the same for the exploring operator), ``confusion.png`` and
``run.html`` (a meshcat animation of the confidence rule's run).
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
    local_confidence_command,
    prior_shift,
    winner_take_all,
)
from humanlike.nav.env import NavEnv
from humanlike.nav.operator import CLASS_NAMES, HumanOperator, OperatorConfig, route_between
from humanlike.nav.tainet import TaiNet, load_tainet
from humanlike.nav.train import TrainPreset, classification_metrics, predict_logits, unseen_frames
from humanlike.nav.world import World, generate_world

__all__ = [
    "coverage",
    "junction_route",
    "route_comparison",
    "explore",
    "controller_policy",
    "run_evaluation",
    "training_preset",
    "rate_interval",
    "rate_difference_interval",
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
    net: TaiNet,
    world: World,
    route: list[int],
    seed: int = 0,
    time_limit: float = 300.0,
    explore: str | None = None,
    log_prior_shift: Any = None,
) -> dict[str, Any]:
    """The operator drives ``route``; the network judges every frame it saw (module docstring).

    With ``explore`` (``"view"`` or ``"graph"``) the operator does not follow the route but
    explores in that mode from the route's start, heading along its first corridor, for
    ``time_limit`` seconds (the paper's experiment: the human explored); ``junctions`` counts
    the junction nodes (three or more corridors) its path came within ``reach`` of. With
    ``log_prior_shift`` (:func:`~humanlike.nav.decision.prior_shift`) every rule is also
    applied to the confidences under the driven class mix (keys ending ``_prior``).

    Returns:
        ``t`` [s], ``omega_operator``, ``omega_wta``, ``omega_confidence``, ``omega_local``
        [rad/s] (lists), the poses, and ``mad_*`` (all frames) and ``mad500_*`` (500 evenly
        spaced samples) [rad/s].
    """
    env = NavEnv(world, seed=seed)
    if explore is None:
        op = HumanOperator(world, env.base, route=route, seed=seed)
    else:
        cfg = OperatorConfig(explore=explore)
        op = HumanOperator(world, env.base, config=cfg, seed=seed)
    obs = env.reset([*world.nodes[route[0]], _heading(world, route)])
    op.reset(obs.pose)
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
        "explore": explore,
        "junctions": _junctions_passed(world, np.array(poses)[:, :2], op.config.reach),
    }
    rules = (
        ("wta", winner_take_all),
        ("confidence", confidence_command),
        ("local", local_confidence_command),
    )
    confs = {"": conf}
    if log_prior_shift is not None:
        confs["_prior"] = _softmax(z / T + np.asarray(log_prior_shift))
    for suffix, cf in confs.items():
        for rule, fn in rules:
            w = fn(cf)
            out[f"omega_{rule}{suffix}"] = w.tolist()
            out[f"mad_{rule}{suffix}"] = float(np.mean(np.abs(w - w_op_a)))
            idx = np.linspace(0, len(w) - 1, 500).round().astype(int)
            out[f"mad500_{rule}{suffix}"] = float(np.mean(np.abs(w[idx] - w_op_a[idx])))
    out["mad_confidence_uncalibrated"] = float(
        np.mean(np.abs(confidence_command(_softmax(z)) - w_op_a))
    )
    out["mad_always_straight"] = float(np.mean(np.abs(w_op_a)))  # the scale of the numbers
    return out


def _junctions_passed(world: World, xy: NDArray[np.float64], reach: float) -> int:
    deg = np.bincount(world.edges.ravel(), minlength=len(world.nodes))
    d = np.linalg.norm(world.nodes[:, None, :] - xy[None, :, :], axis=2).min(axis=1)
    return int(np.count_nonzero((deg >= 3) & (d < reach)))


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


def label_consistency(
    world_seeds: list[int], seconds: float, seed: int = 0, explore: str = "view"
) -> dict[str, Any]:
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
        cfg = OperatorConfig(explore=explore)
        op = HumanOperator(w, env.base, config=cfg, seed=seed * 7919 + int(ws))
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


CONTROLLERS = (
    "operator",
    "wta",
    "confidence",
    "confidence_raw",
    "local",
    "confidence_speed",
    "wta_prior",
    "confidence_prior",
)
"""The closed-loop controllers: the operator, the paper's two rules (``confidence``: Eq. 3 on
the calibrated confidences; ``confidence_raw``: Eq. 3 on the network's own softmax, the paper's
rule exactly), the local confidence rule
(:func:`~humanlike.nav.decision.local_confidence_command`), the confidence rule with the
confidence-scaled speed, and the paper's two rules on confidences with the driven pool's class
prior (:func:`~humanlike.nav.decision.prior_shift`; only for a model file with class counts)."""

SPLIT = 0.2
"""A decision is *torn between the sides* when both the right classes and the left classes have
more than this confidence in all (``min(c0 + c1, c3 + c4) > SPLIT``)."""


def controller_policy(
    net: TaiNet | None, controller: str, log_prior_shift: Any = None
) -> TaiNetPolicy:
    """The :class:`~humanlike.nav.decision.TaiNetPolicy` of a network controller of
    :data:`CONTROLLERS` (every one but ``"operator"``).

    Args:
        net: The trained network.
        controller: The controller's name.
        log_prior_shift: The class prior's shift, shape ``(5,)``, for the ``*_prior`` ones.
    """
    if controller not in CONTROLLERS or controller == "operator":
        raise InvalidInputError(
            f"Expected a network controller in {CONTROLLERS[1:]}, got {controller!r}"
        )
    if net is None:
        raise InvalidInputError(f"Expected a network for the controller {controller!r}, got None")
    prior = controller.endswith("_prior")
    if prior and log_prior_shift is None:
        raise InvalidInputError(f"Expected a log_prior_shift for {controller!r}, got None")
    scaled = controller == "confidence_speed"
    raw = controller == "confidence_raw"
    return TaiNetPolicy(
        net,
        rule="confidence" if scaled or raw else controller.removesuffix("_prior"),
        calibrated=not raw,
        scale_speed=scaled,
        log_prior_shift=log_prior_shift if prior else None,
    )


def explore(
    world: World,
    controller: str,
    net: TaiNet | None,
    seconds: float,
    seed: int = 0,
    operator_explore: str = "view",
    log_prior_shift: Any = None,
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
    op = None
    if controller == "operator":
        cfg = OperatorConfig(explore=operator_explore)
        op = HumanOperator(world, env.base, config=cfg, seed=seed)
    if op is not None:
        op.reset(obs.pose)
    pol = None if op is not None else controller_policy(net, controller, log_prior_shift)
    poses, omegas, first = [obs.pose], [], None
    distance, decide_s = 0.0, 0.0
    split: list[bool] = []  # per step: torn between the sides
    before: list[int] = []  # steps within 1 s of a collision
    n = int(round(seconds / env.dt))
    for k in range(n):
        if op is not None:
            obs = env.step(op(obs).omega)
        else:
            t0 = time.perf_counter()
            d = pol.decide(obs.depth)  # type: ignore[union-attr]
            decide_s += time.perf_counter() - t0
            split.append(min(d.confidences[:2].sum(), d.confidences[3:].sum()) > SPLIT)
            obs = env.step(d.omega, d.v if scaled else None)
        omegas.append(obs.omega)
        poses.append(obs.pose)
        if obs.collided:
            before.extend(range(max(0, k - int(round(1.0 / env.dt)) + 1), k + 1))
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
        "abs_omega_mean": float(np.mean(np.abs(omegas))) if omegas else 0.0,
        "abs_omega_before_collisions": (
            float(np.mean([abs(omegas[i]) for i in before])) if before else None
        ),
        "split_fraction": float(np.mean(split)) if split else None,
        "split_fraction_before_collisions": (
            float(np.mean([split[i] for i in before])) if split and before else None
        ),
        "poses": P.tolist(),
        "omega": omegas,
    }


def _pooled_mad(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Frame-weighted means of the ``mad_*`` entries of per-world comparisons."""
    n = np.array([r["n_frames"] for r in rows], dtype=float)
    out: dict[str, Any] = {
        "worlds": [r["world"] for r in rows],
        "n_frames": int(n.sum()),
        "junctions": int(sum(r["junctions"] for r in rows)),
    }
    for k in rows[0]:
        if k.startswith("mad_"):  # mad500_* are per-run samples, not pooled
            out[k] = float(np.dot(n, [r[k] for r in rows]) / n.sum())
    return out


def _check_runs(distances: object, collisions: object) -> tuple[NDArray, NDArray]:
    d = np.asarray(distances, dtype=float)
    c = np.asarray(collisions, dtype=float)
    if d.ndim != 1 or d.shape != c.shape or len(d) == 0:
        raise InvalidInputError(
            "Expected one distance [m] and one collision count per world (equal, non-empty "
            f"lists), got shapes {d.shape} and {c.shape}"
        )
    if not (np.all(np.isfinite(d)) and np.all(d > 0.0) and np.all(c >= 0.0)):
        raise InvalidInputError(
            "Expected distances > 0 [m] and collision counts >= 0, got "
            f"{d.tolist()} and {c.tolist()}"
        )
    return d, c


def rate_interval(
    distances: list[float], collisions: list[int], draws: int = 4000, seed: int = 0
) -> list[float]:
    """95 % bootstrap interval over worlds of the collisions per 100 m (ratio of sums).

    Args:
        distances: Distance driven in each world [m].
        collisions: Collisions in each world.
        draws: Bootstrap resamples of the worlds.
        seed: Seed of the resampling.

    Returns:
        ``[low, high]`` [collisions per 100 m].
    """
    d, c = _check_runs(distances, collisions)
    idx = np.random.default_rng(seed).integers(0, len(d), (draws, len(d)))
    rates = 100.0 * c[idx].sum(1) / d[idx].sum(1)
    return [float(v) for v in np.quantile(rates, [0.025, 0.975])]


def rate_difference_interval(
    dist_a: list[float],
    col_a: list[int],
    dist_b: list[float],
    col_b: list[int],
    draws: int = 4000,
    seed: int = 0,
) -> dict[str, Any]:
    """Collisions per 100 m of controller ``a`` minus ``b`` driven in the same worlds, with a
    95 % paired bootstrap interval over the worlds (both resampled together).

    Returns:
        ``difference`` and ``interval`` ``[low, high]`` [collisions per 100 m], and the number of
        worlds where ``a`` had fewer, as many and more collisions than ``b``.
    """
    da, ca = _check_runs(dist_a, col_a)
    db, cb = _check_runs(dist_b, col_b)
    if len(da) != len(db):
        raise InvalidInputError(
            f"Expected both controllers driven in the same worlds, got {len(da)} and {len(db)} runs"
        )
    idx = np.random.default_rng(seed).integers(0, len(da), (draws, len(da)))
    diff = 100.0 * (ca[idx].sum(1) / da[idx].sum(1) - cb[idx].sum(1) / db[idx].sum(1))
    return {
        "difference": float(100.0 * (ca.sum() / da.sum() - cb.sum() / db.sum())),
        "interval": [float(v) for v in np.quantile(diff, [0.025, 0.975])],
        "worlds_fewer_same_more": [
            int(np.sum(ca < cb)),
            int(np.sum(ca == cb)),
            int(np.sum(ca > cb)),
        ],
    }


def _mean_of(runs: list[dict], key: str) -> float | None:
    vals = [r[key] for r in runs if r.get(key) is not None]
    return float(np.mean(vals)) if vals else None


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


def _plot_omega(plt: Any, comp: dict[str, Any], title: str, path: Path) -> None:
    """The operator's and both rules' angular velocity over one :func:`route_comparison`."""
    fig, ax = plt.subplots(figsize=(12, 4))
    ax.plot(comp["t"], comp["omega_operator"], label="operator", color="k", lw=1.2)
    for key, name in (("wta", "WTA"), ("confidence", "<Omega*, c>")):
        mad = comp[f"mad_{key}"]
        ax.plot(comp["t"], comp[f"omega_{key}"], label=f"TaiNet {name} (MAD {mad:.3f})", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("omega [rad/s] (left +)")
    ax.legend(fontsize=8)
    ax.set_title(title)
    _save_fig(fig, path)


def _save_fig(fig: Any, path: Path) -> None:
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)


def training_preset(model: str | Path, meta: dict[str, Any]) -> TrainPreset:
    """The training protocol stored in a TaiNet file's meta, checked.

    ``humanlike nav train`` stores the preset (and the class counts of the training draw and
    the pool); a network saved by hand with :func:`~humanlike.nav.tainet.save_tainet` may carry
    none, and cannot be evaluated against its training worlds.

    Raises:
        NavModelFileError: The meta holds no preset, one with unknown or missing fields or
            without training or test worlds, or class counts that are not two lists of five
            counts (``train`` and ``pool``).
    """
    from dataclasses import fields

    from humanlike.nav.exceptions import NavModelFileError

    def bad(what: str) -> NavModelFileError:
        return NavModelFileError(
            f"{model}: expected the meta of `humanlike nav train` ({what}); a network saved "
            "without it cannot be evaluated"
        )

    stored = meta.get("preset")
    if not isinstance(stored, dict):
        raise bad("a 'preset' object, got " + ("none" if stored is None else type(stored).__name__))
    known = {f.name for f in fields(TrainPreset)}
    unknown = sorted(set(stored) - known)
    if unknown:
        raise bad(f"the preset fields {sorted(known)}, got unknown {unknown}")
    for key in ("train_worlds", "test_worlds"):
        worlds = stored.get(key)
        if not (
            isinstance(worlds, list)
            and worlds
            and all(isinstance(w, int) and not isinstance(w, bool) and w >= 0 for w in worlds)
        ):
            raise bad(f"preset {key!r} a non-empty list of world seeds, got {worlds!r}")
    counts = meta.get("class_counts")
    if counts is not None:
        ok = isinstance(counts, dict) and all(
            isinstance(counts.get(k), list)
            and len(counts[k]) == len(CLASS_NAMES)
            and all(isinstance(c, (int, float)) and c >= 0 for c in counts[k])
            for k in ("train", "pool")
        )
        if not ok:
            raise bad(f"'class_counts' with 'train' and 'pool' lists of {len(CLASS_NAMES)} counts")
    try:
        return TrainPreset(
            **{
                **stored,
                # models written before the operator explored by view were trained on the graph's
                "explore": stored.get("explore", "graph"),
                "train_worlds": tuple(stored["train_worlds"]),
                "test_worlds": tuple(stored["test_worlds"]),
            }
        )
    except TypeError as exc:  # a required field missing
        raise bad(f"every preset field, got {exc}") from None


def run_evaluation(
    model: str | Path,
    out: str | Path,
    explore_seconds: float = 120.0,
    test_worlds: tuple[int, ...] | None = None,
    html: bool = True,
    log: Any = None,
    threads: int = 1,
    compare_seconds: float = 60.0,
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
        compare_seconds: Length of the exploring operator's run that the network's commands
            are compared with [s].

    Raises:
        NavModelFileError: ``model`` is not a TaiNet file, or one without the training meta
            of ``humanlike nav train`` (:func:`training_preset`); checked before ``out`` is
            created.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import torch

    say = log or (lambda s: None)
    net, meta = load_tainet(model)
    preset = training_preset(model, meta)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(int(threads))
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
    counts = meta.get("class_counts")
    shift = None if counts is None else prior_shift(counts["train"], counts["pool"])
    res["log_prior_shift"] = None if shift is None else shift.tolist()
    balanced, every = unseen_frames(preset)
    for name, fr in (("unseen_balanced", balanced), ("unseen_all", every)):
        z = predict_logits(net, fr)
        m = classification_metrics(z, fr.label, T)
        m["ece_uncalibrated"] = classification_metrics(z, fr.label)["ece"]
        if shift is not None and name == "unseen_all":
            m["with_prior"] = classification_metrics(z / T + shift, fr.label)
        res[name] = m
        say(f"{name}: accuracy {m['accuracy']:.3f}, class mean {m['class_mean_accuracy']:.3f}")
    res["operator_explore"] = preset.explore
    res["label_consistency"] = label_consistency(
        list(preset.test_worlds), preset.test_seconds, seed=preset.seed + 2, explore=preset.explore
    )
    say(f"label consistency: {res['label_consistency']['class_mean_agreement']:.3f} class mean")
    worlds = {s: generate_world(s) for s in preset.test_worlds}
    w0 = worlds[preset.test_worlds[0]]
    route = junction_route(w0)
    rc = route_comparison(net, w0, route, seed=preset.seed, log_prior_shift=shift)
    res["route"] = {k: v for k, v in rc.items() if not isinstance(v, list) or k == "route"}
    res["route"]["n_frames"] = len(rc["t"])
    say(f"route {route}: MAD wta {rc['mad_wta']:.4f}, confidence {rc['mad_confidence']:.4f} rad/s")
    ec = route_comparison(
        net,
        w0,
        route,
        seed=preset.seed,
        time_limit=compare_seconds,
        explore=preset.explore,
        log_prior_shift=shift,
    )
    res["explore_compare"] = {k: v for k, v in ec.items() if not isinstance(v, list)}
    res["explore_compare"]["n_frames"] = len(ec["t"])
    say(
        f"exploring from node {route[0]}: {ec['junctions']} junctions, MAD wta "
        f"{ec['mad_wta']:.4f}, confidence {ec['mad_confidence']:.4f} rad/s"
    )
    # the same two comparisons in every unseen world, pooled over their frames
    per_world: dict[str, list[dict[str, Any]]] = {"route": [], "explore_compare": []}
    for s, w in worlds.items():
        if s == preset.test_worlds[0]:
            pair = (rc, ec)
        else:
            r_s = junction_route(w)
            pair = (
                route_comparison(net, w, r_s, seed=preset.seed, log_prior_shift=shift),
                route_comparison(
                    net,
                    w,
                    r_s,
                    seed=preset.seed,
                    time_limit=compare_seconds,
                    explore=preset.explore,
                    log_prior_shift=shift,
                ),
            )
        for key, comp in zip(per_world, pair, strict=True):
            per_world[key].append(
                {"world": s, "n_frames": len(comp["t"]), "junctions": comp["junctions"]}
                | {k: v for k, v in comp.items() if k.startswith("mad")}
            )
    for key, rows in per_world.items():
        res[f"{key}_worlds"] = rows
        res[f"{key}_pooled"] = _pooled_mad(rows)
        p = res[f"{key}_pooled"]
        say(
            f"{key}, {len(rows)} worlds, {p['n_frames']} frames, {p['junctions']} junctions: "
            f"MAD wta {p['mad_wta']:.4f}, confidence {p['mad_confidence']:.4f} rad/s"
        )
    runs: dict[str, list[dict]] = {
        c: [] for c in CONTROLLERS if shift is not None or not c.endswith("_prior")
    }
    for s, w in worlds.items():
        for c in runs:
            r = explore(
                w,
                c,
                net if c != "operator" else None,
                explore_seconds,
                seed=preset.seed,
                operator_explore=preset.explore,
                log_prior_shift=shift,
            )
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
            "abs_omega_mean": _mean_of(rs, "abs_omega_mean"),
            "abs_omega_before_collisions": _mean_of(rs, "abs_omega_before_collisions"),
            "split_fraction": _mean_of(rs, "split_fraction"),
            "split_fraction_before_collisions": _mean_of(rs, "split_fraction_before_collisions"),
            "per_world": [
                {"world": r["world"], "distance_m": r["distance_m"], "collisions": r["collisions"]}
                for r in rs
            ],
            "collisions_per_100m_interval": rate_interval(
                [r["distance_m"] for r in rs], [r["collisions"] for r in rs]
            ),
        }
    res["explore_minus_wta"] = {
        c: rate_difference_interval(
            [r["distance_m"] for r in runs[c]],
            [r["collisions"] for r in runs[c]],
            [r["distance_m"] for r in runs["wta"]],
            [r["collisions"] for r in runs["wta"]],
        )
        for c in runs
        if c not in ("operator", "wta")
    }
    res["explore_seconds"] = explore_seconds
    # ---------------------------------------------------------------- plots
    ncol = min(4, len(runs))
    nrow = -(-len(runs) // ncol)
    fig, axs_grid = plt.subplots(nrow, ncol, figsize=(5 * ncol, 5 * nrow), squeeze=False)
    axs = axs_grid.ravel()
    for ax in axs[len(runs) :]:
        ax.set_visible(False)
    for ax, c in zip(axs, runs, strict=False):
        plot_map(ax, w0)
        P = np.array(runs[c][0]["poses"])
        ax.plot(P[:, 0], P[:, 1], lw=0.8, color="tab:blue")
        ax.set_title(
            f"{c}: {runs[c][0]['distance_m']:.0f} m, {runs[c][0]['collisions']} coll., "
            f"cov. {runs[c][0]['coverage']:.2f}"
        )
    rp = np.array(rc["poses"])
    axs[0].plot(rp[:, 0], rp[:, 1], lw=1.5, color="tab:green", label="junction route")
    axs[0].legend(loc="lower right", fontsize=7)
    fig.suptitle(f"world {preset.test_worlds[0]} (unseen), {explore_seconds:.0f} s each")
    _save_fig(fig, out / "trajectories.png")
    _plot_omega(
        plt,
        rc,
        f"route {route} through junctions, world {preset.test_worlds[0]} (unseen)",
        out / "angular_velocity.png",
    )
    _plot_omega(
        plt,
        ec,
        f"operator exploring ({preset.explore}) from node {route[0]}, {ec['junctions']} "
        f"junctions, world {preset.test_worlds[0]} (unseen)",
        out / "angular_velocity_explore.png",
    )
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


def _prior_rows(r: dict[str, Any]) -> list[str]:
    if "mad_wta_prior" not in r:
        return []
    return [
        f"| {name}, with the class prior | {r[f'mad_{k}_prior']:.4f} | "
        f"{r[f'mad500_{k}_prior']:.4f} |"
        for k, name in (
            ("wta", "winner-take-all"),
            ("confidence", "<Omega*, c>"),
            ("local", "local confidence"),
        )
    ]


def _pooled_lines(res: dict[str, Any]) -> list[str]:
    if "route_pooled" not in res:
        return []
    lines = [
        f"Both comparisons in every unseen world ({len(res['route_worlds'])}), pooled over "
        "their frames (MAD [rad/s], all frames):",
        "",
        "| operator | worlds | frames | junctions | WTA | <Omega*, c> | local | always straight |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for key, name in (("route", "route follower"), ("explore_compare", "exploring")):
        rows = [*res[f"{key}_worlds"], {"world": "pooled", **res[f"{key}_pooled"]}]
        for r in rows:
            lines.append(
                f"| {name} | {r['world']} | {r['n_frames']} | {r['junctions']} | "
                f"{r['mad_wta']:.4f} | {r['mad_confidence']:.4f} | {r['mad_local']:.4f} | "
                f"{r['mad_always_straight']:.4f} |"
            )
    return [*lines, ""]


def _interval_lines(res: dict[str, Any]) -> list[str]:
    ex = res["explore"]
    if not all("collisions_per_100m_interval" in x for x in ex.values()):
        return []
    lines = [
        "",
        "Collisions per 100 m with a 95 % bootstrap interval over the worlds, and per world "
        "(collisions / distance [m]):",
        "",
        "| controller | per 100 m | 95 % interval | "
        + " | ".join(f"world {r['world']}" for r in next(iter(ex.values()))["per_world"])
        + " |",
        "|---|---|---|" + "---|" * len(next(iter(ex.values()))["per_world"]),
    ]
    for c, x in ex.items():
        lo, hi = x["collisions_per_100m_interval"]
        cells = " | ".join(f"{r['collisions']} / {r['distance_m']:.0f}" for r in x["per_world"])
        lines.append(f"| {c} | {x['collisions_per_100m']:.2f} | {lo:.2f} - {hi:.2f} | {cells} |")
    if diffs := res.get("explore_minus_wta"):
        lines += [
            "",
            "Each controller against WTA in the same worlds: collisions per 100 m minus WTA's, "
            "with a paired 95 % bootstrap interval over the worlds, and the worlds where it had "
            "fewer / as many / more collisions than WTA:",
            "",
            "| controller | minus WTA [per 100 m] | paired 95 % interval | worlds fewer / same / "
            "more |",
            "|---|---|---|---|",
        ]
        for c, d in diffs.items():
            f, same, more = d["worlds_fewer_same_more"]
            lo, hi = d["interval"]
            lines.append(
                f"| {c} | {d['difference']:+.2f} | {lo:+.2f} to {hi:+.2f} | {f} / {same} / {more} |"
            )
    return lines


def _report(res: dict[str, Any]) -> str:
    b, a = res["unseen_balanced"], res["unseen_all"]
    r, e = res["route"], res["explore_compare"]
    lines = [
        "# TaiNet in unseen worlds (humanlike nav eval)",
        "",
        f"Model `{res['model']}` (preset `{res['preset']}`, temperature {res['temperature']:.3f}); "
        f"unseen worlds {res['test_worlds']}, training worlds {res['train_worlds']}; the "
        f"operator explores by `{res['operator_explore']}`.",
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
        *(
            [
                f"| unseen, every kept frame, with the driven pool's class prior | {a['n']} | "
                f"{p['accuracy']:.3f} | {p['class_mean_accuracy']:.3f} | "
                f"{p['left_right_confusions']} | | {p['ece']:.3f} |"
            ]
            if (p := a.get("with_prior"))
            else []
        ),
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
        f"| local confidence | {r['mad_local']:.4f} | {r['mad500_local']:.4f} |",
        *_prior_rows(r),
        f"| always straight (scale) | {r['mad_always_straight']:.4f} | |",
        "",
        f"The operator exploring (`{res['operator_explore']}`, as in the training data) from the "
        f"route's start for {e['n_frames']} frames, past {e['junctions']} junctions "
        f"(collided: {e['operator_collided']}):",
        "",
        "| rule | MAD all frames [rad/s] | MAD 500 samples [rad/s] |",
        "|---|---|---|",
        f"| winner-take-all | {e['mad_wta']:.4f} | {e['mad500_wta']:.4f} |",
        f"| <Omega*, c>, calibrated | {e['mad_confidence']:.4f} | {e['mad500_confidence']:.4f} |",
        f"| <Omega*, c>, raw softmax | {e['mad_confidence_uncalibrated']:.4f} | |",
        f"| local confidence | {e['mad_local']:.4f} | {e['mad500_local']:.4f} |",
        *_prior_rows(e),
        f"| always straight (scale) | {e['mad_always_straight']:.4f} | |",
        "",
        *_pooled_lines(res),
        f"## Closed-loop exploration ({res['explore_seconds']:.0f} s per world)",
        "",
        "| controller | distance [m] | collisions | per 100 m | before 1st collision [m] | "
        "coverage | decision [ms] | torn (all steps) | torn (1 s before a collision) | "
        "mean abs omega [rad/s] (all steps) | (1 s before a collision) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]

    def _f(v: float | None, fmt: str) -> str:
        return "" if v is None else format(v, fmt)

    for c, x in res["explore"].items():
        before = ", ".join(f"{d:.1f}" for d in x["distance_before_first_collision_m"])
        lines.append(
            f"| {c} | {x['distance_m']:.1f} | {x['collisions']} | {x['collisions_per_100m']:.2f} | "
            f"{before} | {x['coverage_mean']:.3f} | {_f(x['decision_ms_mean'], '.1f')} | "
            f"{_f(x.get('split_fraction'), '.3f')} | "
            f"{_f(x.get('split_fraction_before_collisions'), '.3f')} | "
            f"{_f(x.get('abs_omega_mean'), '.3f')} | "
            f"{_f(x.get('abs_omega_before_collisions'), '.3f')} |"
        )
    lines += _interval_lines(res)
    lines += [
        "",
        f"*Torn*: the fraction of the network's decisions with more than {SPLIT} of the "
        "confidence on each side (right classes and left classes), over all steps and over "
        "the 10 steps (1 s) before each collision.",
    ]
    lines += [
        "",
        "Plots: `trajectories.png`, `angular_velocity.png`, `angular_velocity_explore.png`, "
        "`confusion.png`; "
        "animation: `run.html`.",
        f"Evaluation took {res['seconds']:.0f} s (load average {res['load_average_end']:.1f}).",
        "",
    ]
    return "\n".join(lines)
