"""Why does one decision rule collide where another does not? A what-if replay of each collision.

For each rule the closed-loop exploration of ``humanlike nav eval`` is driven again (the same
worlds, seeds, start poses and restarts). At each collision the environment as it was
``--back`` seconds before is copied (:meth:`humanlike.nav.NavEnv.copy`) and every other rule
takes over from there, on the same network, for ``--back`` + 3 s: if it drives that long
without a collision, it *avoids* the collision. A collision that every rule repeats is the
network's (its confidences say the wrong way); one that another rule avoids is the rule's.

    python examples/nav_collision_counterfactual.py --model PAPER/tainet.safetensors \
        [--worlds 100-114] [--seconds 300] [--back 2] [--out out/nav_counterfactual]
    python examples/nav_collision_counterfactual.py --quick   # an untrained network, 1 world, 30 s
                                            # (70 s of wall time at load 5 on 2 shared cores)

Prints, per rule, its collisions and how many of them each other rule avoids, and writes
``counterfactual.json`` (every collision with its world, step, pose and the replays' outcomes).
"""

from __future__ import annotations

import argparse
import json
from collections import deque
from pathlib import Path

import torch

from humanlike.nav import NavEnv, generate_world
from humanlike.nav.decision import TaiNetPolicy
from humanlike.nav.evaluate import controller_policy
from humanlike.nav.tainet import TaiNet, load_tainet

RULES = ("wta", "confidence", "confidence_raw", "local")  # as humanlike nav eval names them


def replay_avoids(env: NavEnv, pol: TaiNetPolicy, steps: int) -> bool:
    """True when ``pol`` drives ``steps`` steps from a copy of ``env`` without a collision."""
    e = env.copy()
    obs = e.obs
    for _ in range(steps):
        obs = e.step(pol.decide(obs.depth).omega)
        if obs.collided:
            return False
    return True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=None, help="A tainet.safetensors (--quick: untrained).")
    ap.add_argument("--worlds", default="100-114", help="World seeds: 100-114 or 100,103.")
    ap.add_argument("--seconds", type=float, default=300.0, help="Run length per world [s].")
    ap.add_argument("--back", type=float, default=2.0, help="Take over this long before [s].")
    ap.add_argument("--seed", type=int, default=None, help="Env seed (default: the model's).")
    ap.add_argument("--out", default="out/nav_counterfactual")
    ap.add_argument("--quick", action="store_true", help="untrained network, world 100, 30 s")
    args = ap.parse_args()
    if not (args.seconds > 0 and args.back > 0):
        ap.error(f"--seconds, --back: expected positive durations, got {args.seconds}, {args.back}")
    out = Path(args.out)  # made before the runs, so that a bad --out does not cost them
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        ap.error(f"--out: expected a folder that can be made, got {args.out!r} ({exc.strerror})")
    torch.set_num_threads(1)
    if args.quick:
        torch.manual_seed(0)  # the untrained network: the same at every run
        net, seed, worlds, args.seconds = TaiNet(), 0, [100], 30.0
    else:
        if args.model is None:
            ap.error("--model is required (or --quick)")
        if not Path(args.model).is_file():
            ap.error(f"--model: expected a tainet.safetensors file, got {args.model!r} (missing)")
        worlds = []
        for part in args.worlds.split(","):
            a, _, b = part.strip().partition("-")
            if not (a.isdigit() and (b == "" or b.isdigit())) or int(b or a) < int(a):
                ap.error(f"--worlds: expected seeds like 100-114 or 100,103, got {args.worlds!r}")
            worlds.extend(range(int(a), int(b or a) + 1))
        net, meta = load_tainet(args.model)
        seed = int(meta["preset"]["seed"]) if args.seed is None else args.seed
    pols = {r: controller_policy(net, r) for r in RULES}
    events: list[dict] = []
    for w in worlds:
        world = generate_world(w)
        for rule in RULES:
            env = NavEnv(world, seed=seed)
            obs = env.reset()
            back = max(1, int(round(args.back / env.dt)))
            ahead = int(round((args.back + 3.0) / env.dt))
            ring: deque[NavEnv] = deque(maxlen=back)  # the states of the last `back` steps
            for k in range(int(round(args.seconds / env.dt))):
                ring.append(env.copy())
                obs = env.step(pols[rule].decide(obs.depth).omega)
                if obs.collided:
                    start = ring[0]
                    events.append(
                        {
                            "world": w,
                            "rule": rule,
                            "step": k,
                            "pose": [round(float(v), 3) for v in obs.pose],
                            "avoided_by": {
                                r: replay_avoids(start, pols[r], ahead) for r in RULES if r != rule
                            },
                        }
                    )
                    obs = env.reset()
                    ring.clear()
            n = sum(e["world"] == w and e["rule"] == rule for e in events)
            print(f"world {w} {rule}: {n} collisions", flush=True)
    print(f"\nwhat-if from {args.back:g} s before each collision ({len(worlds)} worlds)")
    print(f"{'rule':<16}{'collisions':>11}  " + "".join(f"{r:>16}" for r in RULES) + "  by none")
    summary = {}
    for rule in RULES:
        ev = [e for e in events if e["rule"] == rule]
        row = {r: sum(e["avoided_by"][r] for e in ev) for r in RULES if r != rule}
        none = sum(not any(e["avoided_by"].values()) for e in ev)
        summary[rule] = {"collisions": len(ev), "avoided_by": row, "avoided_by_none": none}
        cells = "".join(f"{row[r] if r in row else '-':>16}" for r in RULES)
        print(f"{rule:<16}{len(ev):>11}  {cells}  {none:>7}")
    res = {
        "model": args.model,
        "worlds": worlds,
        "seconds": args.seconds,
        "back_s": args.back,
        "summary": summary,
        "events": events,
    }
    (out / "counterfactual.json").write_text(json.dumps(res, indent=1))
    print(f"-> {out / 'counterfactual.json'}")
    print(json.dumps({r: float(s["collisions"]) for r, s in summary.items()}))


if __name__ == "__main__":
    main()
