"""Benchmark the QP backends of humanlike.control inside the strict task hierarchy.

Two problem families, taken from a moving-target loop on the LWR4 (the reference integrates
its own velocities, as the outer layer does):

* ``pose``: hand pose (6 rows) > swivel > posture: the backend solves the level-0 QP (7
  variables, 14 bounds); the 1-D swivel level is closed form.
* ``position``: hand position only (3 rows) > swivel > posture: the swivel level is a 4-variable
  QP with 14 general inequality rows, so the backend solves two QPs per cycle.

``daqp`` solves the whole hierarchy in one call of its hierarchical mode; ``daqp/levels`` and
the others go level by level (null-space parametrisation). For each backend: median / p95
microseconds of ``TaskHierarchy.solve``, failures, and the largest deviation of its velocities
from the first row's on the same problems [rad/s] (the native path has no Tikhonov term at
level 0, the level-by-level one 1e-6, hence differences up to ~1e-4). The last line is
one JSON object. Run: ``python benchmarks/qp_solvers.py [--cycles N]``.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np
import pinocchio as pin

import humanlike
from humanlike.control.hierarchy import TaskHierarchy
from humanlike.control.kinematics import ArmKinematics
from humanlike.control.limits import LimitConfig, velocity_box
from humanlike.control.solvers import available_solvers
from humanlike.control.tasks import HandPoseTask, PostureTask, SwivelTask

LICENCES = {
    "daqp": "MIT",
    "daqp/levels": "MIT",
    "proxqp": "BSD-2-Clause",
    "osqp": "Apache-2.0",
    "quadprog": "GPL-2.0-or-later (optional, bench extra only)",
    "qpsolvers:daqp": "LGPL-3.0 (qpsolvers) + MIT",
}


def states(arm, n: int, seed: int = 0):
    """Kinematic states and velocity boxes along a moving-target loop."""
    kin = ArmKinematics(arm)
    R0 = pin.utils.rpyToMatrix(0, math.pi / 2, 0)
    p0 = np.array([0.55, 0.0, 0.5])
    q = arm.ik(pin.SE3(R0, p0), 1.25)
    hand = HandPoseTask()
    sw = SwivelTask()
    post = PostureTask(q.copy())
    h = TaskHierarchy([[hand], [sw], [post]], solver="daqp")
    out = []
    dt = 1e-3
    for k in range(n):
        t = k * dt
        p = p0 + 0.05 * np.array([0.0, math.cos(2 * t) - 1.0, math.sin(2 * t)])
        R = R0 @ pin.exp3(np.array([0.2 * math.sin(t), 0.0, 0.0]))
        hand.set_target_trusted(p, R)
        sw.set_target(1.25 + 0.5 * math.sin(1.5 * t))
        st = kin.compute(q.copy())
        lb, ub = velocity_box(q, arm.lower, arm.upper, arm.velocity_limit, LimitConfig(), dt)
        out.append((p, R, sw.target, st, lb, ub))
        q = q + h.solve(st, lb, ub).v * dt
    return out


def bench(solver: str, problems, family: str, reps: int = 1):
    native = not solver.endswith("/levels")
    solver = solver.removesuffix("/levels")
    hand = HandPoseTask(orientation_cost=0.5 if family == "pose" else 0.0)
    if family == "position":
        hand.cost = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    sw = SwivelTask()
    post = PostureTask(problems[0][3].q.copy())
    h = TaskHierarchy([[hand], [sw], [post]], solver=solver, native_hierarchy=native)
    h.compute_residuals = False
    times, vs = [], []
    failures = 0
    for p, R, psi, st, lb, ub in problems:
        hand.set_target_trusted(p, R)
        sw.target = psi
        for _ in range(reps):
            t0 = time.perf_counter()
            res = h.solve(st, lb, ub)
            times.append(time.perf_counter() - t0)
        failures += res.qp_failed
        vs.append(res.v)
    return np.array(times) * 1e6, failures, np.array(vs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=1000, help="problems per family")
    args = ap.parse_args()
    arm = humanlike.load_robot("kuka_lwr4")
    problems = states(arm, args.cycles)
    solvers = ["daqp", "daqp/levels"] + [s for s in available_solvers() if s != "daqp"]
    solvers += ["qpsolvers:daqp"]
    rows = []
    summary = {}
    for family in ("pose", "position"):
        ref = None
        for s in solvers:
            t, fails, v = bench(s, problems, family)
            if ref is None:
                ref = v
            dev = float(np.max(np.abs(v - ref)))
            rows.append((family, s, np.median(t), np.percentile(t, 95), fails, dev))
            summary[f"{family}:{s}"] = {
                "median_us": round(float(np.median(t)), 2),
                "p95_us": round(float(np.percentile(t, 95)), 2),
                "failures": int(fails),
                "max_dev_vs_first": dev,
            }
    print(f"{args.cycles} problems per family; microseconds per hierarchy solve")
    head = "| family | solver | licence | median [us] | p95 [us] | failures | max dev vs first |"
    print(head)
    print("|---|---|---|---|---|---|---|")
    for fam, s, med, p95, fails, dev in rows:
        lic = LICENCES.get(s, "?")
        print(f"| {fam} | {s} | {lic} | {med:.1f} | {p95:.1f} | {fails} | {dev:.1e} |")
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
