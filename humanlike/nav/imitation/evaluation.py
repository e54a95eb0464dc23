"""Closed-loop evaluation of a policy on test episodes: success with Wilson intervals, safety, time.

:func:`evaluate` drives ``episodes`` episodes of every task (seeds ``seed, seed + 1, ...``; the
environment maps them to its worlds: a test environment's worlds were never trained on) and
returns one :class:`EpisodeResult` each; :func:`summarize` turns them into per-task numbers:

* the success rate with its Wilson 95 % score interval (:func:`wilson`): with the paper's 10
  attempts a 60 % rate has the interval 31-83 %, with 50 it is 46-72 %;
* collisions (an episode ends at its first), near misses (steps entering the near-miss band
  of the environment, per episode), the smallest clearance;
* time to goal [s] over the successful episodes (mean and median).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from humanlike.exceptions import InvalidInputError
from humanlike.nav.imitation.protocol import ImitationEnv, Policy, check_action

__all__ = ["EpisodeResult", "wilson", "evaluate", "summarize", "run_episode", "results_to_json"]


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float, float]:
    """Rate ``k / n`` and its Wilson score interval ``(rate, low, high)`` (z = 1.96: 95 %).

    Raises:
        InvalidInputError: ``n < 1`` or ``k`` outside ``0..n``.
    """
    if n < 1 or not 0 <= k <= n:
        raise InvalidInputError(f"expected 0 <= k <= n and n >= 1, got k={k}, n={n}")
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / den
    return p, max(0.0, centre - half), min(1.0, centre + half)


@dataclass
class EpisodeResult:
    """One closed-loop episode.

    Attributes:
        task: Task index.
        seed: Episode seed.
        success: The task's success condition was met.
        collided: The episode ended in a collision.
        timeout: The time limit ran out.
        time: Duration [s].
        near_misses: Steps entering the near-miss band.
        min_clearance: Smallest footprint clearance [m].
        distance: Path length [m].
        poses: ``(x, y, yaw)`` per step (with ``record=True``), else empty.
    """

    task: int
    seed: int
    success: bool
    collided: bool
    timeout: bool
    time: float
    near_misses: int
    min_clearance: float
    distance: float
    poses: list[list[float]] = field(default_factory=list)


def run_episode(
    policy: Policy, env: ImitationEnv, task: int, seed: int, record: bool = False
) -> EpisodeResult:
    """Drive one episode of ``task`` with ``policy`` alone; see :class:`EpisodeResult`."""
    obs = env.reset(task, seed)
    policy.reset()
    poses = [env.pose().tolist()] if record else []
    near, was_near, min_c, dist = 0, False, math.inf, 0.0
    last = env.pose()
    while True:
        obs, info = env.step(check_action(policy.act(obs, task)))
        p = env.pose()
        dist += float(np.hypot(*(p[:2] - last[:2])))
        last = p
        if record:
            poses.append(p.tolist())
        near += info.near_miss and not was_near
        was_near = info.near_miss
        min_c = min(min_c, info.clearance)
        if info.done:
            return EpisodeResult(
                task,
                seed,
                info.success,
                info.collided,
                info.timeout and not info.success,
                info.time,
                int(near),
                float(min_c),
                dist,
                poses,
            )


def evaluate(
    policy: Policy, env: ImitationEnv, episodes: int, seed: int = 0, record: int = 0
) -> list[EpisodeResult]:
    """Run ``episodes`` episodes of every task with ``policy`` (seeds ``seed + i``).

    Args:
        policy: The policy.
        env: The (test) environment.
        episodes: Episodes per task.
        seed: First episode seed.
        record: Record the poses of the first ``record`` episodes of each task.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise InvalidInputError(f"expected episodes an integer >= 1, got {episodes!r}")
    out = []
    for task in range(len(env.task_names)):
        for i in range(episodes):
            out.append(run_episode(policy, env, task, seed + i, record=i < record))
    return out


def summarize(results: list[EpisodeResult], task_names: tuple[str, ...]) -> dict[str, Any]:
    """Per-task and overall numbers of ``results`` (module docstring); JSON-ready."""

    def block(rs: list[EpisodeResult]) -> dict[str, Any]:
        n = len(rs)
        k = sum(r.success for r in rs)
        rate, lo, hi = wilson(k, n)
        times = [r.time for r in rs if r.success]
        return {
            "episodes": n,
            "successes": int(k),
            "success_rate": rate,
            "success_ci95": [lo, hi],
            "collisions": int(sum(r.collided for r in rs)),
            "collision_rate": sum(r.collided for r in rs) / n,
            "timeouts": int(sum(r.timeout for r in rs)),
            "near_misses_per_episode": sum(r.near_misses for r in rs) / n,
            "min_clearance": float(min(r.min_clearance for r in rs)),
            "time_to_goal_mean": float(np.mean(times)) if times else None,
            "time_to_goal_median": float(np.median(times)) if times else None,
            "distance_per_episode": float(np.mean([r.distance for r in rs])),
        }

    if not results:
        raise InvalidInputError("expected at least one episode result, got none")
    per_task = {
        name: block([r for r in results if r.task == k])
        for k, name in enumerate(task_names)
        if any(r.task == k for r in results)
    }
    return {"tasks": per_task, "overall": block(results)}


def results_to_json(results: list[EpisodeResult]) -> list[dict[str, Any]]:
    """The episodes as dictionaries (poses dropped)."""
    return [{k: v for k, v in asdict(r).items() if k != "poses"} for r in results]
