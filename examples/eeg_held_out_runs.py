"""The closed loop with each imagined run held out in turn: false and correct gripper actions.

For each of runs 4, 8 and 12 of a subject, the decoder is trained on the two others and the
decision rule (threshold, dwell, hysteresis, refractory time) is chosen on those two alone (a
decoder fitted on one streams the other and vice versa, :func:`humanlike.eeg.episode.
select_rule`); then the held-out run is streamed once. The arm is not simulated (the actions
do not depend on it). Prints one row per held-out run and writes the rows as JSON with
``--out``::

    python examples/eeg_held_out_runs.py --data ../shared/data/eegmmidb

``--quick`` holds out run 12 only (25 s of wall time at load 4.5 on the shared 2-core machine);
without the data it says so and exits with status 1.
"""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import replace
from pathlib import Path

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "eegmmidb"


def main() -> None:
    """Parse the options, run the three held-out episodes, print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--decoder", default="tangent_space", help="the decoder (humanlike eeg)")
    ap.add_argument(
        "--min-correct", type=float, default=2.0, help="correct actions/min the rule must reach"
    )
    ap.add_argument("--gate", default="cue", choices=("cue", "none"))
    ap.add_argument("--out", type=Path, default=None, help="Write the rows here (JSON).")
    ap.add_argument("--quick", action="store_true", help="Hold out run 12 only.")
    a = ap.parse_args()
    if not a.min_correct >= 0:
        ap.error(f"--min-correct: expected a rate >= 0 [1/min], got {a.min_correct}")
    if not (a.data / "S001").exists():
        raise SystemExit(f"no EEGMMIDB folder at {a.data} (the PhysioNet layout S###/S###R##.edf)")
    from humanlike.eeg.decoders import DECODERS  # imports torch: after the cheap checks

    if a.decoder not in DECODERS:
        ap.error(f"--decoder: expected one of {', '.join(DECODERS)}, got {a.decoder!r}")
    from humanlike.eeg.episode import EpisodeConfig, held_out_runs

    cfg = replace(
        EpisodeConfig(simulate_arm=False, decoder=a.decoder, gate=a.gate),
        min_correct_per_min=a.min_correct,
    )
    load = os.getloadavg()
    rows = held_out_runs(a.data, cfg, runs=(12,) if a.quick else (4, 8, 12))
    print(
        f"decoder {a.decoder}, gate {a.gate}, rule chosen on the training runs: fewest false "
        f"actions/min with >= {a.min_correct:g} correct/min there (load {load[0]:.1f})"
    )
    print(
        "| held out | trained on | threshold | dwell [s] | hysteresis | refractory [s] | "
        "false/min (training runs) | correct/min (training runs) | false/min | correct/min | "
        "latency [s] | cued state |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")

    def f(x):
        return "-" if x is None else f"{x:.2f}"

    for r in rows:
        u = r["rule"]
        print(
            f"| {r['test_run']} | {r['train_runs']} | {u['threshold']:g} | {u['dwell']:g} | "
            f"{u['hysteresis']:g} | {u['refractory']:g} | {f(r['inner_false_per_min'])} | "
            f"{f(r['inner_correct_per_min'])} | {f(r['false_per_min'])} ({r['false']}) | "
            f"{f(r['correct_per_min'])} ({r['correct']}) | {f(r['latency_median_s'])} | "
            f"{f(r['cued_state_fraction'])} |"
        )
    n_false = sum(r["false"] for r in rows)
    n_ok = sum(r["correct"] for r in rows)
    minutes = sum(r["minutes"] for r in rows)
    print(
        f"all held-out runs: {n_false} false in {minutes:.2f} min = {n_false / minutes:.2f}/min, "
        f"{n_ok} correct = {n_ok / minutes:.2f}/min"
    )
    if a.out is not None:
        a.out.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
