"""Data collection algorithms of imitation learning, one interface: ``f(policy, expert, env,
budget)``.

Every algorithm runs ``budget.iterations`` iterations. Iteration ``i`` drives
``budget.steps_per_task`` steps of every task (episodes of seeds drawn from ``budget.seed``
and the iteration; the environment maps a seed to one of its worlds, so a training environment
and a test environment hold disjoint worlds), adds every visited step to the aggregated data
set (labelled or not, :mod:`~humanlike.nav.imitation.dataset`), then trains the policy on all
of it (warm start). They differ only in the per-step rule of who drives and what the label is
(:class:`Rule`):

===================  ====================================  =========================================
algorithm            who drives (iterations >= 1)          label
===================  ====================================  =========================================
behaviour cloning    the expert, always                    the expert's action
DAgger               the expert with probability beta_i,   the expert's action, on every step
                     else the policy
safe imitation       the policy; the expert only when the  the *executed* action: the policy's own
(seeds/004)          policy's action would collide within  where it drives, the expert's in a
                     ``safe_horizon``                      takeover
HG-DAgger            the policy; the expert takes over     the expert's action in a takeover, none
(Kelly et al. 2019)  when it judges the policy unsafe      elsewhere
doubt-gated          the policy; the expert when the       the expert's action where it drives, none
                     policy's doubt exceeds a threshold    elsewhere
                     or it would collide
===================  ====================================  =========================================

Iteration 0 is the expert's in all of them (DAgger's ``beta_0 = 1``; the paper's safe imitation
"collects images based on the expert's decisions" first; HG-DAgger starts from a behaviour-cloned
novice).

**Safe imitation's flaw.** Where the policy drives, its own action becomes the label: the policy
is trained to repeat what it already does, right or wrong, and every takeover adds the expert's
opposite command for nearly the same images (the paper's "conflicting directions", Sec. 4.2). The
data hold no correction of the policy's mistakes until they are about to collide. HG-DAgger keeps
the safety of the takeovers but labels *only* the expert's actions.

**Driving and labelling.** Where the expert drives it is called (``expert(env)``: for
:class:`~.expert.NavExpert` the human-like stick, with its reaction delay and hesitation);
where it labels or judges a state it does not drive (DAgger's labels of the policy's steps,
HG-DAgger's decision to take over) its ``expert.label(env)`` is used when it has one (for
:class:`~.expert.NavExpert` the operator's noise-free intent: a person annotating a state says
what should be done there, not what their hand did a moment ago), else ``expert(env)``.

**The simulated human's gating (HG-DAgger).** The expert takes over when the policy's action
would collide within ``hg_horizon`` (longer than safe imitation's last-moment ``safe_horizon``) or
steers differently from how it would by more than ``hg_on`` (the angular velocities' difference
in units of ``action_scale[1]``: a person judges where the robot turns, not its exact
acceleration), and hands back after ``hg_release_steps`` steps in a row with a difference
below ``hg_off`` and no danger.

**DAgger's beta schedule**: ``beta="paper"`` is the paper's (expert in iteration 0, the policy
afterwards: ``beta = 1, 0, 0, ...``); a float ``p`` gives Ross et al.'s ``beta_i = p ** i``.

**Resume.** With ``state_dir``, the data set, the policy and ``progress.json`` (the finished
iterations' statistics and the run's configuration) are written atomically after every
iteration, ``progress.json`` last. A rerun with the same configuration continues after the last
finished iteration; its results equal an uninterrupted run's, since every iteration's random
draws come from ``(budget.seed, iteration)`` alone. A folder of another configuration raises
:class:`~humanlike.nav.imitation.exceptions.CollectionStateError`.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from humanlike._io import atomic_write_text, check_output_dir
from humanlike.exceptions import InvalidInputError
from humanlike.nav.imitation.dataset import (
    EXPERT,
    POLICY,
    Demonstrations,
    load_dataset,
    save_dataset,
)
from humanlike.nav.imitation.exceptions import CollectionStateError
from humanlike.nav.imitation.protocol import (
    Expert,
    ImitationEnv,
    StepInfo,
    check_action,
    check_expert_action,
)

__all__ = [
    "ALGORITHMS",
    "Budget",
    "RuleOptions",
    "Rule",
    "Decision",
    "Trainable",
    "CollectionResult",
    "collect",
    "behaviour_cloning",
    "dagger",
    "safe_imitation",
    "hg_dagger",
    "doubt_gated",
    "make_rule",
]

ALGORITHMS = ("bc", "dagger", "safe", "hg-dagger", "doubt")
_PROGRESS = "progress.json"
_FORMAT = "humanlike.nav.imitation.collection/1"


class Trainable(Protocol):
    """A policy the collection can drive, train, save and restore (a ``Learner``)."""

    def reset(self) -> None:
        """Forget the memory of the previous episode."""
        ...

    def act(self, obs: NDArray[np.float32], task: int) -> NDArray[np.float64]:
        """Action (2,) for ``obs`` of ``task``."""
        ...

    def fit(self, data: Demonstrations, epochs: int | None = None) -> list[dict[str, float]]:
        """Train on the aggregated data; return the epochs' losses."""
        ...

    def save(self, path: str | Path) -> Path:
        """Write the policy (for resume)."""
        ...

    def restore(self, path: str | Path) -> None:
        """Read back what :meth:`save` wrote."""
        ...


@dataclass(frozen=True)
class Budget:
    """How much data a collection run gathers (the paper: 5 iterations of 8000 images per task).

    Attributes:
        iterations: Collection iterations (iteration 0 is the expert's).
        steps_per_task: Visited steps per task per iteration.
        epochs: Training epochs per iteration (None: the policy's own setting).
        seed: Seed of the run's random draws (episode worlds, DAgger's coin).
    """

    iterations: int = 5
    steps_per_task: int = 8000
    epochs: int | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("iterations", "steps_per_task"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InvalidInputError(f"expected {name} an integer >= 1, got {v!r}")


@dataclass(frozen=True)
class RuleOptions:
    """Parameters of the per-step rules (module docstring).

    Attributes:
        beta: DAgger's schedule: ``"paper"`` (1, 0, 0, ...) or ``p`` for ``beta_i = p ** i``.
        safe_horizon: Safe imitation's look-ahead: the expert takes over when the policy's
            action held this long would collide [s].
        hg_horizon: HG-DAgger's (and doubt-gated's) look-ahead for danger [s].
        hg_on: HG-DAgger takes over above this steering difference (units of
            ``action_scale[1]``).
        hg_off: ... and hands back below this difference ...
        hg_release_steps: ... held for this many steps in a row.
        doubt_threshold: The doubt-gated rule asks the expert above this doubt.
        action_scale: Units of the action difference ([m/s^2], [rad/s]).
    """

    beta: str | float = "paper"
    safe_horizon: float = 1.0
    hg_horizon: float = 2.0
    hg_on: float = 0.5
    hg_off: float = 0.2
    hg_release_steps: int = 3
    doubt_threshold: float = 0.15
    action_scale: tuple[float, float] = (1.0, 1.0)


@dataclass(frozen=True)
class Decision:
    """What the rule decided for one step.

    Attributes:
        execute: The action applied (2,).
        label: The training target (2,), or None for an unlabelled step.
        expert_label: Whether ``label`` is the expert's action.
        driver: :data:`~humanlike.nav.imitation.dataset.EXPERT` or ``POLICY``.
        takeover: Whether this step starts an expert takeover of a policy-driven episode.
    """

    execute: NDArray[np.float64]
    label: NDArray[np.float64] | None
    expert_label: bool
    driver: int
    takeover: bool = False


class Rule:
    """Who drives and what the label is, step by step, for one algorithm (module docstring).

    Args:
        algo: One of :data:`ALGORITHMS`.
        opts: The rule's parameters.
    """

    def __init__(self, algo: str, opts: RuleOptions) -> None:
        if algo not in ALGORITHMS:
            raise InvalidInputError(f"expected an algorithm in {list(ALGORITHMS)}, got {algo!r}")
        self.algo = algo
        self.opts = opts
        self._scale = np.asarray(opts.action_scale, dtype=float)
        self.start_episode()

    def start_episode(self) -> None:
        """Reset the takeover state (call at every reset)."""
        self.in_control = False
        self._calm = 0

    def beta(self, iteration: int) -> float:
        """Probability that the expert drives a step of ``iteration`` (DAgger; 1 at iteration 0)."""
        if iteration == 0:
            return 1.0
        if self.opts.beta == "paper":
            return 0.0
        return float(self.opts.beta) ** iteration

    def needs_policy(self, iteration: int) -> bool:
        """Whether the policy's action is needed in ``iteration`` (not for BC nor iteration 0)."""
        return iteration > 0 and self.algo != "bc"

    def _diff(self, a: NDArray, b: NDArray) -> float:
        """Steering difference in units of ``action_scale[1]`` (what the person judges)."""
        return float(abs(a[1] - b[1]) / self._scale[1])

    def decide(
        self,
        iteration: int,
        env: ImitationEnv,
        policy_action: NDArray[np.float64] | None,
        expert_action: Callable[[], NDArray[np.float64]],
        rng: np.random.Generator,
        doubt: Callable[[], float] | None = None,
        expert_label: Callable[[], NDArray[np.float64]] | None = None,
    ) -> Decision:
        """The decision for the current step.

        Args:
            iteration: The collection iteration.
            env: The environment (for the danger look-ahead).
            policy_action: The policy's action (None when :meth:`needs_policy` is false).
            expert_action: Returns the expert's action (called only when the rule needs it).
            rng: The iteration's random generator (DAgger's coin).
            doubt: Returns the policy's doubt (the doubt-gated rule).
            expert_label: Returns what the expert wants in a state it does not drive (DAgger's
                labels of the policy's steps, HG-DAgger's judgement); default
                ``expert_action``.
        """
        o = self.opts
        judge = expert_label or expert_action
        if not self.needs_policy(iteration) or policy_action is None:
            a = expert_action()
            return Decision(a, a, True, EXPERT)
        if self.algo == "dagger":
            if rng.random() < self.beta(iteration):
                a = expert_action()
                return Decision(a, a, True, EXPERT)
            return Decision(policy_action, judge(), True, POLICY)
        if self.algo == "safe":
            if env.danger(policy_action, o.safe_horizon):
                a = expert_action()
                start = not self.in_control
                self.in_control = True
                return Decision(a, a, True, EXPERT, takeover=start)
            self.in_control = False
            return Decision(policy_action, policy_action, False, POLICY)
        if self.algo == "hg-dagger":
            danger = env.danger(policy_action, o.hg_horizon)
            if not self.in_control:
                if danger or self._diff(policy_action, judge()) > o.hg_on:
                    self.in_control, self._calm = True, 0
                    a = expert_action()
                    return Decision(a, a, True, EXPERT, takeover=True)
                return Decision(policy_action, None, False, POLICY)
            a = expert_action()
            diff = self._diff(policy_action, a)
            self._calm = self._calm + 1 if (diff < o.hg_off and not danger) else 0
            if self._calm >= o.hg_release_steps:
                self.in_control = False
                return Decision(policy_action, None, False, POLICY)
            return Decision(a, a, True, EXPERT)
        # doubt-gated
        d = doubt() if doubt is not None else 0.0
        if d > o.doubt_threshold or env.danger(policy_action, o.hg_horizon):
            a = expert_action()
            start = not self.in_control
            self.in_control = True
            return Decision(a, a, True, EXPERT, takeover=start)
        self.in_control = False
        return Decision(policy_action, None, False, POLICY)


def make_rule(algo: str, opts: RuleOptions | None = None) -> Rule:
    """The :class:`Rule` of ``algo`` (one of :data:`ALGORITHMS`)."""
    return Rule(algo, opts or RuleOptions())


@dataclass
class CollectionResult:
    """The outcome of a collection run.

    Attributes:
        data: The aggregated data set.
        stats: One dictionary per iteration: steps, labels, expert labels, takeovers,
            collisions, episodes, successes during collection, the training losses, and what
            ``on_iteration`` returned (under ``"eval"``).
        resumed_from: The number of iterations read back from ``state_dir`` (0: a fresh run).
    """

    data: Demonstrations
    stats: list[dict[str, Any]] = field(default_factory=list)
    resumed_from: int = 0

    @property
    def expert_labels(self) -> int:
        """Expert labels over all iterations."""
        return int(sum(s["expert_labels"] for s in self.stats))

    @property
    def takeovers(self) -> int:
        """Expert takeovers over all iterations."""
        return int(sum(s["takeovers"] for s in self.stats))


def _config_key(
    algo: str, budget: Budget, opts: RuleOptions, env: ImitationEnv, policy: Any
) -> dict:
    pol = getattr(policy, "cfg", None)
    tr = getattr(policy, "train_cfg", None)
    return {
        "algo": algo,
        "budget": asdict(budget),
        "rule": asdict(opts),
        "env": {
            "tasks": list(env.task_names),
            "obs_shape": list(env.obs_shape),
            "dt": env.dt,
            "describe": getattr(env, "describe", lambda: None)(),
        },
        "policy": asdict(pol) if pol is not None else type(policy).__name__,
        "train": asdict(tr) if tr is not None else None,
        "policy_seed": getattr(policy, "seed", None),
    }


def _jsonable(x: Any) -> Any:
    return json.loads(
        json.dumps(x, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o))
    )


def _collect_iteration(
    iteration: int,
    rule: Rule,
    policy: Trainable,
    expert: Expert,
    env: ImitationEnv,
    budget: Budget,
    episode0: int,
) -> tuple[Demonstrations, dict[str, Any]]:
    rng = np.random.default_rng([budget.seed, iteration])
    rows: list[dict] = []
    st = {
        "steps": 0,
        "labels": 0,
        "expert_labels": 0,
        "takeovers": 0,
        "collisions": 0,
        "near_misses": 0,
        "episodes": 0,
        "successes": 0,
        "expert_steps": 0,
    }
    episode = episode0
    doubt_fn = getattr(policy, "doubt", None)
    label_fn = getattr(expert, "label", expert)
    for task in range(len(env.task_names)):
        done_steps = 0
        while done_steps < budget.steps_per_task:
            seed = int(rng.integers(2**31 - 1))
            obs = env.reset(task, seed)
            policy.reset()
            rule.start_episode()
            st["episodes"] += 1
            t = 0
            while done_steps < budget.steps_per_task:
                pa = None
                if rule.needs_policy(iteration):
                    pa = check_action(policy.act(obs, task))

                def expert_action() -> NDArray[np.float64]:
                    return check_expert_action(expert(env))

                def expert_label() -> NDArray[np.float64]:
                    return check_expert_action(label_fn(env))

                def doubt(o: NDArray[np.float32] = obs, k: int = task) -> float:
                    return float(doubt_fn(o, k)) if doubt_fn is not None else 0.0

                d = rule.decide(iteration, env, pa, expert_action, rng, doubt, expert_label)
                rows.append(
                    {
                        "obs": obs,
                        "task": task,
                        "action": d.execute,
                        "label": d.label if d.label is not None else np.zeros(2),
                        "labelled": d.label is not None,
                        "expert_label": d.expert_label and d.label is not None,
                        "driver": d.driver,
                        "episode": episode,
                        "t": t,
                        "iteration": iteration,
                    }
                )
                st["labels"] += d.label is not None
                st["expert_labels"] += bool(d.expert_label and d.label is not None)
                st["takeovers"] += d.takeover
                st["expert_steps"] += d.driver == EXPERT
                obs, info = env.step(d.execute)
                info = _check_info(info)
                st["near_misses"] += info.near_miss
                t += 1
                done_steps += 1
                if info.done:
                    st["collisions"] += info.collided
                    st["successes"] += info.success
                    break
            episode += 1
    st["steps"] = len(rows)
    return Demonstrations.from_rows(rows, env.obs_shape), st


def _check_info(info: object) -> StepInfo:
    if not isinstance(info, StepInfo):
        raise InvalidInputError(
            f"expected env.step to return (obs, StepInfo), got {type(info).__name__}"
        )
    return info


def collect(
    policy: Trainable,
    expert: Expert,
    env: ImitationEnv,
    budget: Budget,
    *,
    algo: str = "dagger",
    opts: RuleOptions | None = None,
    state_dir: str | Path | None = None,
    on_iteration: Callable[[int, Trainable], dict[str, Any]] | None = None,
) -> CollectionResult:
    """Run the collection algorithm ``algo`` (module docstring) and train ``policy`` on its data.

    Args:
        policy: The policy, driven and trained in place.
        expert: The demonstrator; ``expert(env)`` returns its action (2,).
        env: The multi-task world.
        budget: Iterations and steps.
        algo: One of :data:`ALGORITHMS`.
        opts: The rule's parameters.
        state_dir: Folder for resumable progress (None: nothing is saved).
        on_iteration: Called after every iteration's training with ``(iteration, policy)``;
            its (JSON-able) result is stored in that iteration's statistics under ``"eval"``
            (the learning curve).

    Returns:
        The data set, the per-iteration statistics, and how many iterations were resumed.

    Raises:
        ExpertError: The expert returned NaN, infinity or a wrong size.
        PolicyOutputError: The policy did.
        CollectionStateError: ``state_dir`` holds another configuration or corrupt files.
    """
    opts = opts or RuleOptions()
    rule = make_rule(algo, opts)
    key = _jsonable(_config_key(algo, budget, opts, env, policy))
    data = Demonstrations()
    stats: list[dict[str, Any]] = []
    start = 0
    sd = None
    if state_dir is not None:
        sd = check_output_dir(state_dir, "state_dir")
        prog = sd / _PROGRESS
        if prog.exists():
            try:
                saved = json.loads(prog.read_text(encoding="utf-8"))
                saved_key, stats, start = (
                    saved["config"],
                    list(saved["stats"]),
                    int(saved["iterations_done"]),
                )
                fmt = saved["format"]
            except (OSError, ValueError, KeyError, TypeError) as exc:
                raise CollectionStateError(
                    f"{prog}: expected a progress file of a collection run, got {exc}"
                ) from None
            if fmt != _FORMAT:
                raise CollectionStateError(f"{prog}: expected format {_FORMAT!r}, got {fmt!r}")
            if saved_key != key:
                diff = sorted(k for k in key if key[k] != saved_key.get(k))
                raise CollectionStateError(
                    f"{sd}: expected a collection folder of this configuration, got one of "
                    f"another (differs in {diff}); use another folder or delete it"
                )
            if start > 0:
                data = load_dataset(sd / "data.npz")
                policy.restore(sd / "policy.safetensors")
            if len(stats) != start:
                raise CollectionStateError(
                    f"{prog}: expected {start} iteration records, got {len(stats)}"
                )
    resumed = start
    for it in range(start, budget.iterations):
        episode0 = int(data.episode.max()) + 1 if len(data) else 0
        new, st = _collect_iteration(it, rule, policy, expert, env, budget, episode0)
        data = data.concat(new)
        hist = policy.fit(data, budget.epochs)
        st["iteration"] = it
        st["total_steps"] = len(data)
        st["total_labels"] = data.n_labels
        st["train_loss"] = hist[-1]["train_loss"] if hist else float("nan")
        st["val_loss"] = hist[-1]["val_loss"] if hist else float("nan")
        st["epochs"] = hist
        if on_iteration is not None:
            st["eval"] = on_iteration(it, policy)
        stats.append(_jsonable(st))
        if sd is not None:
            save_dataset(data, sd / "data.npz")
            policy.save(sd / "policy.safetensors")
            atomic_write_text(
                sd / _PROGRESS,
                json.dumps(
                    {"format": _FORMAT, "config": key, "iterations_done": it + 1, "stats": stats},
                    indent=1,
                ),
            )
    return CollectionResult(data=data, stats=stats, resumed_from=resumed)


def _named(algo: str, doc: str) -> Callable[..., CollectionResult]:
    def run(
        policy: Trainable,
        expert: Expert,
        env: ImitationEnv,
        budget: Budget,
        *,
        opts: RuleOptions | None = None,
        state_dir: str | Path | None = None,
        on_iteration: Callable[[int, Trainable], dict[str, Any]] | None = None,
    ) -> CollectionResult:
        return collect(
            policy,
            expert,
            env,
            budget,
            algo=algo,
            opts=opts,
            state_dir=state_dir,
            on_iteration=on_iteration,
        )

    run.__doc__ = doc + "\n\n    Arguments, result and errors as :func:`collect`."
    run.__name__ = run.__qualname__ = algo.replace("-", "_")
    return run


behaviour_cloning = _named(
    "bc", "Behaviour cloning: the expert drives every step of every iteration and labels it."
)
dagger = _named(
    "dagger",
    "DAgger (Ross et al. 2011): the expert labels every visited step; it drives with probability "
    "beta_i (``opts.beta``), the policy otherwise.",
)
safe_imitation = _named(
    "safe",
    "The paper's safe imitation: the policy drives and its own action is the label (the flaw); "
    "the expert drives and labels only when the policy's action would collide within "
    "``opts.safe_horizon``.",
)
hg_dagger = _named(
    "hg-dagger",
    "HG-DAgger (Kelly et al. 2019): the policy drives unlabelled; the expert takes over when it "
    "judges the policy unsafe, and only its takeover actions are labelled.",
)
doubt_gated = _named(
    "doubt",
    "Doubt-gated collection: the policy drives unlabelled; the expert drives and labels when the "
    "policy's doubt (dropout spread) exceeds ``opts.doubt_threshold`` or a collision is near.",
)
