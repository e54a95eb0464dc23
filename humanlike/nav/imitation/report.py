"""report.md, results.json, curves.png and episodes.html of a run and of the comparison.

Everything here is computed from the results dictionaries of :mod:`~.run`; nothing is typed in.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from humanlike._io import atomic_path, atomic_write_text
from humanlike.nav.imitation.animation import write_animation

__all__ = ["write_run_report", "write_comparison_report", "success_cell"]

_SPEED = " and the forward speed (the speed channel)"


def success_cell(block: dict[str, Any]) -> str:
    """``"62 % (48-74)"``: a success rate with its Wilson 95 % interval."""
    lo, hi = block["success_ci95"]
    return f"{100 * block['success_rate']:.0f} % ({100 * lo:.0f}-{100 * hi:.0f})"


def _fmt(v: Any, nd: int = 1) -> str:
    return "-" if v is None else f"{v:.{nd}f}"


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _run_curves(results: dict[str, Any], path: Path) -> None:
    plt = _plt()
    stats = results["collection"]
    its = [s["iteration"] for s in stats]
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    for name in results["tasks"]:
        ax[0].plot(its, [s["eval"]["tasks"][name]["success_rate"] for s in stats], "o-", label=name)
    ov = [s["eval"]["overall"] for s in stats]
    ax[0].fill_between(
        its,
        [o["success_ci95"][0] for o in ov],
        [o["success_ci95"][1] for o in ov],
        color="k",
        alpha=0.12,
        label="overall 95 % CI",
    )
    ax[0].plot(its, [o["success_rate"] for o in ov], "k-", lw=2, label="overall")
    ax[0].set(
        xlabel="iteration",
        ylabel="test success rate",
        ylim=(-0.02, 1.02),
        title="learning curve (curve episodes)",
    )
    ax[0].legend(fontsize=7)
    cum = 0
    cums = []
    for s in stats:
        cum += s["expert_labels"]
        cums.append(cum)
    ax[1].bar(its, [s["expert_labels"] for s in stats], label="expert labels")
    ax[1].plot(its, [s["takeovers"] for s in stats], "ro-", label="takeovers")
    ax[1].set(xlabel="iteration", title="expert effort per iteration")
    ax[1].legend(fontsize=7)
    for s in stats:
        ep = s["epochs"]
        x = [s["iteration"] + (e["epoch"] + 1) / max(len(ep), 1) for e in ep]
        ax[2].plot(x, [e["train_loss"] for e in ep], "b.-")
        ax[2].plot(x, [e["val_loss"] for e in ep], "r.-")
    ax[2].set(
        xlabel="iteration + epoch",
        ylabel="masked MSE (scaled)",
        yscale="log",
        title="training (blue) / validation (red) loss",
    )
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)


def write_run_report(results: dict[str, Any], scenes: list[dict[str, Any]], out: Path) -> None:
    """Write ``results.json``, ``report.md``, ``curves.png``, ``episodes.html`` of one run."""
    atomic_write_text(out / "results.json", json.dumps(results, indent=1))
    _run_curves(results, out / "curves.png")
    title = f"{results['algo']} / {results['model']} ({results['preset']['name']} preset)"
    write_animation(scenes, out / "episodes.html", title)
    ev, tot, tm = results["evaluation"], results["totals"], results["timing"]
    p = results["preset"]
    lines = [
        f"# Imitation run: {title}",
        "",
        f"Collected with `{results['algo']}` in {p['n_train_worlds']} training worlds "
        f"({p['iterations']} iterations x {p['steps_per_task']} steps per task), model "
        f"`{results['model']}` with the `{p['encoder']}` encoder on {p['width']} x {p['height']} "
        f"depth images{_SPEED if p.get('speed_input') else ''}, {p['epochs']} epochs per "
        "iteration; evaluated on "
        f"{ev['overall']['episodes']} episodes in {p['n_test_worlds']} test worlds never "
        "trained on. Success rates with Wilson 95 % intervals.",
        "",
        "| task | success | collisions | near misses / episode | time to goal [s] (mean) |",
        "|---|---|---|---|---|",
    ]
    for name, b in list(ev["tasks"].items()) + [("all", ev["overall"])]:
        lines.append(
            f"| {name} | {success_cell(b)} | {b['collisions']} / {b['episodes']} | "
            f"{b['near_misses_per_episode']:.2f} | {_fmt(b['time_to_goal_mean'])} |"
        )
    lines += [
        "",
        "## Collection",
        "",
        f"{tot['steps']} visited steps, {tot['labels']} labelled: {tot['expert_labels']} by the "
        f"expert, {tot['own_action_labels']} with the policy's own action (safe imitation's "
        f"flaw); {tot['takeovers']} expert takeovers; {tot['collection_collisions']} collisions "
        f"in {tot['collection_episodes']} collection episodes.",
        "",
        "| iteration | steps | expert labels | own-action labels | takeovers | collisions | "
        "curve success | val loss |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in results["collection"]:
        own = s["labels"] - s["expert_labels"]
        lines.append(
            f"| {s['iteration']} | {s['steps']} | {s['expert_labels']} | {own} | {s['takeovers']} "
            f"| {s['collisions']} | {success_cell(s['eval']['overall'])} | "
            f"{_fmt(s['val_loss'], 4)} |"
        )
    lines += [
        "",
        f"Time: collection and training {tm['collect_and_train_s']} s "
        f"({tm['resumed_iterations']} iterations read back from `state/`), final evaluation "
        f"{tm['final_eval_s']} s (CPU time of the process {tm.get('cpu_s', '-')} s); load "
        f"average {tm['load_average_start']} at the start, "
        f"{tm['load_average_end']} at the end.",
        "",
        "Files: `results.json` (everything above, per episode), `curves.png` (learning curve, "
        "expert effort, losses), `episodes.html` (one test episode per task, animated).",
        "",
    ]
    atomic_write_text(out / "report.md", "\n".join(lines))


def _comparison_curves(comp: dict[str, Any], path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    for key, r in comp["runs"].items():
        if r["model"].startswith("pertask"):
            continue
        cum, xs = 0, []
        for n in r["labels_per_iteration"]:
            cum += n
            xs.append(cum)
        ys = [c["success_rate"] if c else float("nan") for c in r["curve"]]
        style = "-" if r["model"] == "smil" else "--"
        ax[0].plot(xs, ys, "o" + style, label=key)
        ax[1].plot(
            range(len(r["collisions_per_iteration"])),
            r["collisions_per_iteration"],
            "o" + style,
            label=key,
        )
    ax[0].set(
        xlabel="cumulative expert labels",
        ylabel="test success (curve episodes)",
        title="success against expert effort",
        ylim=(-0.02, 1.02),
    )
    ax[1].set(
        xlabel="iteration", ylabel="collisions during collection", title="safety of the collection"
    )
    ax[0].legend(fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)


def write_comparison_report(comp: dict[str, Any], out: Path) -> None:
    """Write ``report.md`` and ``curves.png`` of the comparison (the caller writes the JSON)."""
    _comparison_curves(comp, out / "curves.png")
    runs = comp["runs"]
    tasks = list(comp["expert"]["tasks"])
    p = comp["preset"]
    lines = [
        f"# Imitation comparison ({p['name']} preset)",
        "",
        f"{p['iterations']} iterations x {p['steps_per_task']} steps per task in "
        f"{p['n_train_worlds']} training worlds; `{p['encoder']}` encoder, {p['width']} x "
        f"{p['height']} depth{_SPEED if p.get('speed_input') else ''}; {p['eval_episodes']} "
        "test episodes per task in "
        f"{p['n_test_worlds']} test worlds. Success with Wilson 95 % intervals.",
        "",
        "## Algorithms side by side",
        "",
        "| run | success (all tasks) | test collisions | near misses / ep. | expert labels | "
        "own-action labels | takeovers | collisions while collecting | time [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key, r in runs.items():
        ev, tot, tm = r["evaluation"]["overall"], r["totals"], r["timing"]
        lines.append(
            f"| {key} | {success_cell(ev)} | {ev['collisions']} / {ev['episodes']} | "
            f"{ev['near_misses_per_episode']:.2f} | {tot['expert_labels']} | "
            f"{tot['own_action_labels']} | {tot['takeovers']} | {tot['collection_collisions']} | "
            f"{tm['collect_and_train_s'] + tm['final_eval_s']:.0f} |"
        )
    ex = comp["expert"]["overall"]
    lines += [
        f"| expert (the operator) | {success_cell(ex)} | {ex['collisions']} / {ex['episodes']} | "
        f"{ex['near_misses_per_episode']:.2f} | - | - | - | - | - |",
        "",
        "## Per task",
        "",
        "| run | " + " | ".join(tasks) + " |",
        "|---|" + "---|" * len(tasks),
    ]
    for key, r in list(runs.items()) + [("expert", {"evaluation": comp["expert"]})]:
        cells = [success_cell(r["evaluation"]["tasks"][t]) for t in tasks]
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    bc = {k: r for k, r in runs.items() if r["algo"] == "bc"}
    if len(bc) > 1:
        fps = {r["totals"]["data_fingerprint"] for r in bc.values()}
        lines += [
            "",
            "## Sharing and memory on the same data (BC)",
            "",
            "BC's data do not depend on the policy: the BC runs below trained on "
            + (
                f"the identical data set (same fingerprint `{next(iter(fps))}`)."
                if len(fps) == 1
                else f"data sets with {len(fps)} different fingerprints (not identical!)."
            ),
            "",
            "| model | success (all tasks) | collisions | time to goal [s] |",
            "|---|---|---|---|",
        ]
        for r in bc.values():
            ev = r["evaluation"]["overall"]
            lines.append(
                f"| {r['model']} | {success_cell(ev)} | {ev['collisions']} / "
                f"{ev['episodes']} | {_fmt(ev['time_to_goal_mean'])} |"
            )
    lines += [
        "",
        f"Wall time of the runs made in this call: {comp['wall_s']} s; load average "
        f"{comp['load_average_start']} at the start, {comp['load_average_end']} at the end. "
        "Each run's folder holds its own report, curves and animation.",
        "",
    ]
    atomic_write_text(out / "report.md", "\n".join(lines))
