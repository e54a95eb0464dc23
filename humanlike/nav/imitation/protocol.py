"""What the imitation code needs from a world, an expert and a policy: three small protocols.

The collection algorithms (:mod:`~.collection`) and the evaluation (:mod:`~.evaluation`) are written
against these protocols only, so they run on the indoor world of :mod:`humanlike.nav` (through
:class:`~.tasks.TaskEnv`) and on the toy world of the tests (:mod:`~.toy`) alike.

**Actions** are ``(2,)`` float arrays ``(a, w)``: the linear acceleration ``a`` [m/s^2] and the
angular velocity ``w`` [rad/s] of the differential-drive base (the seeds/004 car's
"acceleration and steering", with the steering as a yaw rate). The environment integrates ``a``
into the forward speed and clips both to the base's limits.

**Observations** are ``(C, H, W)`` float32 arrays in [0, 1] (C = 1: the depth image mapped so
that near is bright and a missing pixel is 0; see :func:`~.tasks.depth_to_input`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from humanlike.nav.imitation.exceptions import ExpertError, PolicyOutputError, UnknownTaskError

__all__ = [
    "ACTION_SIZE",
    "StepInfo",
    "ImitationEnv",
    "Expert",
    "Policy",
    "check_action",
    "check_expert_action",
    "check_task",
]

ACTION_SIZE = 2
"""Size of an action: linear acceleration [m/s^2] and angular velocity [rad/s]."""


@dataclass(frozen=True)
class StepInfo:
    """What one step of an environment reports.

    Attributes:
        collided: The base touched an obstacle during the step (the episode ends).
        near_miss: The clearance fell below the environment's near-miss distance.
        success: The task's success condition holds (the episode ends).
        timeout: The task's time limit ran out (the episode ends).
        clearance: Distance from the base's outline to the nearest obstacle [m].
        time: Time since the reset [s].
        progress: Progress toward the goal in [0, 1] (1 at success).
    """

    collided: bool
    near_miss: bool
    success: bool
    timeout: bool
    clearance: float
    time: float
    progress: float = 0.0

    @property
    def done(self) -> bool:
        """Whether the episode ended (collision, success or timeout)."""
        return self.collided or self.success or self.timeout


@runtime_checkable
class ImitationEnv(Protocol):
    """A multi-task world with image observations (what collection and evaluation use).

    Attributes:
        task_names: The tasks, by index.
        obs_shape: ``(C, H, W)`` of an observation.
        dt: Duration of one step [s].
    """

    task_names: tuple[str, ...]
    obs_shape: tuple[int, int, int]
    dt: float

    def reset(self, task: int, seed: int) -> NDArray[np.float32]:
        """Start an episode of ``task`` in the world drawn by ``seed``; return the observation."""
        ...

    def step(self, action: NDArray[np.float64]) -> tuple[NDArray[np.float32], StepInfo]:
        """Apply ``action`` (2,) for one step; return the new observation and what happened."""
        ...

    def danger(self, action: NDArray[np.float64], horizon: float) -> bool:
        """Whether holding ``action`` for ``horizon`` [s] from the current state collides."""
        ...

    def pose(self) -> NDArray[np.float64]:
        """``(x [m], y [m], heading [rad])`` of the base, for plots and animations."""
        ...


class Expert(Protocol):
    """The demonstrator: reads the environment's full state and returns the action (2,).

    An expert may also have ``label(env)``: what it wants in a state it does not drive (used for
    DAgger's labels of the policy's steps and HG-DAgger's judgement; default: the call).
    """

    def __call__(self, env: ImitationEnv) -> NDArray[np.float64]:
        """The expert's action (2,) in the current state of ``env``."""
        ...


class Policy(Protocol):
    """A learnt policy driven step by step (with memory, for SMIL-LSTM)."""

    def reset(self) -> None:
        """Forget the memory of the previous episode."""
        ...

    def act(self, obs: NDArray[np.float32], task: int) -> NDArray[np.float64]:
        """Action (2,) for the observation ``obs`` (C, H, W) of task ``task``."""
        ...


def check_task(task: object, n_tasks: int, names: tuple[str, ...] = ()) -> int:
    """Return ``task`` as an index in ``[0, n_tasks)``; a name in ``names`` is accepted too.

    Raises:
        UnknownTaskError: ``task`` is neither such an index nor one of ``names``.
    """
    if isinstance(task, str) and task in names:
        return names.index(task)
    if isinstance(task, (int, np.integer)) and not isinstance(task, bool) and 0 <= task < n_tasks:
        return int(task)
    known = f" or one of {list(names)}" if names else ""
    raise UnknownTaskError(f"expected a task index in 0..{n_tasks - 1}{known}, got {task!r}")


def _as_action(a: object) -> NDArray[np.float64] | None:
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    return arr.reshape(-1) if arr.size == ACTION_SIZE else None


def check_action(a: object, what: str = "policy") -> NDArray[np.float64]:
    """Return a policy's action as a finite ``(2,)`` float array.

    Raises:
        PolicyOutputError: It does not hold exactly 2 numbers, or one is NaN or infinite.
    """
    arr = _as_action(a)
    if arr is None:
        shape = getattr(np.asarray(a, dtype=object), "shape", None)
        raise PolicyOutputError(
            f"expected the {what} to return {ACTION_SIZE} numbers (linear acceleration [m/s^2], "
            f"angular velocity [rad/s]), got an output of shape {shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise PolicyOutputError(f"expected a finite {what} action, got {arr.tolist()}")
    return arr


def check_expert_action(a: object) -> NDArray[np.float64]:
    """Return the expert's action as a finite ``(2,)`` float array.

    Raises:
        ExpertError: It does not hold exactly 2 numbers, or one is NaN or infinite.
    """
    arr = _as_action(a)
    if arr is None or not np.all(np.isfinite(arr)):
        got = np.asarray(a, dtype=object)
        shown = arr.tolist() if arr is not None else f"an output of shape {got.shape}"
        raise ExpertError(
            f"expected the expert to return {ACTION_SIZE} finite numbers (linear acceleration "
            f"[m/s^2], angular velocity [rad/s]), got {shown}"
        )
    return arr
