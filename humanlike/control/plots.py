"""PNG plots of a simulation run: hand error, psi vs psi_hat (with its std band and the swivel
task's confidence weight when the source gave a std), torques (matplotlib, Agg).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from humanlike._io import atomic_path
from humanlike.control.simulation import SimulationResult
from humanlike.swivel import angle_diff

__all__ = ["plot_run", "plot_comparison"]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_run(res: SimulationResult, out_dir: str | Path, title: str = "") -> list[Path]:
    """Write ``hand_error.png``, ``swivel.png`` and ``torques.png``; return their paths.

    ``swivel.png``: psi_hat, the arm's psi, the swivel task's target where it differs from
    psi_hat (psi_hat moved into the swivel interval reachable within the joint ranges) and,
    where the psi_hat source gave a standard deviation, the band ``psi_hat +- std`` and the
    swivel weight below it.
    """
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []

    fig, ax = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    ax[0].plot(res.t, res.hand_pos_err * 1e3)
    ax[0].set_ylabel("position error [mm]")
    ax[1].plot(res.t, res.hand_rot_err, color="C1")
    ax[1].set_ylabel("orientation error [rad]")
    ax[1].set_xlabel("t [s]")
    fig.suptitle(f"{title} hand error".strip())
    fig.tight_layout()
    paths.append(out / "hand_error.png")
    with atomic_path(paths[-1]) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)

    std = getattr(res, "psi_std", None)
    has_std = std is not None and bool(np.any(np.isfinite(std)))
    if has_std:
        fig, axs = plt.subplots(
            2, 1, figsize=(8, 5), sharex=True, gridspec_kw={"height_ratios": [3, 1]}
        )
        ax = axs[0]
    else:
        fig, ax = plt.subplots(figsize=(8, 3.5))
    psi_hat = np.unwrap(res.psi_hat)
    ax.plot(res.t, psi_hat, "--", label="psi_hat")
    target = res.psi_target
    if target is not None and np.any(np.abs(angle_diff(target, res.psi_hat)) > 1e-9):
        # on the same 2 pi branch as psi_hat
        ax.plot(
            res.t, psi_hat + angle_diff(target, res.psi_hat), ":", color="C3",
            label="target within the joint ranges",
        )  # fmt: skip
    if has_std:
        ax.fill_between(
            res.t, psi_hat - std, psi_hat + std, alpha=0.25, color="C0", label="psi_hat +- std"
        )
    psi = np.where(np.isfinite(res.psi), res.psi, np.nan)
    # the arm's psi on the same 2 pi branch as psi_hat
    psi_arm = psi_hat + np.unwrap(np.nan_to_num(psi) - res.psi_hat)
    ax.plot(res.t, np.where(np.isfinite(psi), psi_arm, np.nan), label="psi (arm)")
    ax.set_ylabel("swivel angle [rad]")
    ax.legend()
    ax.set_title(f"{title} swivel angle".strip())
    if has_std:
        axs[1].plot(res.t, res.swivel_weight, color="C2")
        axs[1].set_ylim(-0.05, 1.05)
        axs[1].set_ylabel("swivel weight w")
        axs[1].set_xlabel("t [s]")
    else:
        ax.set_xlabel("t [s]")
    fig.tight_layout()
    paths.append(out / "swivel.png")
    with atomic_path(paths[-1]) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    ratio = res.tau / res.effort_limit[None, :]
    for j in range(ratio.shape[1]):
        ax[0].plot(res.t, ratio[:, j], label=f"joint {j + 1}")
        ax[1].plot(res.t, res.tau_F[:, j])
    ax[0].axhline(1.0, color="k", lw=0.5)
    ax[0].axhline(-1.0, color="k", lw=0.5)
    ax[0].set_ylabel("tau / limit [-]")
    ax[0].legend(ncol=4, fontsize=7)
    ax[1].set_ylabel("adaptive tau_F [N m]")
    ax[1].set_xlabel("t [s]")
    fig.suptitle(f"{title} joint torques".strip())
    fig.tight_layout()
    paths.append(out / "torques.png")
    with atomic_path(paths[-1]) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return paths


def plot_comparison(
    runs: dict[str, SimulationResult], out_path: str | Path, title: str = ""
) -> Path:
    """Hand position error of several runs on one axis (e.g. adaptive on vs off)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for name, res in runs.items():
        ax.plot(res.t, res.hand_pos_err * 1e3, label=name)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("hand position error [mm]")
    ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    p = Path(out_path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(p) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return p
