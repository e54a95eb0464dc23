"""How predictable the operator's labels are from one depth frame, and where a TaiNet errs.

    python examples/nav_labels.py [--explore view graph] [--seconds 200] [--model PATH]
    python examples/nav_labels.py --ablate       # and with each human part switched off
    python examples/nav_labels.py --quick        # 1 world x 30 s: 18 s of wall time at load 6

The operator explores the unseen worlds (seeds 100-102, the runs of the unseen-world test set of
``humanlike nav train``: seed 2) in each ``--explore`` mode of
:class:`humanlike.nav.operator.OperatorConfig`. Every second step is kept, as in the data set.
For each kept frame it records the logged class (the stick, :func:`~.operator.discretise`), the
class of the operator's noise-free intent at that moment, and the class of the **view rule**:
``gain * view_heading`` of :meth:`~.operator.HumanOperator.view_heading`, a function of the free
space in the camera's field of view and range only (computed for both modes). It prints:

* ``label = intent``: what the human part (delay, lag, over-steer, hesitation, tremor) leaves;
* ``intent = view``: how much of the intent the visible free space decides (the rest is the
  route or the visit memory and the look-around beyond the view);
* ``label = view``: both together, an estimate of what a single-frame classifier could reach
  if it learnt the view rule exactly;
* with ``--ablate``, ``label = intent`` again with each human part of the stick (reaction
  delay, lag, over-steer, hesitation, tremor) switched off alone, and with all of them off;
* the same per region of the floor (room, junction, corner, dead end, corridor: the nearest
  graph node within 1.2 m and its degree, rooms first);
* with ``--model`` (a ``tainet.safetensors``), the network's accuracy on these frames overall,
  per region, where the label equals the intent or not, and near the class boundaries of the
  stick (``|axis|`` within 0.1 of 0.25 or 0.75) or away from them.

Last, a JSON line with every number.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
import torch

from humanlike.nav import NavEnv, generate_world
from humanlike.nav.operator import (
    EXPLORE_MODES,
    OMEGA_FULL,
    HumanOperator,
    OperatorConfig,
    discretise,
)
from humanlike.nav.world import World

REGIONS = ("room", "junction", "corner", "dead end", "corridor")


def region(world: World, xy: np.ndarray, deg: np.ndarray) -> str:
    """The region of the floor at ``xy`` [m] (module docstring)."""
    for x0, y0, x1, y1 in world.rooms:
        if min(x0, x1) <= xy[0] <= max(x0, x1) and min(y0, y1) <= xy[1] <= max(y0, y1):
            return "room"
    d = np.linalg.norm(world.nodes - xy[None], axis=1)
    i = int(np.argmin(d))
    if d[i] > 1.2:
        return "corridor"
    if deg[i] >= 3:
        return "junction"
    if deg[i] == 1:
        return "dead end"
    a, b = world.neighbours(i)
    u, v = world.nodes[a] - world.nodes[i], world.nodes[b] - world.nodes[i]
    straight = abs(float(np.dot(u, v)) / (np.linalg.norm(u) * np.linalg.norm(v)) + 1.0) < 1e-6
    return "corridor" if straight else "corner"


HUMAN_PARTS = {
    "no reaction delay": {"delay_range": (0.0, 0.0)},
    "no lag": {"smoothing": 1e-9},
    "no over-steer": {"overshoot": (0.0, 0.0)},
    "no hesitation": {"hesitation_rate": 0.0},
    "no tremor": {"tremor": 0.0},
    "none of them": {
        "delay_range": (0.0, 0.0),
        "smoothing": 1e-9,
        "overshoot": (0.0, 0.0),
        "hesitation_rate": 0.0,
        "tremor": 0.0,
    },
}
"""The human parts of the stick, each switched off alone (``--ablate``), then all."""


def record(
    mode: str, worlds: list[int], seconds: float, render: bool, seed: int = 2, **changes: object
) -> dict:
    """Drive the operator as :func:`humanlike.nav.dataset.collect_frames` does and record."""
    cfg = OperatorConfig(explore=mode, **changes)  # type: ignore[arg-type]
    out: dict[str, list] = {k: [] for k in ("label", "intent", "view", "axis", "region", "depth")}
    for ws in worlds:
        world = generate_world(ws)
        deg = np.bincount(world.edges.ravel(), minlength=len(world.nodes))
        env = NavEnv(world, seed=seed * 100003 + ws, render=render)
        op = HumanOperator(world, env.base, config=cfg, seed=seed * 7919 + ws, dt=env.dt)
        obs = env.reset()
        op.reset(obs.pose)
        for k in range(int(round(seconds / env.dt))):
            cmd = op(obs)
            if k % 2 == 0:
                view = float(np.clip(cfg.gain * op.view_heading(obs.pose), -OMEGA_FULL, OMEGA_FULL))
                out["label"].append(cmd.label)
                out["intent"].append(int(discretise(op.last_intent / OMEGA_FULL)))
                out["view"].append(int(discretise(view / OMEGA_FULL)))
                out["axis"].append(cmd.axis)
                out["region"].append(region(world, obs.pose[:2], deg))
                if render:
                    out["depth"].append(obs.depth)
            obs = env.step(cmd.omega)
            if obs.collided:
                obs = env.reset()
                op.reset(obs.pose)
    return {k: np.array(v) for k, v in out.items()}


def _agree(a: np.ndarray, b: np.ndarray) -> dict:
    per = [float(np.mean(b[a == c] == c)) if np.any(a == c) else float("nan") for c in range(5)]
    return {
        "n": int(len(a)),
        "agreement": float(np.mean(a == b)) if len(a) else float("nan"),
        "class_mean": float(np.nanmean(per)) if np.any(np.isfinite(per)) else float("nan"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--explore", nargs="+", default=["view", "graph"], choices=EXPLORE_MODES)
    ap.add_argument("--worlds", type=int, nargs="+", default=[100, 101, 102], help="world seeds")
    ap.add_argument("--seconds", type=float, default=200.0, help="driving per world [s]")
    ap.add_argument("--model", default=None, help="a tainet.safetensors to analyse")
    ap.add_argument("--quick", action="store_true", help="1 world x 30 s")
    ap.add_argument(
        "--ablate", action="store_true", help="label = intent with each human part switched off"
    )
    args = ap.parse_args()
    if args.quick:
        args.worlds, args.seconds = args.worlds[:1], 30.0
    if not args.seconds > 0:
        ap.error(f"--seconds: expected a positive duration [s], got {args.seconds}")
    if args.model and not os.path.isfile(args.model):
        ap.error(f"--model: expected a tainet.safetensors file, got {args.model!r} (missing)")
    torch.set_num_threads(1)
    net = None
    if args.model:
        from humanlike.nav.tainet import load_tainet

        net = load_tainet(args.model)[0]
    res: dict = {"load_average": os.getloadavg()[0], "worlds": args.worlds}
    for mode in args.explore:
        t0 = time.perf_counter()
        r = record(mode, args.worlds, args.seconds, render=net is not None)
        y, k, v, reg = r["label"], r["intent"], r["view"], r["region"]
        m: dict = {
            "classes": np.bincount(y, minlength=5).tolist(),
            "label=intent": _agree(y, k),
            "intent=view": _agree(k, v),
            "label=view": _agree(y, v),
            "regions": {},
        }
        for g in REGIONS:
            s = reg == g
            m["regions"][g] = {
                "frames": int(s.sum()),
                "label=intent": _agree(y[s], k[s])["agreement"],
                "intent=view": _agree(k[s], v[s])["agreement"],
            }
        print(f"explore={mode}: {len(y)} frames, classes {m['classes']}")
        for key in ("label=intent", "intent=view", "label=view"):
            a = m[key]
            print(f"  {key:13s} {a['agreement']:.3f} (class mean {a['class_mean']:.3f})")
        for g, a in m["regions"].items():
            print(
                f"  {g:9s} {a['frames']:5d} frames: label=intent {a['label=intent']:.3f}, "
                f"intent=view {a['intent=view']:.3f}"
            )
        if net is not None:
            from humanlike.nav.evaluate import predict_logits_array

            pred = predict_logits_array(net, r["depth"]).argmax(1)
            hit = pred == y
            ax = np.abs(r["axis"])
            near = (np.abs(ax - 0.25) < 0.1) | (np.abs(ax - 0.75) < 0.1)
            cut = {
                "all": np.ones_like(hit),
                **{g: reg == g for g in REGIONS},
                "label=intent": y == k,
                "label!=intent": y != k,
                "near a class boundary": near,
                "away from the boundaries": ~near,
            }
            m["model"] = {
                g: {"frames": int(s.sum()), "accuracy": float(hit[s].mean()) if s.any() else None}
                for g, s in cut.items()
            }
            m["model"]["class_mean"] = _agree(y, pred)["class_mean"]
            m["model"]["predicted=view"] = float(np.mean(pred == v))
            print(f"  model: class mean {m['model']['class_mean']:.3f}")
            for g, a in m["model"].items():
                if isinstance(a, dict) and a["accuracy"] is not None:
                    print(f"  model {g:25s} {a['frames']:5d} frames: accuracy {a['accuracy']:.3f}")
            print(f"  model predicts the view rule's class in {m['model']['predicted=view']:.3f}")
        if args.ablate:
            m["ablate"] = {}
            for name, ch in HUMAN_PARTS.items():
                q = record(mode, args.worlds, args.seconds, render=False, **ch)
                a = _agree(q["label"], q["intent"])
                m["ablate"][name] = a
                print(
                    f"  {name:18s} label=intent {a['agreement']:.3f} (class mean "
                    f"{a['class_mean']:.3f}), classes {np.bincount(q['label'], minlength=5)}"
                )
        m["seconds"] = time.perf_counter() - t0
        res[mode] = m
    print(json.dumps(res))


if __name__ == "__main__":
    main()
