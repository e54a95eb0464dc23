"""Files of ``humanlike eeg run``: ``episode.json``, ``probability.png``, ``tradeoff.png``,
``episode.md`` and the meshcat animation (:mod:`~humanlike.eeg.animation`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from humanlike._io import atomic_path, atomic_write_text
from humanlike.eeg.episode import jsonable

__all__ = ["plot_probability", "plot_tradeoff", "write_episode"]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_probability(res: dict, path: Path) -> Path:
    """The decoder's probability of "close" against the cues, the thresholds, the gripper
    state and each action (green correct, red false).
    """
    plt = _plt()
    st = res["records"]["stream"]
    tr = res["trials"]
    th = res["threshold"]
    fig, (ax, ax2) = plt.subplots(
        2, 1, figsize=(11, 4.6), sharex=True, gridspec_kw={"height_ratios": [3, 1]}
    )
    for on, du, lab in zip(tr["onsets"], tr["durations"], tr["labels"], strict=True):
        ax.axvspan(on, on + du, color="tab:red" if lab == 1 else "tab:blue", alpha=0.15, lw=0)
    ax.plot(st.t, st.p1, color="k", lw=1.0, label="p(close) of the newest 2 s window")
    gate = res["records"]["gate"]
    if gate is not None:
        ax.plot(st.t[~gate], st.p1[~gate], ".", color="0.6", ms=2, label="no cue: not used")
    for level in (th, 1 - th):
        ax.axhline(level, color="tab:purple", ls="--", lw=0.8)
    ax.set_ylim(0, 1)
    ax.set_ylabel("p(close)")
    ax.set_title(
        f"run {res['test_run']} (held out): red cue = close (imagined right fist), blue = open "
        f"(left fist); threshold {th:g}",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="upper right")
    on = np.asarray(tr["onsets"])
    lab = np.asarray(tr["labels"])
    done: set[int] = set()
    for a in res["actions"]:
        s = 1 if a["state"] == "closed" else 0
        k = int(np.searchsorted(on, a["t"], side="right")) - 1
        ok = k >= 0 and lab[k] == s and k not in done
        if ok:
            done.add(k)
        ax2.plot(a["t"], s, "o" if ok else "x", color="tab:green" if ok else "tab:red", ms=6)
    if "gripper" in res["records"]:
        sim, g = res["records"]["sim"], res["records"]["gripper"]
        ax2.plot(sim.t, 1 - g.finger / res["records"]["spec"].stroke, color="k", lw=1)
    ax2.set_yticks([0, 1], ["open", "closed"])
    ax2.set_xlabel("time [s]")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path


def plot_tradeoff(res: dict, path: Path) -> Path:
    """Threshold against false actions per minute and latency (both gates), held-out run, at
    the chosen dwell, hysteresis and refractory time.
    """
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.4))
    for gate, rows in res["tradeoff"].items():
        th = [r["threshold"] for r in rows]
        a1.plot(th, [r["false_per_min"] for r in rows], "o-", label=f"false, gate={gate}")
        a1.plot(th, [r["correct_per_min"] for r in rows], "s--", label=f"correct, gate={gate}")
        lat = [np.nan if r["latency_median_s"] is None else r["latency_median_s"] for r in rows]
        a2.plot(th, lat, "o-", label=f"gate={gate}")
    a1.axhline(1.0, color="r", lw=0.8, ls=":")
    a1.axvline(res["threshold"], color="tab:purple", lw=0.8, ls="--")
    a2.axvline(res["threshold"], color="tab:purple", lw=0.8, ls="--")
    a1.set_xlabel("threshold")
    a1.set_ylabel("gripper actions per minute")
    a2.set_xlabel("threshold")
    a2.set_ylabel("median latency [s] (cue to action)")
    a1.legend(fontsize=7)
    a2.legend(fontsize=7)
    r = res["rule"]
    fig.suptitle(
        f"held-out run {res['test_run']}: the threshold trade-off at dwell {r['dwell']:g} s, "
        f"hysteresis {r['hysteresis']:g}, refractory {r['refractory']:g} s (chosen on the "
        "training runs; the curve chooses nothing)",
        fontsize=8,
    )
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path


def _markdown(res: dict) -> str:
    m = res["metrics"]
    cfg = res["config"]
    rule = res["rule"]

    def f(x, fmt=".2f"):
        return "-" if x is None else format(x, fmt)

    inner = next(
        (
            x
            for x in res["selection"]
            if all(x[k] == rule[k] for k in ("threshold", "dwell", "hysteresis", "refractory"))
        ),
        {"false_per_min": None, "correct_per_min": None},
    )

    lines = [
        f"# EEG gripper episode: run {res['test_run']} of S{res['subject']:03d} (held out)",
        "",
        f"Decoder {cfg['decoder']} trained on runs {res['train_runs']}; decision rule: "
        + ", ".join(
            f"{k} {rule[k]:g}" + (" s" if k in ("dwell", "refractory") else "")
            for k in ("threshold", "dwell", "hysteresis", "refractory")
        )
        + f", gate {cfg['gate']}. "
        + (
            f"Chosen on the training runs {res['selection_runs']} only ("
            + ", ".join(res["chosen_on_training_runs"])
            + "; nested: each training run streamed through a decoder fitted on the other): "
            f"the fewest false actions/min among the settings with at least "
            f"{cfg['min_correct_per_min']:g} correct actions/min there"
            + ("" if res["selection_feasible"] else " (none reached it: the most correct)")
            + f"; there {f(inner['false_per_min'])} false and {f(inner['correct_per_min'])} "
            "correct actions/min (mean)."
            if res["chosen_on_training_runs"]
            else "All settings given."
        ),
        "",
        "| metric | value |",
        "|---|---|",
        f"| correct gripper actions / min | {f(m['correct_per_min'])} ({m['correct']}) |",
        f"| false gripper actions / min | {f(m['false_per_min'])} ({m['false']}) |",
        f"| median latency, cue to correct action [s] | {f(m['latency_median_s'])} |",
        f"| trials ending in the cued state | {f(m['cued_state_fraction'])} |",
        f"| compute time of one decision, median [ms] | {f(m['decision_compute_ms_median'])} |",
    ]
    if "close_actions" in m:
        lines += [
            f"| close actions / grasps on the object | {m['close_actions']} / "
            f"{m['grasps_on_object']} |",
            f"| grasp success | {f(m['grasp_success_fraction'])} |",
            f"| close trials holding the object at their end | "
            f"{f(m['close_trials_holding_at_end'])} |",
            f"| hand error after the reach, max [m] | "
            f"{f(m['hand_error_after_reach_max_m'], '.2e')} |",
        ]
    lines += ["", "![probability](probability.png)", "", "![trade-off](tradeoff.png)", ""]
    lines += ["| gate | threshold | false/min | correct/min | latency [s] | cued state |"]
    lines += ["|---|---|---|---|---|---|"]
    for gate, rows in res["tradeoff"].items():
        for r in rows:
            lines.append(
                f"| {gate} | {r['threshold']:.2f} | {r['false_per_min']:.2f} | "
                f"{r['correct_per_min']:.2f} | {f(r['latency_median_s'])} | "
                f"{f(r['cued_state_fraction'])} |"
            )
    lines += ["", f"Wall time {res['wall_seconds']:.0f} s.", ""]
    return "\n".join(lines)


def write_episode(
    res: dict, out: str | Path, html: str | Path | None = None
) -> dict[str, str | None]:
    """Write the episode's files into ``out`` (and the animation to ``html``); returns paths."""
    o = Path(out)
    o.mkdir(parents=True, exist_ok=True)
    paths: dict[str, str | None] = {
        "probability": str(plot_probability(res, o / "probability.png")),
        "tradeoff": str(plot_tradeoff(res, o / "tradeoff.png")),
    }
    if html is not None and "sim" in res["records"]:
        from humanlike.eeg.animation import write_animation

        p = write_animation(res, html)
        paths["html"] = None if p is None else str(p)
    res["files"] = paths
    atomic_write_text(o / "episode.json", json.dumps(jsonable(res), indent=1) + "\n")
    atomic_write_text(o / "episode.md", _markdown(res))
    return paths
