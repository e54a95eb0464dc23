"""A differential-drive base (TurtleBot 2-like): unicycle kinematics, wheel limits, collision.

State: the pose ``(x [m], y [m], yaw [rad])`` in the world frame, yaw counter-clockwise from +x.
Command: linear speed ``v`` [m/s] and angular velocity ``omega`` [rad/s] (positive turns left,
the paper's sign: "positive values mean turning left"). The command is held for one step of
``dt`` and integrated exactly (an arc of a circle), after both wheel speeds ``v -+ omega w/2``
are clipped to ``max_wheel_speed``. With ``constant_speed`` set (the paper: "we set linear
velocity constant"), ``v`` is always that speed and only ``omega`` is commanded.

Collision: the footprint is a disc of ``radius``, ``height`` tall (:mod:`~.collision`). A step is
cut into sub-steps of at most ``max_substep`` metres of travel (and 0.05 rad of turn); the base
stops at the last sub-step whose footprint is free, and :meth:`DiffDriveBase.step` reports the
collision. Defaults: Kobuki radius 0.177 m, wheel separation 0.23 m, 0.7 m/s wheel limit
(Kobuki data sheet); height 0.5 m with the camera mount and 0.3 m/s cruise speed are our choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_scalar, check_vector
from humanlike.exceptions import InvalidInputError
from humanlike.nav.collision import first_hit
from humanlike.nav.exceptions import CollisionError
from humanlike.nav.world import World

__all__ = ["DiffDriveBase", "BaseStep", "integrate_unicycle"]


class BaseStep(NamedTuple):
    """Result of one :meth:`DiffDriveBase.step`.

    Attributes:
        pose: New pose ``(x, y, yaw)`` [m, m, rad], shape ``(3,)``.
        v: Linear speed actually applied [m/s].
        omega: Angular velocity actually applied [rad/s].
        distance: Path length travelled in the step [m].
        collided: Whether the step was stopped by an obstacle.
        hit: Index of the obstacle hit, -1 if none.
    """

    pose: NDArray[np.float64]
    v: float
    omega: float
    distance: float
    collided: bool
    hit: int


def integrate_unicycle(
    pose: NDArray[np.float64], v: float, omega: float, dt: float
) -> NDArray[np.float64]:
    """Exact pose after driving ``v`` [m/s], ``omega`` [rad/s] for ``dt`` [s] (an arc)."""
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    if abs(omega) < 1e-9:
        return np.array([x + v * dt * math.cos(th), y + v * dt * math.sin(th), th])
    th1 = th + omega * dt
    r = v / omega
    out = np.array(
        [x + r * (math.sin(th1) - math.sin(th)), y - r * (math.cos(th1) - math.cos(th)), th1]
    )
    out[2] = math.atan2(math.sin(th1), math.cos(th1))
    return out


@dataclass(frozen=True)
class DiffDriveBase:
    """Differential-drive base (defaults and conventions: the module docstring).

    Attributes:
        radius: Footprint radius [m].
        height: Height for collisions [m].
        wheel_separation: Distance between the wheels [m].
        max_wheel_speed: Limit of each wheel's ground speed [m/s].
        constant_speed: Linear speed used for every step [m/s], or None to command it.
        max_substep: Longest travel between two collision checks [m].
    """

    radius: float = 0.177
    height: float = 0.5
    wheel_separation: float = 0.23
    max_wheel_speed: float = 0.7
    constant_speed: float | None = 0.3
    max_substep: float = 0.02

    def __post_init__(self) -> None:
        for name in ("radius", "height", "wheel_separation", "max_wheel_speed", "max_substep"):
            if not getattr(self, name) > 0.0:
                raise InvalidInputError(f"Expected {name} > 0, got {getattr(self, name)!r}")
        if self.constant_speed is not None and not self.constant_speed >= 0.0:
            raise InvalidInputError(
                f"Expected constant_speed >= 0 [m/s] or None, got {self.constant_speed!r}"
            )

    @property
    def max_omega(self) -> float:
        """Largest angular velocity the wheels allow at the cruise speed [rad/s]."""
        v = self.constant_speed or 0.0
        return 2.0 * max(self.max_wheel_speed - v, 0.0) / self.wheel_separation

    def collides(self, world: World, pose: ArrayLike) -> int:
        """Index of the obstacle the footprint at ``pose`` overlaps, -1 when free."""
        p = check_vector(pose, 3, "pose", "[m, m, rad]")
        return int(first_hit(world.obstacles, float(p[0]), float(p[1]), self.radius, self.height))

    def check_start(self, world: World, pose: ArrayLike) -> NDArray[np.float64]:
        """The pose, checked: finite, inside the floor, footprint free.

        Raises:
            CollisionError: ``Expected a start pose with a free footprint, got (x, y) inside
                obstacle k (tag)``.
        """
        p = check_vector(pose, 3, "pose", "[m, m, rad]").copy()
        if not (0.0 <= p[0] <= world.size[0] and 0.0 <= p[1] <= world.size[1]):
            raise CollisionError(
                f"Expected a start pose on the floor [0, {world.size[0]:g}] x "
                f"[0, {world.size[1]:g}] m, got ({p[0]:g}, {p[1]:g})"
            )
        k = self.collides(world, p)
        if k >= 0:
            raise CollisionError(
                f"Expected a start pose with a free footprint (radius {self.radius:g} m), got "
                f"({p[0]:g}, {p[1]:g}) inside obstacle {k} ({world.tags[k]})"
            )
        return p

    def clip(self, v: float, omega: float) -> tuple[float, float]:
        """Command after the wheel-speed limits (``v`` kept, ``omega`` reduced first)."""
        v = max(-self.max_wheel_speed, min(self.max_wheel_speed, v))
        w_lim = 2.0 * (self.max_wheel_speed - abs(v)) / self.wheel_separation
        return v, max(-w_lim, min(w_lim, omega))

    def step(
        self,
        world: World,
        pose: NDArray[np.float64],
        omega: float,
        dt: float,
        v: float | None = None,
    ) -> BaseStep:
        """Drive one step of ``dt`` [s] with angular velocity ``omega`` [rad/s].

        Args:
            world: The world.
            pose: Current pose ``(x, y, yaw)`` (trusted: checked by the caller).
            omega: Angular velocity command [rad/s], positive left.
            dt: Step length [s].
            v: Linear speed [m/s]; None uses ``constant_speed``.

        Returns:
            The :class:`BaseStep`.
        """
        omega = check_scalar(omega, "omega", "[rad/s]")
        if v is None:
            if self.constant_speed is None:
                raise InvalidInputError(
                    "Expected a linear speed v [m/s]: this base has no constant_speed"
                )
            v = self.constant_speed
        v = check_scalar(v, "v", "[m/s]")
        v, omega = self.clip(v, omega)
        n = max(1, int(math.ceil(max(abs(v) * dt / self.max_substep, abs(omega) * dt / 0.05))))
        h = dt / n
        p = np.asarray(pose, dtype=float)
        for i in range(n):
            q = integrate_unicycle(p, v, omega, h)
            k = int(first_hit(world.obstacles, float(q[0]), float(q[1]), self.radius, self.height))
            if k >= 0:
                return BaseStep(p, v, omega, abs(v) * h * i, True, k)
            p = q
        return BaseStep(p, v, omega, abs(v) * dt, False, -1)
