"""Median and p99 microseconds of one full control cycle, beside pink's ``solve_ik``.

Ours: ``HumanlikeController.step`` (input validation, kinematics, hand and swivel Jacobians, psi
and J_psi, swivel-model prediction, strict-priority QP, reference integration, impedance with
gravity/Coriolis/inertia terms, adaptive fuzzy term, torque saturation).

pink (``pin-pink``, ``bench`` extra, never a runtime dependency): ``FrameTask`` on the flange +
``PostureTask``, ``solve_ik`` with the same QP solver, then ``Configuration.integrate_inplace``
(its kinematics update), on the same URDF and the same moving target.

Both run in the same process, interleaved in blocks, so machine load hits them alike. The last
line is one JSON object (``step_us_median``, ``step_us_p99``, ``pink_us_median``,
``pink_us_p99``, ``ratio`` = pink / ours of the medians, and the outer layer's).

Run: ``python benchmarks/controller_step.py [--robot NAME] [--cycles N] [--swivel-model PATH]
[--stages] [--no-swivel-range]``; ``--robot`` is any name ``humanlike.load_robot`` knows
(default ``kuka_lwr4``). Without a model file, a small DCNN is fitted on the embedded
demonstrations first (about a minute); with ``--no-model`` the swivel source is an analytic
function instead. ``--quick`` (400 cycles, the first 200 of them warm-up, and ``--no-model``
unless a model file is given) checks that it runs, in well under 30 s. ``--stages`` then runs
our controller alone once more with a timer around each stage of ``step`` (a wrapper per stage,
about 0.2 us each, so the stages add up to a little more than the plain cycle) and prints the
median of each. ``--no-swivel-range`` follows psi_hat as given (``swivel_range_margin=None``),
to measure what the swivel range costs.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import replace

import numpy as np
import pinocchio as pin

import humanlike
from humanlike.control import ControllerConfig, HumanlikeController
from humanlike.control.scenarios import nominal_pose, scenario_start
from humanlike.control.solvers import available_solvers
from humanlike.control.teleop import HumanSwivelSource
from humanlike.datasets.features import REFERENCE_ARM_LENGTH

WARM_UP = 200  # cycles of each loop left out of the statistics


def moving_target(k: int, p0, R0):
    t = k * 1e-3
    p = p0 + 0.05 * np.array([0.0, math.cos(2 * t) - 1.0, math.sin(2 * t)])
    R = R0 @ pin.exp3(np.array([0.2 * math.sin(t), 0.0, 0.0]))
    return pin.SE3(R, p)


def make_source(arm, args):
    if args.no_model:
        return (lambda p, R: 1.25 + 0.3 * math.tanh(p[1])), "analytic"
    if args.swivel_model:
        model = humanlike.load_swivel(args.swivel_model)
        name = args.swivel_model
    else:
        model = humanlike.fit_swivel(max_epochs=args.fit_epochs, seed=0)
        name = f"dcnn fitted here ({args.fit_epochs} epochs)"
    # the teleop mapping for any 7-DoF arm: its wrist point fixed in the hand frame
    # (Arm.wrist_in_hand: W on an S-R-S arm, the origin of joint 7 on the Panda), its shoulder
    # point and its arm length |E - S| + |W - E| at home (constant for the Panda's points too)
    st = HumanlikeController(arm, q0=arm.home).reference_state()
    length = float(np.linalg.norm(st.elbow - st.shoulder) + np.linalg.norm(st.wrist - st.elbow))
    scale = length / REFERENCE_ARM_LENGTH
    src = HumanSwivelSource(
        model, st.shoulder.copy(), arm.wrist_in_hand, scale, np.zeros(3), np.eye(3)
    )
    return src, name


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="kuka_lwr4", help="humanlike.load_robot name")
    ap.add_argument(
        "--cycles", type=int, default=3000, help=f"cycles per loop, the first {WARM_UP} warm-up"
    )
    ap.add_argument("--solver", default="daqp", help="QP backend, ours and pink's")
    ap.add_argument("--swivel-model", default=None, help="a model file, or 'human'")
    ap.add_argument("--no-model", action="store_true", help="an analytic psi_hat source")
    ap.add_argument("--fit-epochs", type=int, default=5, help="epochs of the DCNN fitted here")
    ap.add_argument("--stages", action="store_true", help="also time each stage of our step")
    ap.add_argument(
        "--no-swivel-range",
        action="store_true",
        help="follow psi_hat as given (ControllerConfig.swivel_range_margin=None)",
    )
    ap.add_argument("--quick", action="store_true", help="400 cycles, analytic psi_hat source")
    args = ap.parse_args()
    if args.quick:
        args.cycles = 400
        args.no_model = args.no_model or args.swivel_model is None
    if args.cycles <= WARM_UP:
        ap.error(f"--cycles: expected more than the {WARM_UP} warm-up cycles, got {args.cycles}")
    if args.fit_epochs < 1:
        ap.error(f"--fit-epochs: expected a positive number of epochs, got {args.fit_epochs}")
    if args.solver not in available_solvers():
        ap.error(f"--solver: expected one of {available_solvers()}, got {args.solver!r}")
    try:  # a bad --robot is refused first, pink installed or not
        arm = humanlike.load_robot(args.robot)
    except humanlike.HumanlikeError as exc:
        ap.error(" ".join(str(exc).split()))
    try:
        import pink
        from pink.tasks import FrameTask, PostureTask
    except ImportError:
        raise SystemExit(
            "controller_step.py compares with pink, which is not installed: "
            "pip install -e '.[bench]'"
        ) from None

    try:  # a bad --swivel-model is refused here, before any timing
        if args.robot == "kuka_lwr4":  # the pose of the numbers in docs/control.md
            p0, R0 = nominal_pose()
            q0 = arm.ik(pin.SE3(R0, p0), 1.25)
        else:  # any arm: its home configuration (no inverse kinematics needed)
            q0, p0, R0, _ = scenario_start(arm)
        source, source_name = make_source(arm, args)
        cfg = ControllerConfig(solver=args.solver)
        if args.no_swivel_range:
            cfg = replace(cfg, swivel_range_margin=None)
        ctrl = HumanlikeController(arm, cfg, swivel_source=source, q0=q0)
    except humanlike.HumanlikeError as exc:
        ap.error(" ".join(str(exc).split()))
    q, v = q0.copy(), np.zeros(7)

    pmodel = pin.Model(arm.model)  # the same kinematic model (a copy; for the LWR4 its URDF)
    conf = pink.Configuration(pmodel, pmodel.createData(), q0.copy())
    frame = FrameTask(arm.hand_frame, position_cost=1.0, orientation_cost=0.5)
    posture = PostureTask(cost=1e-3)
    posture.set_target(q0)
    tasks = [frame, posture]
    dt = 1e-3

    outer_ctrl = HumanlikeController(arm, cfg, swivel_source=source, q0=q0)
    from humanlike.control.tasks import as_target_pose

    ours, theirs, outer = [], [], []
    block = 100
    k = 0
    while k < args.cycles:
        for _ in range(block):
            T = moving_target(k + _, p0, R0)
            t0 = time.perf_counter()
            out = ctrl.step(q, v, T)
            ours.append(time.perf_counter() - t0)
            q, v = out.q_d, out.v_d
        for _ in range(block):
            T = moving_target(k + _, p0, R0)
            t0 = time.perf_counter()
            p_t, R_t = as_target_pose(T)
            outer_ctrl.outer_step(p_t, R_t)
            outer.append(time.perf_counter() - t0)
        for _ in range(block):
            T = moving_target(k + _, p0, R0)
            t0 = time.perf_counter()
            frame.set_target(T)
            vel = pink.solve_ik(conf, tasks, dt, solver=args.solver)
            conf.integrate_inplace(vel, dt)
            theirs.append(time.perf_counter() - t0)
        k += block
    ours_us = np.array(ours[WARM_UP:]) * 1e6  # drop warm-up
    pink_us = np.array(theirs[WARM_UP:]) * 1e6
    outer_us = np.array(outer[WARM_UP:]) * 1e6
    med, pmed = float(np.median(ours_us)), float(np.median(pink_us))
    omed = float(np.median(outer_us))
    p99, pp99, op99 = (float(np.percentile(x, 99)) for x in (ours_us, pink_us, outer_us))
    print(
        f"{args.robot}, solver {args.solver}, swivel source: {source_name}, "
        f"{len(ours_us)} cycles each"
    )
    print(
        f"humanlike full cycle : median {med:7.1f} us   p95 {np.percentile(ours_us, 95):7.1f} us"
        f"   p99 {p99:7.1f} us"
    )
    print(
        f"pink solve_ik step   : median {pmed:7.1f} us   p95 {np.percentile(pink_us, 95):7.1f} us"
        f"   p99 {pp99:7.1f} us"
    )
    print(
        f"humanlike outer layer: median {omed:7.1f} us   p99 {op99:7.1f} us"
        "   (kinematics + psi_hat + QP only)"
    )
    print(f"ratio pink / ours    : {pmed / med:.2f} (full cycle), {pmed / omed:.2f} (outer layer)")
    pinned = ctrl.hierarchy.pinned_solves
    print(f"daqp solved again with joints pinned in {pinned} of {len(ours)} cycles")
    result = {
        "robot": args.robot,
        "step_us_median": round(med, 2),
        "step_us_p99": round(p99, 2),
        "pink_us_median": round(pmed, 2),
        "pink_us_p99": round(pp99, 2),
        "ratio": round(pmed / med, 3),
        "outer_us_median": round(omed, 2),
        "outer_us_p99": round(op99, 2),
        "outer_ratio": round(pmed / omed, 3),
        "pinned_resolves": pinned,
    }
    if args.stages:
        stage_profile(arm, cfg, source, q0, p0, R0, args.cycles)
    print(json.dumps(result))


def stage_profile(arm, cfg, source, q0, p0, R0, cycles: int) -> None:
    """Median time of each stage of ``HumanlikeController.step`` (timing wrappers)."""
    import humanlike.control.controller as cmod

    ctrl = HumanlikeController(arm, cfg, swivel_source=source, q0=q0)
    times: dict[str, list[int]] = {}

    def timed(name, fn):
        acc = times.setdefault(name, [])

        def wrapper(*a, **k):
            t0 = time.perf_counter_ns()
            r = fn(*a, **k)
            acc.append(time.perf_counter_ns() - t0)
            return r

        return wrapper

    # stages in the order of step(); the swivel model's own call is timed inside psi_hat
    cmod._both_finite = timed("validate q and v", cmod._both_finite)
    cmod.as_target_pose = timed("validate target", cmod.as_target_pose)
    ctrl._update_psi_hat = timed("psi_hat (source + filter)", ctrl._update_psi_hat)
    if getattr(source, "_fast", None) is not None:
        source._fast = timed("  of which the compiled swivel model", source._fast)
    elif hasattr(source, "model"):
        source.model.predict_pose = timed(
            "  of which SwivelModel.predict_pose", source.model.predict_pose
        )
    ctrl.kin.compute = timed("kinematics", ctrl.kin.compute)
    if ctrl._box_pair is not None:  # the loop calls VelocityBoxPair.write
        ctrl._box_pair.write = timed("velocity boxes", ctrl._box_pair.write)  # type: ignore[method-assign]
    ctrl.hierarchy.solve = timed("QP hierarchy (rows + daqp)", ctrl.hierarchy.solve)
    ctrl.impedance.inverse_dynamics = timed(
        "inverse dynamics (rnea)", ctrl.impedance.inverse_dynamics
    )
    cmod._inner_kernel = timed("adaptive + impedance + saturation + reach", cmod._inner_kernel)
    ctrl.inner_step = timed("inner layer (incl. the two above)", ctrl.inner_step)
    full = []
    q, v = q0.copy(), np.zeros(7)
    for k in range(cycles):
        T = moving_target(k, p0, R0)
        t0 = time.perf_counter_ns()
        out = ctrl.step(q, v, T)
        full.append(time.perf_counter_ns() - t0)
        q, v = out.q_d, out.v_d
    print(f"stages of our step (medians over {cycles - WARM_UP} cycles, timing wrappers on):")
    for name, t in times.items():
        print(f"  {name:36s} {np.median(np.array(t[WARM_UP:])) / 1e3:6.1f} us")
    whole = np.median(np.array(full[WARM_UP:])) / 1e3
    print(f"  {'whole step (with the wrappers)':36s} {whole:6.1f} us")


if __name__ == "__main__":
    main()
