"""Why DAgger fell below BC in the reduced comparison (docs/imitation.md): the hidden speed.

Reads the folders that ``humanlike nav imitate --algo all ... --out CMP`` left (each run's
``state/data.npz`` and ``state/policy.safetensors``) and writes ``diagnose.json``:

1. *The data.* The speed of every stored step, replayed from the executed accelerations
   (``v <- clip(v + a dt, 0, v_max)`` from the start speed 0.2 m/s; the base's wheel limits
   can lower it in sharp turns, so this is an upper bound there), split by who drove: its
   spread, the fraction of stalled steps (< 0.05 m/s), and how much of the acceleration
   label's variance the speed explains (the image does not show the speed).
2. *The policies.* Each final policy on the preset's test episodes, as trained ("own") and with
   its acceleration replaced by the expert's speed law at the policy's own steering
   ("oracle-speed"): success, collisions, timeouts and stalled timeouts (mean speed < 0.05 m/s).

    python docs/imitation_report/dagger_speed/diagnose.py CMP --runs bc-smil,dagger-smil
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import torch

from humanlike.nav.collision import arc_free_length
from humanlike.nav.imitation.dataset import EXPERT, load_dataset
from humanlike.nav.imitation.evaluation import evaluate, summarize
from humanlike.nav.imitation.learner import Learner
from humanlike.nav.imitation.run import ImitationPreset, _envs
from humanlike.nav.imitation.tasks import TASKS


def replayed_speed(d, dt=0.2, v0=0.2, v_max=0.5):
    """Speed [m/s] before every step of the data set ``d``, from its executed actions."""
    v = np.zeros(len(d))
    s = v0
    for i in np.lexsort((d.t, d.episode)):
        if d.t[i] == 0:
            s = v0
        v[i] = s
        s = min(max(s + float(d.action[i, 0]) * dt, 0.0), v_max)
    return v


def data_numbers(d):
    """Speed and acceleration-label statistics of ``d`` by driver (module docstring, 1)."""
    v = replayed_speed(d)
    out = {}
    for name, m in (("expert-driven", d.driver == EXPERT), ("policy-driven", d.driver != EXPERT)):
        if not m.any():
            continue
        a = d.label[m, 0].astype(float)
        r = float(np.corrcoef(a, v[m])[0, 1])
        out[name] = {
            "steps": int(m.sum()),
            "speed_mean": round(float(v[m].mean()), 3),
            "speed_std": round(float(v[m].std()), 3),
            "stalled_fraction": round(float(np.mean(v[m] < 0.05)), 3),
            "accel_label_std": round(float(a.std()), 3),
            "corr_accel_label_speed": round(r, 2),
        }
    return out


class OracleSpeed:
    """The policy's steering; the acceleration of the expert's speed law (:mod:`~.expert`)."""

    def __init__(self, learner, env, v_cruise=0.35, gain=2.0, w_full=1.2):
        self.learner, self.env = learner, env
        self.v_cruise, self.gain, self.w_full = v_cruise, gain, w_full

    def reset(self):
        """Start an episode."""
        self.learner.reset()

    def act(self, obs, task):
        """The action ``(a, w)`` at the current state."""
        _, w = self.learner.act(obs, task)
        env, pose = self.env, self.env.pose()
        b, s = env.base, max(env.speed, 0.1)
        free, _ = arc_free_length(
            env.current_world.obstacles, *map(float, pose), s, 0.0, 1.5 / s, 0.05, b.radius,
            b.height,
        )  # fmt: skip
        v_ref = (
            self.v_cruise
            * float(np.clip(free / 1.5, 0.3, 1.0))
            * (1.0 - 0.5 * min(abs(w) / self.w_full, 1.0))
        )
        a = float(np.clip(self.gain * (v_ref - env.speed), -env.a_max, env.a_max))
        return np.array([a, float(w)])


def policy_numbers(learner, test, episodes):
    """The policy with its own and with the oracle acceleration (module docstring, 2)."""
    out = {}
    for name, pol in (("own", learner), ("oracle-speed", OracleSpeed(learner, test))):
        eps = evaluate(pol, test, episodes, seed=0)  # the comparison's test episodes
        s = summarize(eps, TASKS)
        timeouts = [e for e in eps if e.timeout]
        out[name] = {
            "success": s["overall"]["success_rate"],
            "success_ci95": s["overall"]["success_ci95"],
            "per_task": {t: s["tasks"][t]["success_rate"] for t in TASKS},
            "collisions": int(sum(e.collided for e in eps)),
            "timeouts": len(timeouts),
            "stalled_timeouts": sum(1 for e in timeouts if e.distance / e.time < 0.05),
        }
    return out


def main():
    """Command line: see the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cmp", type=Path, help="the --out folder of the comparison")
    ap.add_argument("--runs", default="bc-smil,dagger-smil")
    ap.add_argument("--episodes", type=int, default=None, help="test episodes per task")
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("diagnose.json"))
    args = ap.parse_args()
    torch.set_num_threads(1)
    t0, load0 = time.time(), os.getloadavg()
    argv = [str(args.cmp), "--runs", args.runs]
    argv += ["--episodes", str(args.episodes)] if args.episodes else []
    res = {"command": " ".join(["python docs/imitation_report/dagger_speed/diagnose.py", *argv])}
    res["runs"] = {}
    for run in args.runs.split(","):
        state = args.cmp / run / "state"
        saved = json.loads((args.cmp / run / "results.json").read_text())
        p = ImitationPreset(**saved["preset"])  # the run's own sizes, speed channel and worlds
        _, test = _envs(p)
        n = args.episodes or p.eval_episodes
        res["runs"][run] = {
            "episodes_per_task": n,
            "speed_input": p.speed_input,
            "data": data_numbers(load_dataset(state / "data.npz")),
            "policy": policy_numbers(Learner.load(state / "policy.safetensors"), test, n),
        }
        print(run, json.dumps(res["runs"][run]), flush=True)
    res["wall_s"] = round(time.time() - t0, 1)
    res["load_average_start"] = [round(x, 2) for x in load0]
    res["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    args.out.write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
