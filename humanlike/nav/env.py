"""The step API: a robot with a depth camera driving in a world, one fixed time step at a time.

::

    from humanlike.nav import NavEnv, generate_world
    env = NavEnv(generate_world(seed=3), seed=0)      # default base, camera, dt = 0.1 s
    obs = env.reset()                                  # random free start (seeded), or pose=
    while not obs.collided and obs.t < 60.0:
        obs = env.step(omega=0.2)                      # [rad/s]; v from the base (0.3 m/s)
    obs.depth, obs.pose, obs.distance                  # (120, 160) float32 [m], (3,), [m]

Each :class:`Observation` carries the depth image seen from the pose *after* the step, the pose,
the time, the total distance, whether this step collided (the base stops at the obstacle and
stays there; the caller decides what to do: :meth:`NavEnv.reset` to a new start, or keep
steering away) and the number of collisions so far. :meth:`NavEnv.free_start` draws collision-
free start poses with a clearance margin; :meth:`NavEnv.reset` with a pose inside an obstacle
raises :class:`~humanlike.nav.exceptions.CollisionError`. The camera's noise uses a generator
seeded from ``seed`` (and the start draws another), so a run is reproducible from the world, the
seed and the commands.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_scalar
from humanlike.exceptions import InvalidInputError
from humanlike.nav.base import DiffDriveBase
from humanlike.nav.camera import DepthCamera
from humanlike.nav.collision import clearance, free_distance
from humanlike.nav.world import World

__all__ = ["NavEnv", "Observation"]


@dataclass
class Observation:
    """What the robot has after a step (or a reset).

    Attributes:
        depth: Depth image [m], float32, shape ``camera.shape``, 0 for missing pixels.
        pose: Pose ``(x, y, yaw)`` [m, m, rad], shape ``(3,)``.
        t: Time since the reset [s].
        distance: Path length since the reset [m].
        collided: Whether the last step hit an obstacle.
        collisions: Collisions since the reset.
        v: Linear speed of the last step [m/s].
        omega: Angular velocity of the last step [rad/s].
        hit: Index of the obstacle the last step hit, -1 if none.
    """

    depth: NDArray[np.float32]
    pose: NDArray[np.float64]
    t: float = 0.0
    distance: float = 0.0
    collided: bool = False
    collisions: int = 0
    v: float = 0.0
    omega: float = 0.0
    hit: int = -1


@dataclass
class NavEnv:
    """A world, a base and a camera, stepped at ``dt`` (module docstring).

    Attributes:
        world: The world.
        base: The differential-drive base.
        camera: The depth camera.
        dt: Time step [s] (10 Hz, a Kinect-and-joystick rate).
        seed: Seed of the camera noise and start draws.
        render: Render a depth image each step (False: ``depth`` is an empty array; faster
            for runs that only need poses).
    """

    world: World
    base: DiffDriveBase = field(default_factory=DiffDriveBase)
    camera: DepthCamera = field(default_factory=DepthCamera)
    dt: float = 0.1
    seed: int = 0
    render: bool = True

    def __post_init__(self) -> None:
        if not self.dt > 0.0:
            raise InvalidInputError(f"Expected dt > 0 [s], got {self.dt!r}")
        self._rng = np.random.default_rng([int(self.seed), 1])
        self._start_rng = np.random.default_rng([int(self.seed), 2])
        self.obs: Observation | None = None

    def _depth(self, pose: NDArray[np.float64]) -> NDArray[np.float32]:
        if not self.render:
            return np.zeros((0, 0), dtype=np.float32)
        return self.camera.render(self.world, pose, self._rng)

    def free_start(
        self, margin: float = 0.3, ahead: float = 1.0, rng: np.random.Generator | None = None
    ) -> NDArray[np.float64]:
        """A random pose whose footprint is at least ``margin`` [m] clear of every obstacle and
        that can drive ``ahead`` [m] straight on (so that the first steps are not a forced
        collision).
        """
        rng = self._start_rng if rng is None else rng
        W, H = self.world.size
        obs, r, h = self.world.obstacles, self.base.radius, self.base.height
        for _ in range(10000):
            x, y, yaw = rng.uniform(0.0, W), rng.uniform(0.0, H), rng.uniform(-np.pi, np.pi)
            if clearance(obs, x, y, h) >= r + margin and (
                ahead <= 0.0 or free_distance(obs, x, y, yaw, r, h, ahead) >= ahead
            ):
                return np.array([x, y, yaw])
        raise InvalidInputError(
            f"Expected a world with free space of clearance {margin} m, found none"
        )

    def copy(self) -> NavEnv:
        """An independent copy in the same state (the same observation and the same state of the
        camera-noise and start generators), sharing the world, base and camera, which stepping
        does not change: stepping the copy leaves this environment as it was (what-if replays).
        """
        out = copy.copy(self)
        out._rng = copy.deepcopy(self._rng)
        out._start_rng = copy.deepcopy(self._start_rng)
        return out

    def reset(self, pose: ArrayLike | None = None) -> Observation:
        """Put the robot at ``pose`` (None: :meth:`free_start`); return the first observation.

        Raises:
            CollisionError: The pose puts the footprint inside an obstacle or off the floor.
        """
        p = self.free_start() if pose is None else self.base.check_start(self.world, pose)
        self.obs = Observation(self._depth(p), p)
        return self.obs

    def step(self, omega: float, v: float | None = None) -> Observation:
        """Drive one step of ``dt`` with ``omega`` [rad/s] (and ``v`` [m/s] if the base has no
        constant speed); return the new observation.
        """
        if self.obs is None:
            raise InvalidInputError("Expected reset() before step(), got step() first")
        omega = check_scalar(omega, "omega", "[rad/s]")
        r = self.base.step(self.world, self.obs.pose, omega, self.dt, v)
        o = self.obs
        self.obs = Observation(
            self._depth(r.pose),
            r.pose,
            t=o.t + self.dt,
            distance=o.distance + r.distance,
            collided=r.collided,
            collisions=o.collisions + int(r.collided),
            v=r.v,
            omega=r.omega,
            hit=r.hit,
        )
        return self.obs
