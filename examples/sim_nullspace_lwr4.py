"""Hand holds its pose while the elbow follows a swivel-angle sweep in the null space.

Writes metrics.json, hand_error.png, swivel.png and torques.png (and with --html an animation)
to --out. Fast by default; --full runs the full-length scenario, --quick only 1 s of
simulated time (a smoke test). Wall time on the shared 2-core machine at load 4-6: 16 s
by default, 6.8 s with --quick.

    python examples/sim_nullspace_lwr4.py [--full | --quick] [--html]
        [--out out/sim_nullspace_lwr4]
"""

import argparse
import json

from humanlike._io import output_dir
from humanlike.control.runner import run_and_save
from humanlike.control.scenarios import ScenarioConfig
from humanlike.exceptions import HumanlikeError


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    length = ap.add_mutually_exclusive_group()
    length.add_argument("--full", action="store_true", help="full-length run")
    length.add_argument("--quick", action="store_true", help="1 s of simulated time")
    ap.add_argument("--html", action="store_true", help="write a meshcat animation")
    ap.add_argument("--out", default="out/sim_nullspace_lwr4")
    args = ap.parse_args()
    cfg = ScenarioConfig(name="nullspace", full=args.full, duration=1.0 if args.quick else None)
    try:  # --out checked before the work, and removed again while empty if the run refuses
        with output_dir(args.out, "--out", parents=True) as out:
            metrics = run_and_save(cfg, out, html=args.html)
    except HumanlikeError as exc:  # a bad --out, --swivel-model, --force, ...
        ap.error(" ".join(str(exc).split()))
    print(json.dumps(metrics, indent=2))


if __name__ == "__main__":
    main()
