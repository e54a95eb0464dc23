"""Median microseconds of the single calls a 1 kHz Python control loop is made of.

Why the control loop is written as compiled kernels (docs/control.md, "One control cycle beside
pink"): the libraries' own calls are cheap, the glue between them is not. Measures, on the LWR4
at a mid-range configuration: pinocchio's ``computeJointJacobians``, ``rnea`` and ``log3``;
daqp's hierarchical solve of the controller's own problem (the buffers of one cycle); a NumPy
addition of two 7-vectors; and an empty Numba kernel with 1, 4 and 16 array arguments and with
1 or 2 returned arrays.

Each row is the median over 7 blocks (``--quick``: 3) of the mean time of ``--n`` calls.

Run: ``python benchmarks/call_overheads.py [--n 20000]`` (7 s of wall time at load 4.3 on the
shared 2-core development machine); ``--quick`` (500 calls per block, 3 blocks) checks that it
runs, in a few seconds. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import timeit

import daqp
import numpy as np
import pinocchio as pin
from numba import njit

import humanlike
from humanlike.control import HumanlikeController


@njit
def _args1(a):
    return 0.0


@njit
def _args4(a, b, c, d):
    return 0.0


@njit
def _args16(a, b, c, d, e, f, g, h, i, j, k, l_, m, n, o, p):
    return 0.0


@njit
def _ret1(a):
    return np.empty(7)


@njit
def _ret2(a):
    return np.empty(7), np.empty(7)


def median_us(fn, n: int, repeat: int = 7) -> float:
    """Median over ``repeat`` blocks of the mean time of ``n`` calls [us]."""
    return float(np.median(timeit.repeat(fn, number=n, repeat=repeat)) / n * 1e6)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000, help="calls per block")
    ap.add_argument("--quick", action="store_true", help="500 calls per block, 3 blocks")
    opts = ap.parse_args()
    if opts.n < 1:
        ap.error(f"--n: expected a positive number of calls, got {opts.n}")
    n, repeat = (500, 3) if opts.quick else (opts.n, 7)

    arm = humanlike.load_robot("kuka_lwr4")
    m, d = arm.model, arm.model.createData()
    q = 0.5 * (arm.lower + arm.upper) + 0.1
    R = pin.exp3(np.array([0.3, -0.2, 0.1]))
    # one cycle's daqp problem, as the controller builds it
    ctrl = HumanlikeController(arm, q0=q)
    st = ctrl.kin.compute(ctrl.q_d)
    assert ctrl._box_pair is not None  # the joint-range level is on by default
    lb, ub, slb, sub = ctrl._box_pair(ctrl.q_d, ctrl.v_d)
    h = ctrl.hierarchy
    h.solve(st, lb, ub, slb, sub)
    A, _, bu, bl, sense, bps, *_ = h._daqp_layout(st, arm.nv, True)
    x = np.zeros(7)
    a16 = [x] * 16
    for f, args in (
        (_args1, (x,)),
        (_args4, (x,) * 4),
        (_args16, a16),
        (_ret1, (x,)),
        (_ret2, (x,)),
    ):
        f(*args)  # compile

    rows = {
        "pinocchio computeJointJacobians": lambda: pin.computeJointJacobians(m, d, q),
        "pinocchio rnea": lambda: pin.rnea(m, d, q, x, x),
        "pinocchio log3": lambda: pin.log3(R),
        "daqp hierarchical solve (one cycle)": lambda: daqp.solve(
            None, None, A, bu, bl, sense, break_points=bps
        ),
        "numpy x + x (7 entries)": lambda: x + x,
        "numba kernel, 1 array argument": lambda: _args1(x),
        "numba kernel, 4 array arguments": lambda: _args4(x, x, x, x),
        "numba kernel, 16 array arguments": lambda: _args16(*a16),
        "numba kernel returning 1 array": lambda: _ret1(x),
        "numba kernel returning 2 arrays": lambda: _ret2(x),
    }
    result = {}
    for name, fn in rows.items():
        us = median_us(fn, n, repeat)
        result[name] = round(us, 3)
        print(f"{name:40s} {us:7.2f} us")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
