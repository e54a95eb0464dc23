"""The four navigation tasks of seeds/004 in the indoor world, and the environment that runs them.

The paper's car had four sub-tasks (its Table 4.1): traverse a hallway, go to a classroom,
traverse a classroom, go to the hallway. Here, on the worlds of :func:`humanlike.nav.generate_world`
(corridors 1.6 m wide between junction nodes 3.2 m apart, furnished 4.8 m rooms):

====================  ==========================================================  ===========
task                  start and success condition                                 time limit
====================  ==========================================================  ===========
traverse-corridor     at a corridor node, facing along a corridor; follow it for  3 s per m
                      three junctions, going straight where it can, else left,    of route
                      else right (a rule the images can show); success within     + 10 s
                      0.6 m of the last node
to-room               on a corridor 1-2.5 m before a junction with a room door,   30 s
                      facing it; turn through the door and reach the room's node
                      behind it (0.8 m inside) within 0.6 m
traverse-room         in one corner of a room (a room node), facing the opposite  40 s
                      corner; cross the furnished room to within 0.6 m of it
to-corridor           in the middle of a room, facing a door; leave through it    35 s
                      and reach the corridor node beyond within 0.6 m
====================  ==========================================================  ===========

Every episode fails on the first collision (the paper's classroom tasks allowed a second
chance; we do not) or at its time limit. Starts are drawn with a random offset and heading, and
rejected where the base's footprint is within 0.15 m of a solid.

**Worlds.** A :class:`TaskEnv` of ``split="train"`` draws its worlds from generator seeds
``0 .. n_worlds-1``, one of ``split="test"`` from ``TEST_SEED_OFFSET + 0 .. n_worlds-1``: test
worlds are never trained on (their layouts, furniture and clutter differ). Each episode also
draws the camera's noise scale (0.5-1.5 of the Kinect model) and missing-pixel fraction
(0.5-3 %): the depth-noise variation (the paper's lighting variation has no depth counterpart).

**Dynamics.** The action ``(a, w)`` (:mod:`~.protocol`): ``v <- clip(v + a dt, 0, v_max)``
with ``a`` clipped to ``+-a_max``, ``w`` clipped to ``+-w_max``, then one step of the
differential-drive base of :mod:`humanlike.nav.base` (wheel limits, sub-stepped collision).
The base starts at 0.2 m/s.

**Observation**: the depth image of :class:`humanlike.nav.DepthCamera` (``width x height`` px),
mapped by :func:`depth_to_input` to ``(1, H, W)`` in [0, 1]: near is bright, a missing pixel 0.
With ``speed_input=True`` a second channel, constant, holds the forward speed ``v / v_max``
(the odometer: the action is an acceleration, and the image alone does not show the speed it
acts on; docs/imitation.md, "Why DAgger fell below BC").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from humanlike.exceptions import InvalidInputError
from humanlike.nav.base import DiffDriveBase
from humanlike.nav.camera import DepthCamera
from humanlike.nav.collision import clearance, first_hit
from humanlike.nav.imitation.protocol import StepInfo, check_action, check_task
from humanlike.nav.world import World, generate_world

__all__ = [
    "TASKS",
    "TEST_SEED_OFFSET",
    "EpisodeSpec",
    "TaskEnv",
    "depth_to_input",
    "sample_episode",
    "room_nodes",
]

TASKS = ("traverse-corridor", "to-room", "traverse-room", "to-corridor")
"""The task names, by index."""
TEST_SEED_OFFSET = 100_000
"""Generator seeds of test worlds start here (training worlds: 0, 1, ...)."""
_GOAL_RADIUS = 0.6  # [m]
_START_CLEARANCE = 0.15  # [m], between the footprint and the nearest solid


def depth_to_input(
    depth: NDArray[np.float32], min_range: float, max_range: float
) -> NDArray[np.float32]:
    """Depth [m] ``(H, W)`` (0: missing) to the network input ``(1, H, W)`` in [0, 1], near bright.

    ``x = (max_range - d) / (max_range - min_range)`` clipped to [0, 1] for a valid pixel,
    0 for a missing one (the camera reports no depth there, as it does beyond its range).
    """
    d = np.asarray(depth, dtype=np.float32)
    x = np.clip((max_range - d) / (max_range - min_range), 0.0, 1.0)
    return np.where(d > 0.0, x, 0.0).astype(np.float32)[None]


def room_nodes(world: World) -> list[list[int]]:
    """The node indices inside each room (one list per room of ``world.rooms``)."""
    out = []
    for xmin, ymin, xmax, ymax in world.rooms:
        inside = (
            (world.nodes[:, 0] > xmin)
            & (world.nodes[:, 0] < xmax)
            & (world.nodes[:, 1] > ymin)
            & (world.nodes[:, 1] < ymax)
        )
        out.append([int(i) for i in np.flatnonzero(inside)])
    return out


@dataclass(frozen=True)
class EpisodeSpec:
    """One drawn episode of a task.

    Attributes:
        task: Task index in :data:`TASKS`.
        world_seed: Generator seed of the world.
        start: Start pose ``(x [m], y [m], yaw [rad])``.
        route: Node indices the expert follows (the last is the goal).
        time_limit: Time limit [s].
    """

    task: int
    world_seed: int
    start: tuple[float, float, float]
    route: tuple[int, ...]
    time_limit: float

    @property
    def goal_node(self) -> int:
        """The goal node (the route's last)."""
        return self.route[-1]


def _heading(a: NDArray, b: NDArray) -> float:
    return math.atan2(float(b[1] - a[1]), float(b[0] - a[0]))


def _free(world: World, base: DiffDriveBase, x: float, y: float) -> bool:
    if not (0.0 < x < world.size[0] and 0.0 < y < world.size[1]):
        return False
    return clearance(world.obstacles, x, y, base.height) >= base.radius + _START_CLEARANCE


def _corridor_route(world: World, s: int, n1: int, in_room: set[int], hops: int) -> list[int]:
    """From ``s`` over ``n1``: straight where possible, else left, else right (no room nodes)."""
    route = [s, n1]
    while len(route) < hops + 1:
        prev, cur = world.nodes[route[-2]], world.nodes[route[-1]]
        d = cur - prev
        d = d / np.linalg.norm(d)
        options = {}
        for j in world.neighbours(route[-1]):
            if j in in_room or j in route:
                continue
            e = world.nodes[j] - cur
            e = e / np.linalg.norm(e)
            cross = d[0] * e[1] - d[1] * e[0]
            if np.dot(d, e) > 0.9:
                options["straight"] = j
            elif cross > 0.9:
                options["left"] = j
            elif cross < -0.9:
                options["right"] = j
        for k in ("straight", "left", "right"):
            if k in options:
                route.append(options[k])
                break
        else:
            break
    return route


def sample_episode(
    world: World, task: int, rng: np.random.Generator, base: DiffDriveBase
) -> EpisodeSpec | None:
    """Draw a start and route of ``task`` in ``world`` (module docstring); None if it has none."""
    nodes = world.nodes
    rooms = room_nodes(world)
    in_room = {i for r in rooms for i in r}
    outside = [i for i in range(len(nodes)) if i not in in_room]
    doors = [(o, r) for r in in_room for o in world.neighbours(r) if o not in in_room]
    for _ in range(30):
        if task == 0:
            cands = [(s, n) for s in outside for n in world.neighbours(s) if n not in in_room]
            if not cands:
                return None
            s, n1 = cands[int(rng.integers(len(cands)))]
            route = _corridor_route(world, s, n1, in_room, 3)
            if len(route) < 3:
                continue
            yaw = _heading(nodes[s], nodes[n1])
            u = np.array([math.cos(yaw), math.sin(yaw)])
            xy = (
                nodes[s]
                + u * rng.uniform(0.0, 0.6)
                + np.array([-u[1], u[0]]) * rng.uniform(-0.2, 0.2)
            )
            length = sum(
                float(np.linalg.norm(nodes[b] - nodes[a]))
                for a, b in zip(route, route[1:], strict=False)
            )
            limit = 3.0 * length + 10.0
            route_t = tuple(route[1:])
        elif task == 1:
            before = [(p, o, r) for o, r in doors for p in world.neighbours(o) if p not in in_room]
            if not before:
                return None
            p, o, r = before[int(rng.integers(len(before)))]
            seg = nodes[o] - nodes[p]
            dist = float(np.linalg.norm(seg))
            back = rng.uniform(1.0, min(2.5, dist - 0.2))
            xy = nodes[o] - seg / dist * back
            yaw = _heading(nodes[p], nodes[o])
            limit, route_t = 30.0, (o, r)
        elif task == 2:
            full = [r for r in rooms if len(r) == 4]
            if not full:
                return None
            corners = full[int(rng.integers(len(full)))]
            a = corners[int(rng.integers(4))]
            b = max(corners, key=lambda j: float(np.linalg.norm(nodes[j] - nodes[a])))
            xy = nodes[a] + rng.uniform(-0.3, 0.3, 2)
            yaw = _heading(xy, nodes[b])
            limit, route_t = 40.0, (b,)
        else:
            exits = [
                (r, o)
                for o, r in doors
                if any(q not in in_room for q in world.neighbours(o) if q != r)
            ]
            if not exits:
                return None
            r, o = exits[int(rng.integers(len(exits)))]
            room = next(k for k, rn in enumerate(rooms) if r in rn)
            xmin, ymin, xmax, ymax = world.rooms[room]
            centre = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])
            xy = centre + rng.uniform(-0.5, 0.5, 2)
            yaw = _heading(xy, nodes[r])
            limit, route_t = 35.0, (r, o)
        yaw += float(rng.uniform(-0.3, 0.3))
        if _free(world, base, float(xy[0]), float(xy[1])):
            return EpisodeSpec(
                task, int(world.seed or 0), (float(xy[0]), float(xy[1]), yaw), route_t, limit
            )
    return None


class TaskEnv:
    """The four tasks in generated indoor worlds: an :class:`~.protocol.ImitationEnv`.

    Args:
        split: ``"train"`` or ``"test"`` (disjoint world seeds; module docstring).
        n_worlds: Worlds in the split.
        width: Camera image width [px] (the paper's 160; 80 for the reduced preset).
        height: Camera image height [px].
        dt: Step [s].
        v_max: Top forward speed [m/s].
        a_max: Largest |linear acceleration| [m/s^2].
        w_max: Largest |angular velocity| [rad/s].
        near_miss_distance: A step with the footprint closer than this to a solid is a near
            miss [m].
        speed_input: Add the channel ``v / v_max`` to the observation (module docstring).
    """

    task_names: tuple[str, ...] = TASKS

    def __init__(
        self,
        split: str = "train",
        n_worlds: int = 12,
        width: int = 80,
        height: int = 60,
        dt: float = 0.2,
        v_max: float = 0.5,
        a_max: float = 1.0,
        w_max: float = 1.2,
        near_miss_distance: float = 0.1,
        speed_input: bool = False,
    ) -> None:
        if split not in ("train", "test"):
            raise InvalidInputError(f"expected split 'train' or 'test', got {split!r}")
        if isinstance(n_worlds, bool) or not isinstance(n_worlds, int) or n_worlds < 1:
            raise InvalidInputError(f"expected n_worlds an integer >= 1, got {n_worlds!r}")
        self.split, self.n_worlds = split, n_worlds
        self.camera = DepthCamera(width=width, height=height)
        self.speed_input = bool(speed_input)
        self.obs_shape = (2 if self.speed_input else 1, height, width)
        self.dt = float(dt)
        self.v_max, self.a_max, self.w_max = float(v_max), float(a_max), float(w_max)
        self.near_miss_distance = float(near_miss_distance)
        self.action_scale = (self.a_max, self.w_max)
        self.base = DiffDriveBase(constant_speed=None)
        offset = TEST_SEED_OFFSET if split == "test" else 0
        self.world_seeds = tuple(offset + k for k in range(n_worlds))
        self._worlds: dict[int, World] = {}
        self.episode_id = -1
        self.spec: EpisodeSpec | None = None

    def describe(self) -> dict:
        """The environment's parameters (the collection's configuration check)."""
        return {
            "split": self.split,
            "n_worlds": self.n_worlds,
            "camera": [self.camera.width, self.camera.height],
            "limits": [self.v_max, self.a_max, self.w_max],
            **({"speed_input": True} if self.speed_input else {}),
        }

    def world(self, seed: int) -> World:
        """The world of generator seed ``seed`` (cached)."""
        if seed not in self._worlds:
            self._worlds[seed] = generate_world(seed, room_prob=0.6)
        return self._worlds[seed]

    # ------------------------------------------------------------------ episodes
    def reset(self, task: int, seed: int) -> NDArray[np.float32]:
        """Start an episode of ``task`` drawn from ``seed`` (world, start, camera noise).

        Raises:
            UnknownTaskError: ``task`` is not an index of :data:`TASKS` nor one of its names.
        """
        task = check_task(task, len(TASKS), TASKS)
        rng = np.random.default_rng([int(seed), 11])
        spec = None
        for _ in range(50):
            w = self.world(self.world_seeds[int(rng.integers(self.n_worlds))])
            spec = sample_episode(w, task, rng, self.base)
            if spec is not None:
                break
        if spec is None:
            raise InvalidInputError(
                f"expected the {self.split} worlds to offer the task {TASKS[task]!r}, found no "
                f"start in 50 draws; use more worlds (n_worlds={self.n_worlds})"
            )
        self.spec = spec
        self.task = task
        self._world = self.world(spec.world_seed)
        self._pose = np.array(spec.start, dtype=float)
        self._v = 0.2
        self._t = 0.0
        cam = self.camera
        self._cam = DepthCamera(
            width=cam.width,
            height=cam.height,
            noise=float(rng.uniform(0.5, 1.5)),
            dropout=float(rng.uniform(0.005, 0.03)),
        )
        self._noise = np.random.default_rng([int(seed), 12])
        self._d0 = self._goal_distance()
        self.episode_id += 1
        self.episode_seed = int(seed)
        return self.observation()

    def observation(self) -> NDArray[np.float32]:
        """The current input image ``(1, H, W)``, or ``(2, H, W)`` with the speed channel."""
        depth = self._cam.render(self._world, self._pose, self._noise)
        x = depth_to_input(depth, self._cam.min_range, self._cam.max_range)
        if not self.speed_input:
            return x
        return np.concatenate([x, np.full_like(x, self._v / self.v_max)])

    def _goal_distance(self) -> float:
        assert self.spec is not None
        return float(np.linalg.norm(self._world.nodes[self.spec.goal_node] - self._pose[:2]))

    def clearance(self) -> float:
        """Distance from the footprint to the nearest solid [m] (negative: overlapping)."""
        x, y = float(self._pose[0]), float(self._pose[1])
        return float(clearance(self._world.obstacles, x, y, self.base.height)) - self.base.radius

    def _clip(self, action: NDArray[np.float64]) -> tuple[float, float]:
        a = float(np.clip(action[0], -self.a_max, self.a_max))
        w = float(np.clip(action[1], -self.w_max, self.w_max))
        return a, w

    def step(self, action: NDArray[np.float64]) -> tuple[NDArray[np.float32], StepInfo]:
        """Apply ``action`` ``(a [m/s^2], w [rad/s])`` for one step (module docstring).

        Raises:
            InvalidInputError: ``step`` before ``reset``.
            PolicyOutputError: ``action`` is not 2 finite numbers (checked before the state
                changes, so the episode can go on with a good action).
        """
        if self.spec is None:
            raise InvalidInputError("expected reset() before step(), got step() first")
        a, w = self._clip(check_action(action))
        self._v = float(np.clip(self._v + a * self.dt, 0.0, self.v_max))
        r = self.base.step(self._world, self._pose, w, self.dt, self._v)
        self._pose = r.pose
        self._v = r.v
        self._t += self.dt
        c = self.clearance()
        d = self._goal_distance()
        info = StepInfo(
            collided=bool(r.collided),
            near_miss=(not r.collided) and c < self.near_miss_distance,
            success=(not r.collided) and d < _GOAL_RADIUS,
            timeout=self._t >= self.spec.time_limit - 1e-9,
            clearance=c,
            time=self._t,
            progress=float(np.clip(1.0 - d / max(self._d0, 1e-9), 0.0, 1.0)),
        )
        return self.observation(), info

    def danger(self, action: NDArray[np.float64], horizon: float) -> bool:
        """Whether holding ``action`` for ``horizon`` [s] from now collides (0.05 s sub-steps).

        Raises:
            PolicyOutputError: ``action`` is not 2 finite numbers.
            InvalidInputError: ``horizon`` is not a finite number >= 0.
        """
        a, w = self._clip(check_action(action))
        if not (
            isinstance(horizon, (int, float, np.floating, np.integer))
            and math.isfinite(horizon)
            and horizon >= 0
        ):
            raise InvalidInputError(f"Expected horizon a finite time >= 0 [s], got {horizon!r}")
        x, y, th = (float(v) for v in self._pose)
        v = self._v
        n = max(1, int(math.ceil(horizon / 0.05)))
        h = horizon / n
        obs, rad, hgt = self._world.obstacles, self.base.radius, self.base.height
        for _ in range(n):
            v = min(max(v + a * h, 0.0), self.v_max)
            th += w * h
            x += v * math.cos(th) * h
            y += v * math.sin(th) * h
            if first_hit(obs, x, y, rad, hgt) >= 0:
                return True
        return False

    def pose(self) -> NDArray[np.float64]:
        """``(x, y, yaw)`` of the base [m, m, rad]."""
        return self._pose.copy()

    @property
    def speed(self) -> float:
        """Forward speed [m/s]."""
        return self._v

    @property
    def current_world(self) -> World:
        """The world of the current episode."""
        return self._world
