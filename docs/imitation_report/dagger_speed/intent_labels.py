"""Do DAgger's labels, mixing the stick and the intent, make it trail BC (docs/imitation.md)?

DAgger labels the steps the expert drives (iteration 0) with the expert's human-like stick and
the steps the policy drives (later iterations) with its noise-free intent
(``NavExpert.label``). This script reruns DAgger-SMIL and BC-SMIL of the reduced preset with the
speed channel where *every* expert-driven step is labelled with the intent too (the stick still
drives), by wrapping :meth:`humanlike.nav.imitation.collection.Rule.decide` for this process
only, and writes ``intent_labels.json`` beside this file (the runs' folders go to ``OUT``):

    python docs/imitation_report/dagger_speed/intent_labels.py OUT
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import torch

import humanlike.nav.imitation.collection as collection
from humanlike.nav.imitation.run import preset, run_imitation

_decide = collection.Rule.decide


def _decide_intent(self, iteration, env, policy_action, expert_action, rng, doubt=None, label=None):
    """The rule's decision, with an expert-driven step's label replaced by the expert's intent."""
    d = _decide(self, iteration, env, policy_action, expert_action, rng, doubt, label)
    if d.driver == collection.EXPERT and d.label is not None and label is not None:
        return collection.Decision(d.execute, label(), True, collection.EXPERT, d.takeover)
    return d


def main():
    """Command line: see the module docstring."""
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    collection.Rule.decide = _decide_intent
    p = preset("reduced", speed_input=True)
    res = {"command": f"python docs/imitation_report/dagger_speed/intent_labels.py {out}"}
    for algo in ("dagger", "bc"):
        t0, load0 = time.time(), os.getloadavg()
        r = run_imitation(algo, "smil", out / f"{algo}-smil", p, 0)
        ov = r["evaluation"]["overall"]
        res[f"{algo}-smil"] = {
            "success": ov["success_rate"],
            "success_ci95": ov["success_ci95"],
            "per_task": {k: v["success_rate"] for k, v in r["evaluation"]["tasks"].items()},
            "collisions": ov["collisions"],
            "curve": [s["eval"]["overall"]["success_rate"] for s in r["collection"]],
            "train_loss": [round(s["train_loss"], 4) for s in r["collection"]],
            "wall_s": round(time.time() - t0, 1),
            "cpu_s": r["timing"]["cpu_s"],
            "load_average": [[round(x, 2) for x in load0], [round(x, 2) for x in os.getloadavg()]],
        }
        print(algo, json.dumps(res[f"{algo}-smil"]), flush=True)
    Path(__file__).with_name("intent_labels.json").write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
