"""Benchmark the QP backends of humanlike.control inside the strict task hierarchy.

Four problem families, taken from a moving-target loop on the LWR4 (the reference integrates
its own velocities, as the outer layer does):

* ``pose``: hand pose (6 rows) > swivel > posture: the backend solves the level-0 QP (7
  variables, 14 bounds); the 1-D swivel level is closed form.
* ``position``: hand position only (3 rows) > swivel > posture: the swivel level is a 4-variable
  QP with 14 general inequality rows, so the backend solves two QPs per cycle.
* ``far``: the ``pose`` problems with the hand target moved 0.15-0.4 m away (seeded): the
  velocity box binds and the hand level cannot be met, the regime where a solver that does not
  solve the documented problem shows it.
* ``range``: the ``far`` problems with the joint-range level of the controller (the box of
  ``LimitConfig.secondary_margin`` at the same configuration) between the hand and the swivel
  levels.

``daqp`` solves the whole hierarchy in one call of its hierarchical mode; ``daqp/levels`` and
the others go level by level (null-space parametrisation).

Every backend is measured against one independent reference, the lexicographic bounded least
squares on the same weighted task rows: level k minimises ``||A_k v - b_k||`` over the box and
the optima of the levels above (``scipy.optimize.lsq_linear``, BVLS, the higher levels' fitted
values ``A_j v = A_j v_j*`` held as rows weighted by 1e7; tests/test_qp_reference.py checks
that a 30x larger weight leaves every level's objective unchanged to 1e-8, relative), a last
level picking the smallest ``||v||``; the joint-range level is ``||v - u||`` with ``u`` bounded
by the joint-range box. Columns: median / p95 / p99 microseconds of ``TaskHierarchy.solve``
(after a warm-up pass over every problem, which also compiles the kernels), failures over every
timed call (``qp_failed``; for ``daqp`` also the hierarchical solves that fell back to the
level-by-level method; a line per family says how many problems daqp's hierarchical mode solved
a second time with joints pinned, the degenerate joint-range case of
``TaskHierarchy._solve_daqp_hqp``), the largest gap of the level-0 residual, of the
joint-range violation ``dist(v, box)`` and of the level-1 residual to the reference's
(positive: the backend's level is worse than the optimum), and the largest velocity deviation
from the reference [rad/s].
After the table, one line per family gives each backend's median as a ratio to daqp's
(the default, its hierarchical mode). The last line is one JSON object.

Run: ``python benchmarks/qp_solvers.py [--cycles N] [--repeats R]`` (``--repeats 1``, the
command of docs/control.md: 30 s of wall time at load 6 on the shared 2-core machine); ``--quick``
(60 problems per family, one timed pass) checks that it runs, in well under 30 s.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np
import pinocchio as pin
from scipy.optimize import lsq_linear

import humanlike
from humanlike.control.hierarchy import TaskHierarchy
from humanlike.control.kinematics import ArmKinematics
from humanlike.control.limits import LimitConfig, VelocityBox, velocity_box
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

FAMILIES = ("pose", "position", "far", "range")
HELD_WEIGHT = 1e7  # weight of the higher levels' rows in the reference's lower-level problems


def states(arm, n: int, seed: int = 0):
    """Kinematic states, velocity boxes and targets along a moving-target loop."""
    kin = ArmKinematics(arm)
    R0 = pin.utils.rpyToMatrix(0, math.pi / 2, 0)
    p0 = np.array([0.55, 0.0, 0.5])
    q = arm.ik(pin.SE3(R0, p0), 1.25)
    hand = HandPoseTask()
    sw = SwivelTask()
    post = PostureTask(q.copy())
    h = TaskHierarchy([[hand], [sw], [post]], solver="daqp")
    rng = np.random.default_rng(seed)
    out = []
    dt = 1e-3
    soft_box = VelocityBox(arm.lower, arm.upper, arm.velocity_limit, LimitConfig(), dt, True)
    for k in range(n):
        t = k * dt
        p = p0 + 0.05 * np.array([0.0, math.cos(2 * t) - 1.0, math.sin(2 * t)])
        R = R0 @ pin.exp3(np.array([0.2 * math.sin(t), 0.0, 0.0]))
        hand.set_target_trusted(p, R)
        sw.set_target(1.25 + 0.5 * math.sin(1.5 * t))
        st = kin.compute(q.copy())
        lb, ub = velocity_box(q, arm.lower, arm.upper, arm.velocity_limit, LimitConfig(), dt)
        d = rng.normal(size=3)
        far = p + rng.uniform(0.15, 0.4) * d / np.linalg.norm(d)
        out.append((p, far, R, sw.target, st, lb, ub, *soft_box(q)))
        q = q + h.solve(st, lb, ub).v * dt
    return out


def make_tasks(family: str, q_ref):
    hand = HandPoseTask(orientation_cost=0.0 if family == "position" else 0.5)
    if family == "position":
        hand.cost = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    return hand, SwivelTask(), PostureTask(q_ref)


def set_targets(family: str, tasks, problem) -> None:
    p, far, R, psi = problem[:4]
    hand, sw, _ = tasks
    hand.set_target_trusted(far if family in ("far", "range") else p, R)
    sw.target = psi


def level_rows(tasks, st):
    """Weighted rows ``(A_k, b_k)`` of each priority level with an active task."""
    out = []
    for t in tasks:
        if t.is_active(st):
            out.append(t.compute_task_rows(st))
    return out


def reference(rows, lb, ub, soft=None):
    """Lexicographic bounded least squares: ``(v, residual of each task level, joint-range
    violation norm or NaN)``; with ``soft``, the joint-range level after level 0."""
    n = lb.shape[0]
    if soft is None:
        n_var, bounds = n, (lb, ub)
    else:  # variables (v, u): v in the hard box, u in the joint-range box
        n_var = 2 * n
        bounds = (np.concatenate([lb, soft[0]]), np.concatenate([ub, soft[1]]))
    levels = [(np.hstack([A, np.zeros((A.shape[0], n_var - n))]), b) for A, b in rows]
    if soft is not None:
        levels.insert(1, (np.hstack([np.eye(n), -np.eye(n)]), np.zeros(n)))
    last = np.hstack([np.eye(n), np.zeros((n, n_var - n))])
    held_A, held_b = np.zeros((0, n_var)), np.zeros(0)
    y = np.clip(np.zeros(n_var), *bounds)
    for A, b in [*levels, (last, np.zeros(n))]:  # last: the smallest velocity
        M = np.vstack([A, HELD_WEIGHT * held_A])
        r = np.concatenate([b, HELD_WEIGHT * held_b])
        y = lsq_linear(M, r, bounds=bounds, method="bvls", tol=1e-13, lsmr_tol=None).x
        held_A, held_b = np.vstack([held_A, A]), np.concatenate([held_b, A @ y])
    v = y[:n]
    return v, [float(np.linalg.norm(A @ v - b)) for A, b in rows], range_violation(v, soft)


def range_violation(v, soft) -> float:
    """``dist(v, joint-range box)`` [rad/s] (NaN without one)."""
    if soft is None:
        return math.nan
    return float(np.linalg.norm(v - np.clip(v, soft[0], soft[1])))


def soft_of(family: str, problem):
    return (problem[7], problem[8]) if family == "range" else None


def bench(solver: str, problems, family: str, refs, repeats: int):
    native = not solver.endswith("/levels")
    name = solver.removesuffix("/levels")
    tasks = make_tasks(family, problems[0][4].q.copy())
    h = TaskHierarchy([[t] for t in tasks], solver=name, native_hierarchy=native)
    h.compute_residuals = False
    for pr in problems:  # warm-up: kernels compiled, workspaces set up, caches filled
        set_targets(family, tasks, pr)
        h.solve(pr[4], pr[5], pr[6], *(soft_of(family, pr) or (None, None)))
    native_before, pinned_before = h.native_failures, h.pinned_solves
    times, failures = [], 0
    gap0 = gap1 = dev = 0.0
    gap_r = math.nan
    for _ in range(repeats):
        for pr, (v_ref, r_ref, jr_ref) in zip(problems, refs, strict=True):
            set_targets(family, tasks, pr)
            st, lb, ub = pr[4], pr[5], pr[6]
            soft = soft_of(family, pr)
            t0 = time.perf_counter()
            res = h.solve(st, lb, ub, *(soft or (None, None)))
            times.append(time.perf_counter() - t0)
            failures += int(res.qp_failed)
            rows = level_rows(tasks, st)
            r = [float(np.linalg.norm(A @ res.v - b)) for A, b in rows]
            gap0 = max(gap0, r[0] - r_ref[0])
            if len(r) > 1 and len(r_ref) > 1:
                gap1 = max(gap1, r[1] - r_ref[1])
            if soft is not None:
                g = range_violation(res.v, soft) - jr_ref
                gap_r = g if math.isnan(gap_r) else max(gap_r, g)
            dev = max(dev, float(np.max(np.abs(res.v - v_ref))))
    fallbacks = h.native_failures - native_before
    pinned = (h.pinned_solves - pinned_before) // max(repeats, 1)  # per pass over the problems
    return np.array(times) * 1e6, failures, fallbacks, gap0, gap1, gap_r, dev, pinned


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=1000, help="problems per family")
    ap.add_argument("--repeats", type=int, default=3, help="timed passes over the problems")
    ap.add_argument("--quick", action="store_true", help="60 problems, one timed pass")
    args = ap.parse_args()
    cycles, repeats = (60, 1) if args.quick else (args.cycles, args.repeats)
    if cycles < 1 or repeats < 1:
        ap.error(f"--cycles and --repeats: expected positive integers, got {cycles}, {repeats}")
    arm = humanlike.load_robot("kuka_lwr4")
    problems = states(arm, cycles)
    solvers = ["daqp", "daqp/levels"] + [s for s in available_solvers() if s != "daqp"]
    solvers += ["qpsolvers:daqp"]
    rows = []
    summary = {}
    for family in FAMILIES:
        tasks = make_tasks(family, problems[0][4].q.copy())
        refs = []
        for pr in problems:
            set_targets(family, tasks, pr)
            refs.append(reference(level_rows(tasks, pr[4]), pr[5], pr[6], soft_of(family, pr)))
        for s in solvers:
            t, fails, fallbacks, gap0, gap1, gap_r, dev, pinned = bench(
                s, problems, family, refs, repeats
            )
            med, p95 = float(np.median(t)), float(np.percentile(t, 95))
            p99 = float(np.percentile(t, 99))
            rows.append((family, s, med, p95, p99, fails, fallbacks, gap0, gap_r, gap1, dev))
            summary[f"{family}:{s}"] = {
                "median_us": round(med, 2),
                "p95_us": round(p95, 2),
                "p99_us": round(p99, 2),
                "failures": int(fails),
                "native_fallbacks": int(fallbacks),
                "max_level0_gap": gap0,
                "max_joint_range_gap": None if math.isnan(gap_r) else gap_r,
                "max_level1_gap": gap1,
                "max_dev_vs_reference": dev,
                "pinned_resolves": int(pinned),
            }
            if pinned:
                print(
                    f"{family} {s}: {pinned} of {cycles} problems solved again with joints pinned"
                )
    print(
        f"{cycles} problems per family, {repeats} timed pass(es) after a warm-up pass; "
        "microseconds per hierarchy solve; gaps and deviations against the reference"
    )
    head = (
        "| family | solver | licence | median [us] | p95 [us] | p99 [us] | failures "
        "| level-0 gap | joint-range gap | level-1 gap | max dev [rad/s] |"
    )
    print(head)
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for fam, s, med, p95, p99, fails, fallbacks, gap0, gap_r, gap1, dev in rows:
        lic = LICENCES.get(s, "?")
        f = f"{fails}" + (f" (+{fallbacks} fallbacks)" if fallbacks else "")
        jr = "-" if math.isnan(gap_r) else f"{gap_r:.1e}"
        print(
            f"| {fam} | {s} | {lic} | {med:.1f} | {p95:.1f} | {p99:.1f} | {f} | {gap0:.1e} "
            f"| {jr} | {gap1:.1e} | {dev:.1e} |"
        )
    for fam in FAMILIES:
        base = summary[f"{fam}:daqp"]["median_us"]
        ratios = {s: summary[f"{fam}:{s}"]["median_us"] / base for s in solvers if s != "daqp"}
        for s, r in ratios.items():
            summary[f"{fam}:{s}"]["ratio_to_daqp"] = round(r, 2)
        print(f"{fam}: median / daqp's: " + ", ".join(f"{s} {r:.1f}x" for s, r in ratios.items()))
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
