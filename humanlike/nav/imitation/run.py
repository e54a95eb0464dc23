"""One imitation run (collect, train, evaluate, report) and the comparison of algorithms and models.

:func:`run_imitation` is ``humanlike nav imitate --algo A --model M --out DIR``: it collects
data with algorithm ``A`` in the training worlds (:class:`~.tasks.TaskEnv`, ``split="train"``),
trains model ``M`` after every iteration, evaluates it on the learning-curve episodes after each
and on ``eval_episodes`` episodes per task at the end, in test worlds never trained on, and writes
``results.json``, ``report.md``, ``curves.png`` and ``episodes.html`` (one animated test episode
per task) to ``DIR``; ``DIR/state`` holds the resumable collection (a rerun resumes it).

:func:`run_comparison` (``--algo all --model all``) runs BC, DAgger, safe imitation and
HG-DAgger with SMIL and SMIL-LSTM, plus the per-task baseline without sharing on the BC data
(BC's data do not depend on the policy, so the BC runs of all models train on the very same
data set: the sharing and memory comparison), evaluates the expert itself on the same test
episodes, and writes the side-by-side report. Finished sub-runs are read back, not rerun. The
runs are independent jobs of :func:`humanlike.parallel.map_jobs` (``--jobs N``, ``--backend
dask``): their results do not depend on where they ran.

**Presets** (:data:`PRESETS`): ``reduced`` (small encoder, 80 x 60 depth images, 3 iterations
of 500 steps per task, 8 epochs per iteration, 50 test episodes per task): the whole comparison
(``--algo all --model all --jobs 2``) measured 57.5 min of wall time and 1837 s of CPU time on
the shared 2-core development machine at load averages of 3-6 (docs/imitation.md); ``full`` is
the paper's scale
(ResNet-18, 160 x 120, 5 iterations of 8000 steps per task, 30 epochs) for bigger machines;
``smoke`` is for tests only.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import MISSING, asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from humanlike._io import atomic_write_text, check_output_dir
from humanlike.exceptions import InvalidInputError
from humanlike.nav.imitation.collection import Budget, RuleOptions, collect
from humanlike.nav.imitation.evaluation import evaluate, results_to_json, summarize
from humanlike.nav.imitation.expert import NavExpert
from humanlike.nav.imitation.learner import Learner, TrainConfig
from humanlike.nav.imitation.policies import MODELS, model_config
from humanlike.nav.imitation.tasks import TASKS, TaskEnv
from humanlike.parallel import Backend, map_jobs

__all__ = [
    "ImitationPreset",
    "PRESETS",
    "RUN_ALGOS",
    "preset",
    "run_imitation",
    "run_comparison",
    "evaluate_expert",
]

RUN_ALGOS = ("bc", "dagger", "safe", "hg-dagger", "doubt")
_EVAL_SEED = 0


@dataclass(frozen=True)
class ImitationPreset:
    """Sizes of a run.

    Attributes:
        name: Preset name.
        n_train_worlds: Training worlds.
        n_test_worlds: Test worlds (disjoint seeds).
        width: Camera width [px].
        height: Camera height [px].
        encoder: ``"small"`` or ``"resnet18"``.
        iterations: Collection iterations.
        steps_per_task: Steps per task per iteration.
        epochs: Training epochs per iteration.
        seq_len: SMIL-LSTM training window [steps].
        eval_episodes: Final test episodes per task.
        curve_episodes: Test episodes per task after each iteration (the learning curve).
        speed_input: The policy also sees the forward speed (:class:`~.tasks.TaskEnv`).
    """

    name: str
    n_train_worlds: int = 12
    n_test_worlds: int = 8
    width: int = 80
    height: int = 60
    encoder: str = "small"
    iterations: int = 3
    steps_per_task: int = 500
    epochs: int = 8
    seq_len: int = 16
    eval_episodes: int = 50
    curve_episodes: int = 10
    speed_input: bool = False


PRESETS = {
    "reduced": ImitationPreset("reduced"),
    "full": ImitationPreset(
        "full",
        n_train_worlds=40,
        n_test_worlds=20,
        width=160,
        height=120,
        encoder="resnet18",
        iterations=5,
        steps_per_task=8000,
        epochs=30,
        eval_episodes=100,
        curve_episodes=20,
    ),
    "smoke": ImitationPreset(
        "smoke",
        n_train_worlds=3,
        n_test_worlds=2,
        iterations=2,
        steps_per_task=30,
        epochs=1,
        seq_len=8,
        eval_episodes=1,
        curve_episodes=1,
    ),
}


def preset(name: str, **overrides: Any) -> ImitationPreset:
    """The preset ``name`` (``reduced``, ``full``, ``smoke``) with ``overrides``.

    Raises:
        InvalidInputError: Unknown name or field.
    """
    if name not in PRESETS:
        raise InvalidInputError(f"expected a preset in {sorted(PRESETS)}, got {name!r}")
    try:
        return replace(PRESETS[name], **overrides)
    except TypeError as exc:
        raise InvalidInputError(f"expected preset fields of ImitationPreset, got {exc}") from None


def _envs(p: ImitationPreset) -> tuple[TaskEnv, TaskEnv]:
    train = TaskEnv("train", p.n_train_worlds, p.width, p.height, speed_input=p.speed_input)
    test = TaskEnv("test", p.n_test_worlds, p.width, p.height, speed_input=p.speed_input)
    return train, test


def _load() -> list[float]:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return []


class _ExpertAsPolicy:
    def __init__(self, env: TaskEnv) -> None:
        self.env, self.expert = env, NavExpert(human=True)

    def reset(self) -> None:
        pass

    def act(self, obs: Any, task: int) -> Any:
        return self.expert(self.env)


def evaluate_expert(p: ImitationPreset, episodes: int | None = None) -> dict[str, Any]:
    """The expert itself on the test episodes of the preset (the reference)."""
    _, test = _envs(p)
    n = p.eval_episodes if episodes is None else episodes
    return summarize(evaluate(_ExpertAsPolicy(test), test, n, seed=_EVAL_SEED), TASKS)


def run_imitation(
    algo: str,
    model: str,
    out: str | Path,
    p: ImitationPreset | None = None,
    seed: int = 0,
    log: Any = None,
) -> dict[str, Any]:
    """Collect with ``algo``, train ``model``, evaluate and report into ``out`` (module docstring).

    Args:
        algo: One of :data:`RUN_ALGOS`.
        model: One of :data:`~.policies.MODELS`.
        out: Output folder (created; its ``state`` sub-folder makes the run resumable).
        p: The preset (default: ``reduced``).
        seed: Seed of the policy's weights and of the collection.
        log: Called with progress lines (default: silent).

    Returns:
        The content of ``results.json``.
    """
    from humanlike.nav.imitation.report import write_run_report

    if algo not in RUN_ALGOS:
        raise InvalidInputError(f"expected an algorithm in {list(RUN_ALGOS)}, got {algo!r}")
    if model not in MODELS:
        raise InvalidInputError(f"expected a model in {list(MODELS)}, got {model!r}")
    p = p or PRESETS["reduced"]
    out_dir = check_output_dir(out)
    say = log or (lambda s: None)
    train_env, test_env = _envs(p)
    cfg = model_config(
        model,
        encoder=p.encoder,
        action_scale=train_env.action_scale,
        in_channels=train_env.obs_shape[0],
    )
    lstm = model.endswith("lstm")
    learner = Learner(
        cfg, TrainConfig(epochs=p.epochs, batch=64 if lstm else 256, seq_len=p.seq_len), seed
    )
    budget = Budget(iterations=p.iterations, steps_per_task=p.steps_per_task, seed=seed)
    opts = RuleOptions(action_scale=train_env.action_scale)
    t0, load0, cpu0 = time.time(), _load(), time.process_time()
    times: list[float] = []

    def curve(it: int, policy: Any) -> dict[str, Any]:
        t = time.time()
        s = summarize(evaluate(policy, test_env, p.curve_episodes, seed=_EVAL_SEED), TASKS)
        say(
            f"  {algo}/{model} iteration {it}: success {s['overall']['success_rate']:.2f} "
            f"(curve, {p.curve_episodes}/task), {time.time() - t:.0f} s eval"
        )
        times.append(time.time() - t)
        return s

    res = collect(
        learner,
        NavExpert(human=True),
        train_env,
        budget,
        algo=algo,
        opts=opts,
        state_dir=out_dir / "state",
        on_iteration=curve,
    )
    t_collect = time.time() - t0
    t1 = time.time()
    episodes = evaluate(learner, test_env, p.eval_episodes, seed=_EVAL_SEED, record=1)
    summary = summarize(episodes, TASKS)
    t_eval = time.time() - t1
    say(
        f"  {algo}/{model}: final success {summary['overall']['success_rate']:.2f} over "
        f"{summary['overall']['episodes']} test episodes, {t_eval:.0f} s eval"
    )
    data = res.data
    results: dict[str, Any] = {
        "algo": algo,
        "model": model,
        "preset": asdict(p),
        "seed": seed,
        "policy": asdict(cfg),
        "train": asdict(learner.train_cfg),
        "rule": asdict(opts),
        "tasks": list(TASKS),
        "collection": res.stats,
        "totals": {
            "steps": len(data),
            "labels": data.n_labels,
            "expert_labels": res.expert_labels,
            "own_action_labels": int((data.labelled & ~data.expert_label).sum()),
            "takeovers": res.takeovers,
            "collection_collisions": int(sum(s["collisions"] for s in res.stats)),
            "collection_episodes": int(sum(s["episodes"] for s in res.stats)),
            "data_fingerprint": _fingerprint(data),
        },
        "evaluation": summary,
        "episodes": results_to_json(episodes),
        "timing": {
            "collect_and_train_s": round(t_collect, 1),
            "final_eval_s": round(t_eval, 1),
            "cpu_s": round(time.process_time() - cpu0, 1),
            "resumed_iterations": res.resumed_from,
            "load_average_start": load0,
            "load_average_end": _load(),
        },
    }
    scenes = _scenes(episodes, test_env)
    write_run_report(results, scenes, out_dir)
    return results


def _fingerprint(data: Any) -> str:
    import hashlib

    h = hashlib.sha256()
    for a in (data.obs, data.label, data.labelled):
        h.update(a.tobytes())
    return h.hexdigest()[:16]


def _scenes(episodes: list, env: TaskEnv) -> list[dict[str, Any]]:
    from humanlike.nav.imitation.animation import episode_scene

    scenes = []
    for r in episodes:
        if not r.poses:
            continue
        env.reset(r.task, r.seed)  # the same episode: its world and route
        assert env.spec is not None
        outcome = "success" if r.success else "collision" if r.collided else "timeout"
        scenes.append(
            episode_scene(
                env.current_world,
                r.poses,
                list(env.spec.route),
                f"{TASKS[r.task]} (test world {env.spec.world_seed}): {outcome}, {r.time:.1f} s",
                env.base.radius,
                env.base.height,
                env.dt,
            )
        )
    return scenes


def _same_preset(saved: Any, p: ImitationPreset) -> bool:
    """Whether a run's saved preset is ``p`` (fields added since it ran take their defaults)."""
    if not isinstance(saved, dict):
        return False
    defaults = {f.name: f.default for f in fields(ImitationPreset) if f.default is not MISSING}
    return {**defaults, **saved} == asdict(p)


def _comparison_job(shared: tuple, job: tuple[str, str]) -> dict[str, Any]:
    """One job of :func:`run_comparison`: the run ``(algo, model)``, or the expert's evaluation
    for ``("expert", "")`` (a module-level function: the workers import it by name).
    """
    out_dir, p, seed, log = shared
    algo, model = job
    say = log or (lambda s: None)
    t = time.time()
    if algo == "expert":
        res = evaluate_expert(p)
        say(
            f"expert on the test episodes: success {res['overall']['success_rate']:.2f} "
            f"({time.time() - t:.0f} s)"
        )
        return res
    say(f"{algo}/{model}: running")
    res = run_imitation(algo, model, Path(out_dir) / f"{algo}-{model}", p, seed, log)
    say(f"{algo}/{model}: {time.time() - t:.0f} s")
    return res


def run_comparison(
    out: str | Path,
    p: ImitationPreset | None = None,
    algos: tuple[str, ...] = ("bc", "dagger", "safe", "hg-dagger"),
    models: tuple[str, ...] = ("smil", "smil-lstm"),
    baselines: tuple[str, ...] = ("pertask",),
    seed: int = 0,
    log: Any = None,
    backend: Backend | None = None,
) -> dict[str, Any]:
    """Every ``algo x model`` run, the no-sharing ``baselines`` on the BC data, the expert.

    Writes ``out/<algo>-<model>/`` per run and ``out/results.json``, ``out/report.md``,
    ``out/curves.png`` for the comparison (module docstring).

    The runs and the expert's evaluation are independent jobs of
    :func:`humanlike.parallel.map_jobs` on ``backend`` (a :class:`humanlike.parallel.Backend`;
    default: one after the other in this process), named ``"<algo>-<model>"`` and
    ``"expert"``. Every run uses ``seed`` (so that the BC runs of all models train on the same
    data and every algorithm starts from the same iteration 0), its random draws come from it
    alone, and the global generators are seeded from the job's name: the results do not depend
    on the backend nor on the number of workers. The workers write the runs' folders under
    ``out``: on a cluster of several machines ``out`` must be on a file system they share.
    """
    from humanlike.nav.imitation.report import write_comparison_report

    p = p or PRESETS["reduced"]
    out_dir = check_output_dir(out)
    say = log or (lambda s: None)
    runs: dict[str, Any] = {}
    plan = [(a, m) for a in algos for m in models] + [("bc", b) for b in baselines]
    plan = list(dict.fromkeys(plan))  # a baseline also among the models runs once
    t0, load0 = time.time(), _load()
    for a, m in plan:
        done = out_dir / f"{a}-{m}" / "results.json"
        if done.exists():
            prev = json.loads(done.read_text(encoding="utf-8"))
            if _same_preset(prev.get("preset"), p) and prev.get("seed") == seed:
                say(f"{a}/{m}: read back from {done}")
                runs[f"{a}-{m}"] = prev
    jobs = [(a, m) for a, m in plan if f"{a}-{m}" not in runs] + [("expert", "")]
    names = [f"{a}-{m}" if a != "expert" else a for a, m in jobs]
    outputs = map_jobs(
        _comparison_job,
        jobs,
        (str(out_dir), p, seed, log),
        backend=backend or Backend("local", workers=1),
        names=names,
    )
    by_name = dict(zip(names, outputs, strict=True))
    expert = by_name.pop("expert")
    runs = {f"{a}-{m}": runs.get(f"{a}-{m}") or by_name[f"{a}-{m}"] for a, m in plan}
    comparison = {
        "preset": asdict(p),
        "seed": seed,
        "runs": {
            k: {kk: v[kk] for kk in ("algo", "model", "totals", "evaluation", "timing")}
            | {
                "curve": [s.get("eval", {}).get("overall") for s in v["collection"]],
                "labels_per_iteration": [s["expert_labels"] for s in v["collection"]],
                "collisions_per_iteration": [s["collisions"] for s in v["collection"]],
            }
            for k, v in runs.items()
        },
        "expert": expert,
        "wall_s": round(time.time() - t0, 1),
        "load_average_start": load0,
        "load_average_end": _load(),
    }
    atomic_write_text(out_dir / "results.json", json.dumps(comparison, indent=1))
    write_comparison_report(comparison, out_dir)
    return comparison
