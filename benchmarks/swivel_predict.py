"""Latency of the swivel-angle prediction: the DCNN's compiled single-sample path against torch.

Run: ``python benchmarks/swivel_predict.py [--repeats 7] [--calls 5000] [--batch 10000]
[--model FILE] [--members 5]`` (85 s of wall time at load 5 on the shared 2-core machine, 25 s
of CPU); ``--quick`` (a check that it runs, 23 s of wall time at load 3.5, numbers not worth
quoting) times 3 repeats x 500 calls and a batch of 1000 on a DCNN trained for one epoch.
Prints per-call medians over repeats (each repeat times ``calls`` consecutive calls) and their
ratios, then the batch throughput (NumPy). The single-sample rows are one Numba kernel call each
(the first run of a fresh install compiles them, cached on disk); ``HumanSwivelSource`` is the
1 kHz controller's call (robot pose -> human pose -> psi in the same kernel). The ensemble rows
time the same calls on ensembles of ``--members`` DCNNs and FFNNs (every member in one kernel
call; ``return_std`` adds the calibrated standard deviation). One torch thread.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import torch

from humanlike.control.teleop import HumanSwivelSource
from humanlike.datasets import default_demonstrations
from humanlike.exceptions import HumanlikeError
from humanlike.learning import SwivelModel, fit_swivel, load_swivel
from humanlike.learning.inputs import homogeneous_input


def per_call_us(fn, calls: int, repeats: int) -> float:
    """Median over repeats of the mean time per call [us]."""
    for _ in range(min(calls, 200)):  # warm-up
        fn()
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        out.append((time.perf_counter() - t) / calls * 1e6)
    return float(np.median(out))


def throughput(fn, n: int, repeats: int) -> float:
    """Median samples per second of a batch call on n samples."""
    fn()
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(n / (time.perf_counter() - t))
    return float(np.median(out))


def ensemble_rows(ens, x, p, R, calls: int, repeats: int) -> list[tuple[str, float]]:
    """Per-call medians [us] of the single-sample calls of an ensemble."""
    pred = ens.pose_predictor(return_std=True)
    return [
        ("predict_one(x) (mean)", per_call_us(lambda: ens.predict_one(x), calls, repeats)),
        (
            "predict(x, return_std=True)",
            per_call_us(lambda: ens.predict(x, return_std=True), calls, repeats),
        ),
        (
            "predict_one_std(x) (trusted)",
            per_call_us(lambda: ens.predict_one_std(x), calls, repeats),
        ),
        ("pose_predictor(return_std=True)", per_call_us(lambda: pred(p, R), calls, repeats)),
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=None, help="timed repeats (default 7)")
    ap.add_argument("--calls", type=int, default=None, help="calls per repeat (default 5000)")
    ap.add_argument("--batch", type=int, default=None, help="batch size (default 10000)")
    ap.add_argument("--model", default=None, help="a trained .safetensors (default: fit here)")
    ap.add_argument("--members", type=int, default=5, help="ensemble size of the ensemble rows")
    ap.add_argument(
        "--quick", action="store_true", help="small setting: 3 x 500 calls, batch 1000, 1 epoch"
    )
    args = ap.parse_args()
    small = {"repeats": 3, "calls": 500, "batch": 1000} if args.quick else {}
    full = {"repeats": 7, "calls": 5000, "batch": 10_000}
    for key, value in full.items():
        if getattr(args, key) is None:
            setattr(args, key, small.get(key, value))
    for key in ("repeats", "calls", "batch", "members"):
        if getattr(args, key) < 1:
            ap.error(f"--{key}: expected a positive integer, got {getattr(args, key)}")
    warnings.filterwarnings("ignore", category=UserWarning)
    torch.set_num_threads(1)
    demos = default_demonstrations(0)
    if args.model:
        try:
            model = load_swivel(args.model)
        except HumanlikeError as exc:
            ap.error(f"--model: {' '.join(str(exc).split())}")
    else:
        # latency does not depend on the weights
        model = fit_swivel(demos, "dcnn", max_epochs=1 if args.quick else 2)
    X = np.concatenate([d.features() for d in demos])
    x = np.ascontiguousarray(X[123])
    pos, rot = demos[0].hand_pose_in_shoulder_frame()
    if rot is None:
        raise SystemExit("expected hand orientations in the default data, got none")
    p1, r1 = pos[50].copy(), rot[50].copy()
    xh = torch.as_tensor(
        homogeneous_input(x[None], model.x_mean_, model.x_std_), dtype=torch.float32
    )
    net = model.module.eval()

    def eager_module():
        with torch.no_grad():
            return net(xh)

    def eager_full():  # Eq. 1 from NumPy + forward + back to a float, as a user would write it
        with torch.no_grad():
            t = torch.as_tensor(
                homogeneous_input(x[None], model.x_mean_, model.x_std_), dtype=torch.float32
            )
            return float(net(t)[0, 0])

    assert abs(float(model.predict(x)) - float(model.torch_forward(x)[0])) < 1e-5
    # the controller's source: robot flange pose (scale 1.4, shifted) -> human pose -> psi
    S, w_in_hand, scale = np.array([0.0, 0.0, 0.31]), np.array([0.0, 0.0, -0.078]), 1.4
    src = HumanSwivelSource(model, S, w_in_hand, scale, np.zeros(3), np.eye(3))
    pr = np.ascontiguousarray(S + scale * p1 - r1 @ w_in_hand)
    pred = model.pose_predictor()
    c, r = args.calls, args.repeats
    rows = [
        ("fast predict_one(x) (trusted input)", per_call_us(lambda: model.predict_one(x), c, r)),
        ("fast predict(x) (validated)", per_call_us(lambda: model.predict(x), c, r)),
        (
            "fast predict_pose(p, R) (features + predict)",
            per_call_us(lambda: model.predict_pose(p1, r1), c, r),
        ),
        ("pose_predictor()(p, R) (trusted, one kernel)", per_call_us(lambda: pred(p1, r1), c, r)),
        ("HumanSwivelSource(p, R) (controller's call)", per_call_us(lambda: src(pr, r1), c, r)),
        ("eager torch forward, prepared tensor", per_call_us(eager_module, max(c // 5, 200), r)),
        ("eager torch: Eq. 1 + forward + float", per_call_us(eager_full, max(c // 5, 200), r)),
    ]
    if model.base_ is not None:  # a residual model: its comfort prior's share of each call
        base = model.base_
        rows.append(
            (
                "of which its comfort prior: predict_one(x)",
                per_call_us(lambda: base.predict_one(x), c, r),
            )
        )
    print(f"DCNN ({model.n_params} parameters), single sample, median of {r} repeats x {c} calls")
    for name, us in rows:
        print(f"  {name:<48} {us:9.2f} us")
    fast = rows[1][1]
    print(f"  ratio eager forward / fast predict(x)          {rows[5][1] / fast:9.1f} x")
    print(f"  ratio eager (Eq. 1 + forward) / fast predict(x) {rows[6][1] / fast:8.1f} x")
    print(f"  ratio eager forward / fast predict_one(x)      {rows[5][1] / rows[0][1]:9.1f} x")
    Xb = np.ascontiguousarray(np.resize(X, (args.batch, X.shape[1])))
    xb = torch.as_tensor(homogeneous_input(Xb, model.x_mean_, model.x_std_), dtype=torch.float32)

    def torch_batch():
        with torch.no_grad():
            return net(xb)

    # ensembles: every member in one kernel call (weights do not change the latency)
    part = [d.select(slice(0, 300)) for d in demos]
    unc = {"a": 1.5, "b": 0.15}
    for kind in ("dcnn", "ffnn"):
        members = [fit_swivel(part, kind, max_epochs=1, seed=k) for k in range(args.members)]
        ens = SwivelModel.from_members(members, unc)
        if args.model and model.n_members > 1 and model.kind == kind:
            ens = model
        for name, us in ensemble_rows(ens, x, p1, r1, c, r):
            print(f"  {kind} ensemble of {ens.n_members}: {name:<34} {us:9.2f} us")
    tf = throughput(lambda: model.predict(Xb), args.batch, r)
    tt = throughput(torch_batch, args.batch, r)
    print(
        f"batch of {args.batch}: fast predict(X) {tf / 1e6:.2f} M samples/s, eager torch "
        f"forward {tt / 1e6:.2f} M samples/s (ratio {tf / tt:.1f} x)"
    )


if __name__ == "__main__":
    main()
