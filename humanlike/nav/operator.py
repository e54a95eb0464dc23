"""A human-like joystick operator: the expert that steers the robot and labels the depth images.

The operator is the person walking behind the robot. Exploring (the paper's experiment), it
steers by the free space it sees in front of the robot, with a habitual side where ways part;
following a route (the imitation tasks), it knows the floor plan. Either way it looks around
the robot, so its decisions use a little more than the camera shows, as the paper's human did
("human beings are able to foresee this").

**What it wants** (:meth:`HumanOperator.intent`, noise-free, deterministic given its state).
It decides *where to head* in one of two ways, then *looks around* the same way in both:

* **By what it sees** (``route=None`` with ``explore="view"``, the default for exploring; the
  paper's setting: a person exploring an unknown floor at constant speed, steering by the
  space in front of the robot). It has no map and no memory: over ``view_rays`` bearings
  ``b_j`` across the view (``view_fov``, the camera's 57 deg by default) it judges how far the
  robot could go straight (``d_j``, the robot's disc slid along the bearing,
  :func:`~humanlike.nav.collision.free_distance`, up to ``view_range``, the camera's 4 m) and
  heads for the centre of the free space, ``want = sum w_j b_j / sum w_j`` with
  ``w_j = (d_j / view_range)^view_power * (1 + side_bias * habit * b_j / (view_fov / 2))``.
  In a corridor this keeps the middle and goes straight on past side openings; where the way
  ahead closes and two ways open (a T or a fork) the ``habit`` side (``+1`` left, ``-1``
  right; a person's habit, by default left) wins; with no way ahead
  (``max d_j < turn_back``: a dead end or a wall just in front) it turns full to the habit
  side. The heading is thus a function of the free space in the robot's view only; the look
  around below adds what a person knows of the robot's sides.
* **By a route on the corridor graph** (``route=[...]``, the node indices to visit in order,
  :func:`route_between` gives a shortest one; or exploring with ``explore="graph"``: at each
  node reached (within ``reach`` metres) the neighbour visited least often so far, never
  straight back unless at a dead end, ties broken by the operator's seeded generator). It
  heads for a lookahead point ``lookahead`` metres ahead on the segment from the previous
  node to the next one (the corridor centre line), capped at the node. This is the expert
  of the imitation tasks (issue 15) and the first version's explorer; its junction choices
  and its memory of visits are not in any image.

*Look around.* For turn rates ``omega`` from ``-omega_full`` to ``omega_full`` (33 values)
the arc the robot would drive at its cruise speed for ``horizon`` seconds is checked
(:func:`~humanlike.nav.collision.arc_free_length`): its free length ``L`` and the smallest
gap ``g`` to the solids along it. The intent is the ``omega`` minimising
``|want - omega / gain| + block_weight * (max L - L) + clear_weight * max(0, want_gap - g)``:
turn toward where it wants to head, never into an arc that hits something within the
horizon, keep ``want_gap`` from walls and furniture.

**How a person moves the stick** (:meth:`HumanOperator.act`, stateful, seeded; all times [s]):

* *reaction delay*: the stick follows the intent of ``delay`` seconds ago (drawn per operator
  from ``delay_range``);
* *smoothing*: a first-order lag of time constant ``smoothing`` toward it;
* *over-steer*: when the (delayed) intent starts a turn (its magnitude crosses ``0.5`` of
  full), it is boosted by a factor ``1 + U(overshoot)`` that decays with ``overshoot_decay``;
* *hesitation*: with a rate of ``hesitation_rate`` per second the stick is held where it is for
  ``U(hesitation_s)`` seconds (a person unsure at a junction), but only while the way straight
  ahead is free for ``calm_ahead`` metres (nobody hesitates just before a wall);
* *tremor*: Gaussian noise of ``tremor`` (in stick units) each sample.

The stick value ``axis`` in ``[-1, 1]`` (positive left) drives the robot continuously,
``omega = axis * omega_full``, the way the paper's robot was driven.

**Five classes, as from a joystick log** (:func:`discretise`). A ``sensor_msgs/Joy`` log
stores each axis as a float made from the pad's 16-bit reading, after the driver's dead zone.
:func:`discretise` replays that (16-bit quantisation, dead zone ``0.05`` rescaled as the ROS
joy driver does) and maps the value to the nearest preset of
:data:`OMEGA_PRESETS` ``= omega_full * (-1, -0.5, 0, 0.5, 1)``: class 0 full right, 1 half
right, 2 straight, 3 half left, 4 full left (the paper's order); i.e. the thresholds are
``|axis| = 0.25`` and ``0.75``.

**Expert interface** (for imitation): ``op = HumanOperator(world, seed=0)``, ``op.reset(pose)``,
then per step ``cmd = op(obs)`` (or ``op.act(pose)``) returns a :class:`JoystickCommand`
``(axis, omega, label)``; ``op.intent(pose)`` is the noise-free steering a DAgger-style
labeller can query for any state (it advances the route when a node is reached; use
``op.copy()`` to query without changing the operator).
"""

from __future__ import annotations

import copy
import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_vector
from humanlike.exceptions import InvalidInputError
from humanlike.nav.base import DiffDriveBase
from humanlike.nav.collision import arc_free_length, free_distance
from humanlike.nav.world import World

__all__ = [
    "OMEGA_FULL",
    "OMEGA_PRESETS",
    "CLASS_NAMES",
    "JoystickCommand",
    "OperatorConfig",
    "EXPLORE_MODES",
    "HumanOperator",
    "discretise",
    "joy_log_value",
    "route_between",
]

OMEGA_FULL = 0.8
"""Angular velocity of a full turn [rad/s] (our choice; the paper does not give its presets)."""
OMEGA_PRESETS = np.array([-1.0, -0.5, 0.0, 0.5, 1.0]) * OMEGA_FULL
"""The paper's Omega* = (w0, w1, 0, w3, w4) [rad/s]: full right ... full left (left positive)."""
CLASS_NAMES = ("full right", "half right", "straight", "half left", "full left")
_DEADZONE = 0.05
EXPLORE_MODES = ("view", "graph")
"""How the operator explores without a route (:class:`OperatorConfig` ``explore``)."""


class JoystickCommand(NamedTuple):
    """One joystick sample.

    Attributes:
        axis: Stick value in ``[-1, 1]``, positive left.
        omega: Angular velocity it commands [rad/s] (``axis * omega_full``).
        label: Its class 0-4 (:func:`discretise`).
    """

    axis: float
    omega: float
    label: int


def joy_log_value(axis: float | NDArray) -> NDArray[np.float64]:
    """The value a ``sensor_msgs/Joy`` log stores for the stick at ``axis``: 16-bit reading,
    then the ROS joy driver's dead zone (``|a| < 0.05`` -> 0, the rest rescaled to ``[0, 1]``).
    """
    a = np.clip(np.asarray(axis, dtype=float), -1.0, 1.0)
    raw = np.round(a * 32767.0) / 32767.0
    mag = np.where(np.abs(raw) < _DEADZONE, 0.0, (np.abs(raw) - _DEADZONE) / (1.0 - _DEADZONE))
    return np.sign(raw) * np.minimum(mag, 1.0)


def discretise(axis: float | NDArray) -> NDArray[np.int64]:
    """Class 0-4 of stick values as the paper's log would give (module docstring).

    Args:
        axis: Stick value(s) in ``[-1, 1]``, positive left.

    Returns:
        Classes, shape of ``axis``: nearest preset of ``(-1, -0.5, 0, 0.5, 1)`` to the logged
        value (ties toward the smaller turn).
    """
    a = np.asarray(axis, dtype=float)
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"Expected finite stick values, got {a[~np.isfinite(a)][:3]}")
    v = joy_log_value(a)
    mag = np.abs(v)
    k = np.where(mag <= 0.25, 0, np.where(mag <= 0.75, 1, 2))
    return np.where(v >= 0, 2 + k, 2 - k).astype(np.int64)


def route_between(world: World, start: int, goal: int) -> list[int]:
    """A shortest route of graph nodes from ``start`` to ``goal`` (breadth first; fewest
    corridors, ties by node index).
    """
    n = len(world.nodes)
    if not (0 <= start < n and 0 <= goal < n):
        raise InvalidInputError(f"Expected node indices in [0, {n}), got {start}, {goal}")
    prev = {start: -1}
    queue = deque([start])
    while queue:
        i = queue.popleft()
        if i == goal:
            break
        for j in world.neighbours(i):
            if j not in prev:
                prev[j] = i
                queue.append(j)
    if goal not in prev:
        raise InvalidInputError(f"Expected node {goal} to be reachable from node {start}")
    out = [goal]
    while out[-1] != start:
        out.append(prev[out[-1]])
    return out[::-1]


@dataclass(frozen=True)
class OperatorConfig:
    """Parameters of the operator (meanings in the module docstring; times [s], lengths [m]).

    Attributes:
        omega_full: Angular velocity of a full stick [rad/s].
        reach: Distance at which a node counts as reached [m].
        lookahead: Lookahead along the corridor centre line [m].
        horizon: Look-ahead time of the arcs [s].
        want_gap: Gap to the solids the operator keeps where it can [m].
        block_weight: Weight of the blocked part of an arc [rad/m].
        clear_weight: Weight of a gap below ``want_gap`` [rad/m].
        gain: Turn rate per heading error [1/s].
        delay_range: Reaction delay drawn from this range [s].
        smoothing: Time constant of the stick lag [s].
        overshoot: Range of the over-steer boost at a turn onset (fraction).
        overshoot_decay: Time constant of its decay [s].
        hesitation_rate: Hesitations per second.
        hesitation_s: Range of a hesitation's length [s].
        calm_ahead: A hesitation starts only with this much free way straight ahead [m].
        tremor: Standard deviation of the stick noise (stick units).
        human: False gives the plain intent (no delay, lag, over-steer, hesitation, tremor).
        explore: How it explores without a route: ``"view"`` (by the free space it sees) or
            ``"graph"`` (least-visited next node of the corridor graph).
        view_fov: Width of the view it judges the free space in [rad].
        view_range: How far it judges the free space [m].
        view_rays: Bearings across the view.
        view_power: Exponent of the free distance in the bearings' weights.
        habit: The habitual side, ``+1`` left or ``-1`` right.
        side_bias: Strength of the habit in the weights (0: none).
        turn_back: With less free way than this in every bearing it turns full to the habit
            side [m].
        urgent_ahead: Nearer than this, the free way straight ahead scales the heading up by
            ``urgent_ahead / d_ahead`` (the closer the wall, the harder it turns) [m].
    """

    omega_full: float = OMEGA_FULL
    reach: float = 0.6
    lookahead: float = 1.0
    horizon: float = 4.0
    want_gap: float = 0.2
    block_weight: float = 2.0
    clear_weight: float = 6.0
    gain: float = 1.6
    delay_range: tuple[float, float] = (0.2, 0.4)
    smoothing: float = 0.25
    overshoot: tuple[float, float] = (0.2, 0.4)
    overshoot_decay: float = 1.0
    hesitation_rate: float = 0.1
    hesitation_s: tuple[float, float] = (0.3, 0.8)
    calm_ahead: float = 1.0
    tremor: float = 0.03
    human: bool = True
    explore: str = "view"
    view_fov: float = math.radians(57.0)
    view_range: float = 4.0
    view_rays: int = 33
    view_power: float = 2.0
    habit: float = 1.0
    side_bias: float = 0.5
    turn_back: float = 1.0
    urgent_ahead: float = 2.0

    def __post_init__(self) -> None:
        if self.explore not in EXPLORE_MODES:
            raise InvalidInputError(f"Expected explore in {EXPLORE_MODES}, got {self.explore!r}")
        if self.habit not in (-1.0, 1.0):
            raise InvalidInputError(f"Expected habit +1 (left) or -1 (right), got {self.habit!r}")
        if not (0.0 < self.view_fov < 2.0 * math.pi and self.view_range > 0.0):
            raise InvalidInputError(
                "Expected 0 < view_fov < 2 pi [rad] and view_range > 0 [m], got "
                f"{self.view_fov}, {self.view_range}"
            )
        if int(self.view_rays) < 2 or not 0.0 <= self.side_bias < 1.0:
            raise InvalidInputError(
                "Expected view_rays >= 2 and side_bias in [0, 1), got "
                f"{self.view_rays}, {self.side_bias}"
            )


_N_ARCS = 33


class HumanOperator:
    """The human-like joystick operator (module docstring).

    Args:
        world: The world (the operator knows its plan).
        base: The robot's base (radius and height for the look-around).
        route: Node indices to visit in order, or None to explore.
        config: Parameters.
        seed: Seed of the operator's choices and its human variability.
        dt: Joystick sample period [s] (the environment's step).
    """

    def __init__(
        self,
        world: World,
        base: DiffDriveBase | None = None,
        route: list[int] | None = None,
        config: OperatorConfig | None = None,
        seed: int = 0,
        dt: float = 0.1,
    ) -> None:
        if not dt > 0.0:
            raise InvalidInputError(f"Expected dt > 0 [s], got {dt!r}")
        if len(world.nodes) == 0:
            raise InvalidInputError("Expected a world with a corridor graph (nodes), got none")
        if route is not None and (
            len(route) == 0 or any(not 0 <= int(i) < len(world.nodes) for i in route)
        ):
            raise InvalidInputError(
                f"Expected a route of node indices in [0, {len(world.nodes)}), got {route!r}"
            )
        self.world = world
        self.base = base or DiffDriveBase()
        self.config = config or OperatorConfig()
        self.route = None if route is None else [int(i) for i in route]
        self.seed = int(seed)
        self.dt = float(dt)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, pose: ArrayLike | None = None) -> None:
        """Start again (route from its first node, stick centred, fresh seeded variability).

        With ``pose`` given and no route, the first target is the node nearest to it.
        """
        self._rng = np.random.default_rng([self.seed, 7])
        c = self.config
        self.delay = float(self._rng.uniform(*c.delay_range)) if c.human else 0.0
        n_delay = int(round(self.delay / self.dt))
        self._buffer: deque[float] = deque([0.0] * (n_delay + 1), maxlen=n_delay + 1)
        self.axis = 0.0
        self._boost = 0.0
        self._hold = 0.0
        self._prev_mag = 0.0
        self.visits = np.zeros(len(self.world.nodes), dtype=np.int64)
        self.done = False
        self.last_intent = 0.0  # the intent [rad/s] of the last act()
        self.last_want = 0.0  # where the last intent() wanted to head [rad]
        self._last_free = np.inf
        if self.route is not None:
            self._k = 0
            self._prev_node = self.route[0]
            self._next_node = self.route[0]
        else:
            start = 0 if pose is None else self.world.nearest_node(check_vector(pose, 3, "pose"))
            self._prev_node = start
            self._next_node = start

    def copy(self) -> HumanOperator:
        """An independent copy (same state, same generator state)."""
        return copy.deepcopy(self)

    @property
    def target_node(self) -> int:
        """The node the operator is heading for."""
        return self._next_node

    def _advance(self, xy: NDArray[np.float64]) -> None:
        nodes = self.world.nodes
        while np.linalg.norm(nodes[self._next_node] - xy) < self.config.reach:
            self.visits[self._next_node] += 1
            here = self._next_node
            if self.route is not None:
                if self._k + 1 >= len(self.route):
                    self.done = True
                    return
                self._k += 1
                self._prev_node, self._next_node = here, self.route[self._k]
                continue
            options = [j for j in self.world.neighbours(here) if j != self._prev_node]
            if not options:
                options = self.world.neighbours(here) or [here]
            least = min(self.visits[j] for j in options)
            best = [j for j in options if self.visits[j] == least]
            self._prev_node = here
            self._next_node = int(best[int(self._rng.integers(len(best)))])
            if self._next_node == here:
                return

    def _lookahead_point(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        a, b = self.world.nodes[self._prev_node], self.world.nodes[self._next_node]
        seg = b - a
        L = float(np.linalg.norm(seg))
        if L < 1e-9:
            return b
        u = seg / L
        s = float(np.clip(np.dot(xy - a, u), 0.0, L))
        return a + u * min(L, s + self.config.lookahead)

    def look_around(self, pose: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
        """The candidate turn rates [rad/s], their arcs' free lengths [m] and gaps [m]."""
        c, b = self.config, self.base
        v = b.constant_speed if b.constant_speed is not None else 0.3
        omegas = np.linspace(-c.omega_full, c.omega_full, _N_ARCS)
        L = np.empty(_N_ARCS)
        g = np.empty(_N_ARCS)
        for i, w in enumerate(omegas):
            L[i], g[i] = arc_free_length(
                self.world.obstacles,
                float(pose[0]),
                float(pose[1]),
                float(pose[2]),
                v,
                float(w),
                c.horizon,
                0.05,
                b.radius,
                b.height,
            )
        return omegas, L, g

    @property
    def by_view(self) -> bool:
        """True when it steers by what it sees (exploring with ``explore="view"``)."""
        return self.route is None and self.config.explore == "view"

    def view_free(self, pose: ArrayLike) -> tuple[NDArray, NDArray]:
        """The bearings across the view [rad] (positive left, relative to the heading) and the
        free distance along each [m] (module docstring), shapes ``(view_rays,)``.
        """
        p = check_vector(pose, 3, "pose", "[m, m, rad]")
        c, b = self.config, self.base
        half = 0.5 * c.view_fov
        bearings = np.linspace(-half, half, int(c.view_rays))
        d = np.array(
            [
                free_distance(
                    self.world.obstacles,
                    float(p[0]),
                    float(p[1]),
                    float(p[2] + a),
                    b.radius,
                    b.height,
                    c.view_range,
                )
                for a in bearings
            ]
        )
        return bearings, d

    def view_heading(self, pose: ArrayLike) -> float:
        """Where it heads by what it sees [rad, relative to the heading, positive left]: the
        weighted centre of the free space, or a full turn to the habit side when no way is
        open (module docstring).
        """
        c = self.config
        bearings, d = self.view_free(pose)
        if float(np.max(d)) < c.turn_back:
            return c.habit * c.omega_full * c.gain  # beyond any arc: a full turn
        half = 0.5 * c.view_fov
        w = (d / c.view_range) ** c.view_power * (1.0 + c.side_bias * c.habit * bearings / half)
        ahead = float(d[len(d) // 2])
        urgency = max(1.0, c.urgent_ahead / max(ahead, 1e-3))
        return urgency * float(np.sum(w * bearings) / np.sum(w))

    def intent(self, pose: ArrayLike) -> float:
        """The noise-free angular velocity the operator wants at ``pose`` [rad/s]."""
        p = check_vector(pose, 3, "pose", "[m, m, rad]")
        c = self.config
        if self.by_view:
            want = self.view_heading(p)
        else:
            self._advance(p[:2])
            if self.done:
                return 0.0
            target = self._lookahead_point(p[:2])
            want = math.atan2(target[1] - p[1], target[0] - p[0]) - p[2]
            want = math.atan2(math.sin(want), math.cos(want))
        self.last_want = want
        omegas, L, g = self.look_around(p)
        self._last_free = float(L[_N_ARCS // 2])
        cost = (
            np.abs(want - omegas / c.gain)
            + c.block_weight * (np.max(L) - L)
            + c.clear_weight * np.maximum(0.0, c.want_gap - g)
        )
        return float(omegas[int(np.argmin(cost))])

    def act(self, pose: ArrayLike) -> JoystickCommand:
        """One joystick sample at ``pose`` (advances the operator's state by ``dt``)."""
        c = self.config
        self.last_intent = self.intent(pose)
        target = self.last_intent / c.omega_full
        # how open the way ahead is (free length of the straight arc, of the last intent)
        ahead = self._last_free
        if not c.human:
            self.axis = target
        else:
            self._buffer.append(target)
            delayed = self._buffer[0]
            mag = abs(delayed)
            if mag >= 0.5 > self._prev_mag:  # a turn starts: over-steer
                self._boost = float(self._rng.uniform(*c.overshoot))
            self._prev_mag = mag
            self._boost *= math.exp(-self.dt / c.overshoot_decay)
            delayed *= 1.0 + self._boost
            if self._hold > 0.0:
                self._hold -= self.dt
            elif self._rng.random() < c.hesitation_rate * self.dt and ahead >= c.calm_ahead:
                self._hold = float(self._rng.uniform(*c.hesitation_s))
            else:
                self.axis += (1.0 - math.exp(-self.dt / c.smoothing)) * (delayed - self.axis)
            self.axis += c.tremor * float(self._rng.standard_normal())
        self.axis = float(np.clip(self.axis, -1.0, 1.0))
        return JoystickCommand(self.axis, self.axis * c.omega_full, int(discretise(self.axis)))

    def __call__(self, obs: object) -> JoystickCommand:
        """:meth:`act` at ``obs.pose`` (an :class:`~humanlike.nav.env.Observation`)."""
        return self.act(obs.pose)  # type: ignore[attr-defined]
