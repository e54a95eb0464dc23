"""A toy multi-task world for tests and quick checks: a straight corridor, a point robot.

The robot starts at ``x = 0`` with a random lateral offset ``y`` and heading, and must reach
``x = length`` without touching the walls at ``|y - centre_k| = half_width`` (task ``k`` shifts
the corridor's centre line by ``centre_k``, so tasks need different actions for the same image
when the image does not show the task). Unicycle kinematics: ``v += a dt`` (clipped to
``[0, v_max]``), ``heading += w dt``, ``x += v cos(heading) dt``, ``y += v sin(heading) dt``.

The observation is a ``(1, 8, 8)`` image: row 0 holds the lateral offset from the corridor's
centre, row 1 the heading, row 2 the speed, each as a bright pixel at the value's position on
the row (a deliberately easy image); :func:`toy_expert` steers back to the centre line at
``v_ref``. Everything is seeded; no file is read.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from humanlike.nav.imitation.protocol import StepInfo, check_task

__all__ = ["ToyCorridor", "toy_expert"]


class ToyCorridor:
    """The toy world (module docstring); an :class:`~.protocol.ImitationEnv`.

    Args:
        centres: Centre line ``y`` of each task's corridor [m] (their number is the task count).
        half_width: Half width of the corridor [m].
        length: Distance to the goal [m].
        time_limit: Episode time limit [s].
        dt: Step [s].
        v_max: Top speed [m/s].
    """

    def __init__(
        self,
        centres: tuple[float, ...] = (0.0, 0.3),
        half_width: float = 1.0,
        length: float = 6.0,
        time_limit: float = 12.0,
        dt: float = 0.2,
        v_max: float = 1.0,
    ) -> None:
        self.centres = tuple(float(c) for c in centres)
        self.task_names = tuple(f"toy{k}" for k in range(len(self.centres)))
        self.obs_shape = (1, 8, 8)
        self.dt = float(dt)
        self.half_width, self.length, self.time_limit, self.v_max = (
            half_width,
            length,
            time_limit,
            v_max,
        )
        self.action_scale = (1.0, 1.0)
        self.near_miss_distance = 0.2
        self.task = 0
        self.state = np.zeros(4)  # x, y, heading, v
        self.time = 0.0

    def describe(self) -> dict:
        """The parameters, for the collection's configuration check."""
        return {"toy": list(self.centres), "half_width": self.half_width, "length": self.length}

    def reset(self, task: int, seed: int) -> NDArray[np.float32]:
        """Start task ``task`` with the offset and heading drawn from ``seed``."""
        self.task = check_task(task, len(self.centres), self.task_names)
        rng = np.random.default_rng(seed)
        y = self.centres[self.task] + rng.uniform(-0.5, 0.5) * self.half_width
        self.state = np.array([0.0, y, rng.uniform(-0.4, 0.4), 0.5])
        self.time = 0.0
        return self.observation()

    def _offset(self, y: float) -> float:
        return y - self.centres[self.task]

    def observation(self) -> NDArray[np.float32]:
        """The current ``(1, 8, 8)`` image."""
        img = np.zeros((1, 8, 8), dtype=np.float32)
        x, y, h, v = self.state
        for row, val, lo, hi in (
            (0, self._offset(y), -1.0, 1.0),
            (1, h, -1.0, 1.0),
            (2, v, 0.0, 1.0),
        ):
            col = int(np.clip((val - lo) / (hi - lo) * 7.999, 0, 7))
            img[0, row, col] = 1.0
        return img

    def _advance(self, s: NDArray, a: NDArray) -> NDArray:
        x, y, h, v = s
        v = float(np.clip(v + a[0] * self.dt, 0.0, self.v_max))
        h = h + float(a[1]) * self.dt
        return np.array([x + v * math.cos(h) * self.dt, y + v * math.sin(h) * self.dt, h, v])

    def clearance(self, s: NDArray | None = None) -> float:
        """Distance to the nearer wall [m]."""
        s = self.state if s is None else s
        return self.half_width - abs(self._offset(float(s[1])))

    def step(self, action: NDArray[np.float64]) -> tuple[NDArray[np.float32], StepInfo]:
        """Apply ``action`` (a [m/s^2], w [rad/s]) for ``dt``."""
        self.state = self._advance(self.state, np.asarray(action, dtype=float))
        self.time += self.dt
        c = self.clearance()
        info = StepInfo(
            collided=c <= 0.0,
            near_miss=0.0 < c < self.near_miss_distance,
            success=c > 0.0 and self.state[0] >= self.length,
            timeout=self.time >= self.time_limit - 1e-9,
            clearance=c,
            time=self.time,
            progress=float(np.clip(self.state[0] / self.length, 0.0, 1.0)),
        )
        return self.observation(), info

    def danger(self, action: NDArray[np.float64], horizon: float) -> bool:
        """Whether holding ``action`` for ``horizon`` [s] hits a wall."""
        s = self.state.copy()
        for _ in range(max(1, int(round(horizon / self.dt)))):
            s = self._advance(s, np.asarray(action, dtype=float))
            if self.clearance(s) <= 0.0:
                return True
        return False

    def pose(self) -> NDArray[np.float64]:
        """``(x, y, heading)``."""
        return self.state[:3].copy()


def toy_expert(env: ToyCorridor, v_ref: float = 0.8) -> NDArray[np.float64]:
    """Steer back to the task's centre line at ``v_ref`` [m/s] (a PD law)."""
    x, y, h, v = env.state
    e = env._offset(float(y))
    return np.array([2.0 * (v_ref - v), float(np.clip(-1.5 * e - 2.0 * h, -1.5, 1.5))])
