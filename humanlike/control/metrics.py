"""Metrics of a simulation run (the keys of ``metrics.json``)."""

from __future__ import annotations

import numpy as np

from humanlike.control.simulation import SimulationResult
from humanlike.swivel import angle_diff

__all__ = ["compute_metrics"]


def _rms(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def compute_metrics(res: SimulationResult, settle: float = 0.0) -> dict:
    """Scalar metrics; RMS values over ``t >= settle`` [s].

    Keys: ``hand_pos_rmse_m``, ``hand_pos_max_m``, ``hand_rot_rmse_rad``, ``swivel_rmse_rad``
    (psi of the true configuration vs psi_hat, over the samples where psi is defined),
    ``max_abs_torque_ratio`` (max |tau| / limit), ``torque_saturation_steps``,
    ``joint_limit_violations``, ``nan_count``, ``qp_failures``,
    ``swivel_degenerate_steps``, ``unreachable_steps``, ``singular_steps``,
    ``swivel_source_failures``, ``adaptive_resets`` (steps in which the adaptive term's output
    was non-finite on a joint and its weights were reset), ``step_us_median``, ``step_us_p95``,
    ``n_steps``, ``duration_s``,
    ``swivel_weight_mean`` (mean confidence weight of the swivel task, 1 without a psi_hat std),
    ``psi_std_median_rad`` (median std of psi_hat, None without one) and
    ``swivel_projected_steps`` (steps whose swivel target was psi_hat moved into the swivel
    interval reachable within the joint ranges, ``StepInfo.psi_target``).
    """
    m = res.t >= settle
    psi_ok = m & np.isfinite(res.psi)
    ratio = np.abs(res.tau) / res.effort_limit[None, :]
    std = res.psi_std[m & np.isfinite(res.psi_std)]
    target = res.psi_target
    projected = (
        0
        if target is None
        else int(np.count_nonzero(np.abs(angle_diff(target[m], res.psi_hat[m])) > 1e-9))
    )
    nan_count = int(
        sum(int(np.count_nonzero(~np.isfinite(a))) for a in (res.q, res.v, res.tau, res.q_d))
    )
    return {
        "hand_pos_rmse_m": _rms(res.hand_pos_err[m]),
        "hand_pos_max_m": float(np.max(res.hand_pos_err[m])) if m.any() else float("nan"),
        "hand_rot_rmse_rad": _rms(res.hand_rot_err[m]),
        "swivel_rmse_rad": _rms(angle_diff(res.psi[psi_ok], res.psi_hat[psi_ok])),
        "max_abs_torque_ratio": float(np.nanmax(ratio)) if ratio.size else float("nan"),
        "torque_saturation_steps": int(np.count_nonzero(res.saturated.any(axis=1))),
        "joint_limit_violations": int(res.limit_hits.sum()),
        "nan_count": nan_count,
        "qp_failures": int(np.count_nonzero(res.qp_failed)),
        "swivel_degenerate_steps": int(np.count_nonzero(res.swivel_degenerate)),
        "unreachable_steps": int(np.count_nonzero(res.unreachable)),
        "singular_steps": int(np.count_nonzero(res.singular)),
        "swivel_source_failures": int(np.count_nonzero(res.source_failed)),
        "adaptive_resets": int(np.count_nonzero(res.adaptive_reset)),
        "step_us_median": float(np.median(res.step_us)) if res.step_us.size else float("nan"),
        "step_us_p95": float(np.percentile(res.step_us, 95)) if res.step_us.size else float("nan"),
        "n_steps": int(res.t.size),
        "duration_s": float(res.t[-1] + (res.t[1] - res.t[0])) if res.t.size > 1 else 0.0,
        "swivel_weight_mean": float(np.mean(res.swivel_weight[m])) if m.any() else float("nan"),
        "psi_std_median_rad": float(np.median(std)) if std.size else float("nan"),
        "swivel_projected_steps": projected,
    }
