"""Median microseconds per call of psi + J_psi and of the closed-form IK on the LWR4.

Each of ``--n`` random configurations within the joint limits (psi defined) is timed once per
call: psi and J_psi in one pass, psi alone, J_psi alone, the closed-form IK back to the same
hand pose and psi, and the forward kinematics; each row is the median over the configurations.
Prints one line per measurement, the ratios IK / FK and one pass / two separate calls, and a
JSON summary as the last line.

Run: ``python benchmarks/swivel_ik.py [--n 5000 | --quick]`` (a few seconds; ``--quick``: 200
calls, a check that it runs).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import humanlike


def median_us(fn, args_list, repeat: int = 1) -> float:
    times = []
    for args in args_list:
        t0 = time.perf_counter_ns()
        for _ in range(repeat):
            fn(*args)
        times.append((time.perf_counter_ns() - t0) / repeat / 1e3)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=5000, help="calls per measurement")
    parser.add_argument("--quick", action="store_true", help="200 calls (smoke test)")
    args = parser.parse_args()
    if args.n < 1:
        parser.error(f"--n: expected a positive number of calls, got {args.n}")
    n = 200 if args.quick else args.n
    arm = humanlike.load_robot("kuka_lwr4")
    rng = np.random.default_rng(0)
    qs: list[np.ndarray] = []
    while len(qs) < n:
        q = arm.random_configuration(rng)
        try:
            arm.swivel(q)
            qs.append(q)
        except humanlike.HumanlikeError:
            continue
    poses = [(arm.fk(q), arm.swivel(q), q) for q in qs]
    for q in qs[:200]:  # warm up
        arm.swivel_and_jacobian(q)
    res = {
        "swivel_and_jacobian_us": median_us(arm.swivel_and_jacobian, [(q,) for q in qs]),
        "swivel_us": median_us(arm.swivel, [(q,) for q in qs]),
        "swivel_jacobian_us": median_us(arm.swivel_jacobian, [(q,) for q in qs]),
        "ik_us": median_us(arm.ik, poses),
        "fk_us": median_us(arm.fk, [(q,) for q in qs]),
    }
    for k, v in res.items():
        print(f"{k:<26} median {v:8.2f} us   (n={n})")
    print(
        f"ratio ik / fk = {res['ik_us'] / res['fk_us']:.1f}; "
        f"psi+J (one pass) / (psi + J separately) = "
        f"{res['swivel_and_jacobian_us'] / (res['swivel_us'] + res['swivel_jacobian_us']):.2f}"
    )
    print(json.dumps({k: round(v, 3) for k, v in res.items()}))


if __name__ == "__main__":
    main()
