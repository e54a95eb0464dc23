"""Indoor worlds: planar floors with vertical obstacles, procedural generation, JSON world files.

A :class:`World` is a floor plan in the plane ``z = 0`` (x, y in metres, z up) between a floor
and a ceiling at ``ceiling`` [m], filled with vertical prisms:

* ``box``: an oriented rectangle (centre, half sizes, yaw [rad]) extruded from ``z0`` to ``z1``;
* ``cylinder``: a disc (centre, radius) extruded from ``z0`` to ``z1``.

Walls are boxes from the floor to the ceiling; furniture is made of the same two solids: a table
is four thin cylinder legs and a box top at 0.70-0.74 m, a chair four thinner legs and a seat at
0.43-0.46 m (it is low enough to hit the robot), bins and pillars are cylinders, cabinets and
crates boxes. The solids are packed in one float64 array, :attr:`World.obstacles`, shape
``(n, 8)``, columns :data:`OBSTACLE_COLUMNS` (``kind`` 0 box, 1 cylinder; ``a, b`` the half
sizes of a box or ``radius, 0`` of a cylinder), the form the compiled renderer and collision
check read.

**Generation** (:func:`generate_world`, seeded: the same arguments give the same world). The
floor is a grid of ``nx x ny`` junction nodes ``cell`` metres apart. A random spanning tree of
the node grid, plus extra edges with probability ``loop_prob``, becomes corridors one
``cell / 2`` wide (so there are junctions of 3 and 4 ways, corners and dead ends); some 2 x 2
blocks of nodes become rooms (``room_prob``) furnished with tables, chairs, boxes and cylinders
kept clear of the doors (1.2 m), of the graph nodes (0.7 m) and of each other (0.8 m: the
robot's width, 0.354 m, and room to turn at constant speed). Corridors get a few
boxes and bins against their walls. The node graph (junction positions and the corridors that
join them) is stored with the world: the operator plans routes on it.

**World file** (``World.save`` / :func:`load_world`), UTF-8 JSON::

    {"format": "humanlike.nav.world", "version": 1,
     "seed": 3,                       # generator seed, or null for a hand-made world
     "size": [19.2, 14.4],            # extent of the floor [m], x and y, from the origin
     "ceiling": 2.6,                  # ceiling height [m]
     "obstacles": [
        {"type": "box", "center": [x, y], "half_size": [hx, hy], "yaw": 0.0,
         "z": [z0, z1], "tag": "wall"},
        {"type": "cylinder", "center": [x, y], "radius": r, "z": [z0, z1], "tag": "table_leg"}],
     "graph": {"nodes": [[x, y], ...], "edges": [[i, j], ...]},
     "rooms": [[xmin, ymin, xmax, ymax], ...]}

Lengths in metres, yaw in radians. ``tag`` is free text (``wall``, ``table_top``, ...). A file
that cannot be read, does not parse, or lacks a field raises
:class:`~humanlike.nav.exceptions.WorldFileError` naming the file and what was wrong.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from humanlike._io import atomic_write_text, check_regular_file
from humanlike.exceptions import InvalidInputError
from humanlike.nav.exceptions import WorldFileError

__all__ = [
    "OBSTACLE_COLUMNS",
    "BOX",
    "CYLINDER",
    "World",
    "generate_world",
    "load_world",
    "WORLD_FORMAT",
]

WORLD_FORMAT = "humanlike.nav.world"
_VERSION = 1
OBSTACLE_COLUMNS = ("kind", "cx", "cy", "a", "b", "yaw", "z0", "z1")
"""Columns of :attr:`World.obstacles` (``a, b``: box half sizes, or cylinder radius and 0)."""
BOX = 0
CYLINDER = 1
_CEILING = 2.6  # [m]
_MAX_SIZE = 1000.0  # [m] the largest floor extent (the coverage grid has 0.2 m cells)
_ROBOT_GAP = 0.8  # furniture is kept this far apart: a constant-speed robot needs room to turn [m]


@dataclass
class World:
    """A floor plan with vertical obstacles (see the module docstring for the conventions).

    Attributes:
        obstacles: The solids, float64, shape ``(n, 8)``, columns :data:`OBSTACLE_COLUMNS`.
        tags: One tag per solid (``"wall"``, ``"table_leg"``, ...), length ``n``.
        size: Extent of the floor ``(x, y)`` [m], from the origin.
        ceiling: Ceiling height [m].
        nodes: Junction positions of the corridor graph [m], shape ``(m, 2)``.
        edges: Corridors between nodes, index pairs, shape ``(k, 2)``.
        rooms: Room rectangles ``(xmin, ymin, xmax, ymax)`` [m], shape ``(r, 4)``.
        seed: The generator seed, or None for a hand-made world.
    """

    obstacles: NDArray[np.float64]
    tags: list[str]
    size: tuple[float, float]
    ceiling: float = _CEILING
    nodes: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))
    edges: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    rooms: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 4)))
    seed: int | None = None

    def __post_init__(self) -> None:
        obs = np.ascontiguousarray(self.obstacles, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] != len(OBSTACLE_COLUMNS):
            raise InvalidInputError(
                f"Expected obstacles to have shape (n, {len(OBSTACLE_COLUMNS)}), got {obs.shape}"
            )
        if not np.all(np.isfinite(obs)):
            raise InvalidInputError("Expected finite obstacle parameters, got NaN/inf")
        if len(self.tags) != len(obs):
            raise InvalidInputError(
                f"Expected one tag per obstacle ({len(obs)}), got {len(self.tags)}"
            )
        self.obstacles = obs
        size = tuple(float(v) for v in self.size)
        if len(size) != 2 or not all(math.isfinite(v) and 0 < v <= _MAX_SIZE for v in size):
            raise InvalidInputError(
                f"Expected size (x, y) of finite positive extents up to {_MAX_SIZE:g} m, got "
                f"{self.size!r}"
            )
        self.size = (size[0], size[1])
        ceiling = float(self.ceiling)
        if not (math.isfinite(ceiling) and ceiling > 0):
            raise InvalidInputError(f"Expected a finite positive ceiling [m], got {self.ceiling!r}")
        self.ceiling = ceiling
        for name, cols in (("nodes", 2), ("edges", 2), ("rooms", 4)):
            a = np.asarray(getattr(self, name), dtype=np.int64 if name == "edges" else float)
            if a.size == 0:
                a = a.reshape(0, cols)
            if a.ndim != 2 or a.shape[1] != cols:
                raise InvalidInputError(f"Expected {name} to have shape (m, {cols}), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise InvalidInputError(f"Expected finite {name}, got NaN/inf")
            setattr(self, name, a)
        if len(self.edges) and (self.edges.min() < 0 or self.edges.max() >= len(self.nodes)):
            raise InvalidInputError(
                f"Expected edge indices in [0, {len(self.nodes)}), got "
                f"{self.edges.min()}..{self.edges.max()}"
            )

    # ------------------------------------------------------------------ queries
    def neighbours(self, i: int) -> list[int]:
        """Indices of the nodes joined to node ``i`` by a corridor."""
        out = [int(b) for a, b in self.edges if a == i] + [int(a) for a, b in self.edges if b == i]
        return sorted(out)

    def nearest_node(self, xy: NDArray[np.float64]) -> int:
        """Index of the graph node nearest to the point ``xy`` [m]."""
        return int(np.argmin(np.linalg.norm(self.nodes - np.asarray(xy)[None, :2], axis=1)))

    # ------------------------------------------------------------------ file
    def to_dict(self) -> dict:
        """The world as the JSON-ready dictionary of the world file."""
        items = []
        for row, tag in zip(self.obstacles, self.tags, strict=True):
            kind, cx, cy, a, b, yaw, z0, z1 = (float(v) for v in row)
            if int(kind) == BOX:
                items.append(
                    {
                        "type": "box",
                        "center": [cx, cy],
                        "half_size": [a, b],
                        "yaw": yaw,
                        "z": [z0, z1],
                        "tag": tag,
                    }
                )
            else:
                items.append(
                    {"type": "cylinder", "center": [cx, cy], "radius": a, "z": [z0, z1], "tag": tag}
                )
        return {
            "format": WORLD_FORMAT,
            "version": _VERSION,
            "seed": self.seed,
            "size": [float(self.size[0]), float(self.size[1])],
            "ceiling": float(self.ceiling),
            "obstacles": items,
            "graph": {"nodes": self.nodes.tolist(), "edges": self.edges.tolist()},
            "rooms": self.rooms.tolist(),
        }

    def save(self, path: str | Path) -> Path:
        """Write the world file (atomically); return its path."""
        return atomic_write_text(Path(path), json.dumps(self.to_dict(), indent=1))

    @classmethod
    def from_dict(cls, d: object, source: str = "world") -> World:
        """Build a world from the world-file dictionary.

        Raises:
            WorldFileError: A field is missing or of the wrong kind; the message names
                ``source`` and the field.
        """

        def bad(what: str) -> WorldFileError:
            return WorldFileError(f"{source}: expected {what}")

        if not isinstance(d, dict):
            raise bad(f"a JSON object, got {type(d).__name__}")
        if d.get("format") != WORLD_FORMAT:
            raise bad(f"format {WORLD_FORMAT!r}, got {d.get('format')!r}")
        if d.get("version") != _VERSION:
            raise bad(f"version {_VERSION}, got {d.get('version')!r}")
        try:
            rows, tags = [], []
            for k, o in enumerate(d["obstacles"]):
                z0, z1 = (float(v) for v in o["z"])
                cx, cy = (float(v) for v in o["center"])
                if o["type"] == "box":
                    hx, hy = (float(v) for v in o["half_size"])
                    rows.append([BOX, cx, cy, hx, hy, float(o.get("yaw", 0.0)), z0, z1])
                elif o["type"] == "cylinder":
                    rows.append([CYLINDER, cx, cy, float(o["radius"]), 0.0, 0.0, z0, z1])
                else:
                    raise bad(f"obstacle {k} of type 'box' or 'cylinder', got {o['type']!r}")
                tags.append(str(o.get("tag", "")))
            graph = d.get("graph", {})
            if not isinstance(graph, dict):
                raise bad(f"'graph' as an object with nodes and edges, got {type(graph).__name__}")
            size = tuple(float(v) for v in d["size"])
            if len(size) != 2:
                raise bad(f"size [x, y], got {d['size']!r}")
            obs = np.array(rows, dtype=float).reshape(-1, len(OBSTACLE_COLUMNS))
            if not np.all(np.isfinite(obs)):
                raise bad("finite obstacle numbers, got NaN/inf")
            if np.any(obs[:, 3] <= 0) or np.any(obs[obs[:, 0] == BOX, 4] <= 0):
                raise bad("positive half sizes and radii")
            if np.any(obs[:, 7] <= obs[:, 6]):
                raise bad("z = [z0, z1] with z0 < z1 for every obstacle")
            return cls(
                obstacles=obs,
                tags=tags,
                size=(size[0], size[1]),
                ceiling=float(d.get("ceiling", _CEILING)),
                nodes=np.array(graph.get("nodes", []), dtype=float),
                edges=np.array(graph.get("edges", []), dtype=np.int64),
                rooms=np.array(d.get("rooms", []), dtype=float),
                seed=None if d.get("seed") is None else int(d["seed"]),
            )
        except WorldFileError:
            raise
        except KeyError as exc:
            raise bad(f"the field {exc.args[0]!r}, got none") from None
        except (TypeError, ValueError, InvalidInputError) as exc:
            raise bad(f"numbers of the documented shapes, got {exc}") from None


def load_world(path: str | Path) -> World:
    """Read a world file (format in the module docstring).

    Raises:
        WorldFileError: The file is missing, not a regular file, not UTF-8 JSON, or not a
            world file; the message names the file.
    """
    p = Path(path)
    check_regular_file(p, "world file", WorldFileError)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise WorldFileError(
            f"{p}: expected a JSON world file, got a file that does not parse ({exc})"
        ) from None
    return World.from_dict(d, source=str(p))


# ---------------------------------------------------------------------- generation
def _box(cx, cy, hx, hy, z0, z1, yaw=0.0) -> list[float]:
    return [BOX, cx, cy, hx, hy, yaw, z0, z1]


def _cyl(cx, cy, r, z0, z1) -> list[float]:
    return [CYLINDER, cx, cy, r, 0.0, 0.0, z0, z1]


def _table(rng: np.random.Generator, cx: float, cy: float, yaw: float):
    hx, hy = rng.uniform(0.35, 0.6), rng.uniform(0.25, 0.4)
    c, s = math.cos(yaw), math.sin(yaw)
    parts = [(_box(cx, cy, hx, hy, 0.70, 0.74, yaw), "table_top")]
    for sx in (-1, 1):
        for sy in (-1, 1):
            lx, ly = sx * (hx - 0.05), sy * (hy - 0.05)
            parts.append(
                (_cyl(cx + c * lx - s * ly, cy + s * lx + c * ly, 0.025, 0.0, 0.70), "table_leg")
            )
    return parts, math.hypot(hx, hy)


def _chair(rng: np.random.Generator, cx: float, cy: float, yaw: float):
    h = 0.21
    c, s = math.cos(yaw), math.sin(yaw)
    parts = [(_box(cx, cy, h, h, 0.43, 0.46, yaw), "chair_seat")]
    for sx in (-1, 1):
        for sy in (-1, 1):
            lx, ly = sx * (h - 0.02), sy * (h - 0.02)
            parts.append(
                (_cyl(cx + c * lx - s * ly, cy + s * lx + c * ly, 0.015, 0.0, 0.43), "chair_leg")
            )
    # the back rest, on one side
    bx, by = -h + 0.02, 0.0
    parts.append(
        (_box(cx + c * bx - s * by, cy + s * bx + c * by, 0.02, h, 0.46, 0.9, yaw), "chair_back")
    )
    return parts, h * math.sqrt(2.0)


def _furniture_item(rng: np.random.Generator, cx: float, cy: float):
    kind = rng.choice(["table", "chair", "box", "cylinder"], p=[0.3, 0.3, 0.25, 0.15])
    yaw = float(rng.uniform(-math.pi, math.pi))
    if kind == "table":
        return _table(rng, cx, cy, yaw)
    if kind == "chair":
        return _chair(rng, cx, cy, yaw)
    if kind == "box":
        hx, hy = rng.uniform(0.15, 0.45), rng.uniform(0.15, 0.4)
        return [(_box(cx, cy, hx, hy, 0.0, rng.uniform(0.4, 1.8), yaw), "box")], math.hypot(hx, hy)
    r = rng.uniform(0.12, 0.3)
    return [(_cyl(cx, cy, r, 0.0, rng.uniform(0.5, 2.6)), "cylinder")], r


def _merge_rectangles(solid: NDArray[np.bool_]) -> list[tuple[int, int, int, int]]:
    """Greedy cover of the True cells of a grid by rectangles ``(i0, j0, i1, j1)`` (exclusive)."""
    todo = solid.copy()
    out = []
    nx, ny = todo.shape
    for i in range(nx):
        for j in range(ny):
            if not todo[i, j]:
                continue
            j1 = j
            while j1 < ny and todo[i, j1]:
                j1 += 1
            i1 = i + 1
            while i1 < nx and np.all(todo[i1, j:j1]):
                i1 += 1
            todo[i:i1, j:j1] = False
            out.append((i, j, i1, j1))
    return out


def generate_world(
    seed: int,
    nx: int = 4,
    ny: int = 3,
    cell: float = 3.2,
    loop_prob: float = 0.25,
    room_prob: float = 0.35,
    clutter: float = 1.0,
) -> World:
    """A random indoor floor: corridors with junctions and furnished rooms (module docstring).

    Args:
        seed: Seed of the generator; the same arguments give the same world.
        nx: Junction nodes along x (>= 2).
        ny: Junction nodes along y (>= 2).
        cell: Distance between neighbouring nodes [m]; corridors are ``cell / 2`` wide.
        loop_prob: Probability of each corridor not in the spanning tree (makes loops).
        room_prob: Probability that a free 2 x 2 block of nodes becomes a room.
        clutter: Scale of the number of furniture items and corridor obstacles (0: none).

    Returns:
        The world, with its corridor graph and rooms.
    """
    if int(nx) < 2 or int(ny) < 2:
        raise InvalidInputError(f"Expected nx, ny >= 2, got {nx}, {ny}")
    if not cell >= 2.0:
        raise InvalidInputError(f"Expected cell >= 2.0 [m] (corridors cell/2 wide), got {cell}")
    if not (0.0 <= loop_prob <= 1.0 and 0.0 <= room_prob <= 1.0 and clutter >= 0.0):
        raise InvalidInputError(
            "Expected loop_prob, room_prob in [0, 1] and clutter >= 0, got "
            f"{loop_prob}, {room_prob}, {clutter}"
        )
    nx, ny = int(nx), int(ny)
    rng = np.random.default_rng(seed)
    b = cell / 2.0  # block size [m]
    free = np.zeros((2 * nx + 1, 2 * ny + 1), dtype=bool)
    node_id = {(i, j): i * ny + j for i in range(nx) for j in range(ny)}
    nodes = np.array([[(2 * i + 1.5) * b, (2 * j + 1.5) * b] for i in range(nx) for j in range(ny)])
    edges: set[tuple[int, int]] = set()
    # random spanning tree by depth-first search
    start = (int(rng.integers(nx)), int(rng.integers(ny)))
    seen, stack = {start}, [start]
    while stack:
        i, j = stack[-1]
        nb = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))]
        nb = [n for n in nb if 0 <= n[0] < nx and 0 <= n[1] < ny and n not in seen]
        if not nb:
            stack.pop()
            continue
        n = nb[int(rng.integers(len(nb)))]
        edges.add(tuple(sorted((node_id[(i, j)], node_id[n]))))  # type: ignore[arg-type]
        seen.add(n)
        stack.append(n)
    for i in range(nx):
        for j in range(ny):
            for n in ((i + 1, j), (i, j + 1)):
                if n[0] < nx and n[1] < ny and rng.random() < loop_prob:
                    edges.add(tuple(sorted((node_id[(i, j)], node_id[n]))))  # type: ignore[arg-type]
    # rooms: 2 x 2 node blocks, not overlapping
    rooms = []
    used: set[tuple[int, int]] = set()
    for i in range(nx - 1):
        for j in range(ny - 1):
            quad = {(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)}
            if quad & used or rng.random() >= room_prob:
                continue
            used |= quad
            free[2 * i + 1 : 2 * i + 4, 2 * j + 1 : 2 * j + 4] = True
            for a, c in (
                ((i, j), (i + 1, j)),
                ((i, j + 1), (i + 1, j + 1)),
                ((i, j), (i, j + 1)),
                ((i + 1, j), (i + 1, j + 1)),
            ):
                edges.add(tuple(sorted((node_id[a], node_id[c]))))  # type: ignore[arg-type]
            rooms.append([(2 * i + 1) * b, (2 * j + 1) * b, (2 * i + 4) * b, (2 * j + 4) * b])
    for i in range(nx):
        for j in range(ny):
            free[2 * i + 1, 2 * j + 1] = True
    id_to_ij = {v: k for k, v in node_id.items()}
    for e in edges:
        (i0, j0), (i1, j1) = id_to_ij[e[0]], id_to_ij[e[1]]
        free[i0 + i1 + 1, j0 + j1 + 1] = True
    rows: list[list[float]] = []
    tags: list[str] = []
    for i0, j0, i1, j1 in _merge_rectangles(~free):
        rows.append(
            _box(
                (i0 + i1) * b / 2,
                (j0 + j1) * b / 2,
                (i1 - i0) * b / 2,
                (j1 - j0) * b / 2,
                0.0,
                _CEILING,
            )
        )
        tags.append("wall")
    placed: list[tuple[float, float, float]] = []  # (x, y, radius) of furniture footprints

    def fits(x: float, y: float, r: float, lo: NDArray, hi: NDArray, keep_clear: NDArray) -> bool:
        if x - r < lo[0] or y - r < lo[1] or x + r > hi[0] or y + r > hi[1]:
            return False
        # keep_clear rows: (x, y, free radius) around doors and graph nodes
        gaps = np.hypot(keep_clear[:, 0] - x, keep_clear[:, 1] - y) - keep_clear[:, 2]
        if len(keep_clear) and np.min(gaps) < r:
            return False
        return all(math.hypot(x - px, y - py) >= r + pr + _ROBOT_GAP for px, py, pr in placed)

    for xmin, ymin, xmax, ymax in rooms:
        lo, hi = np.array([xmin + 0.1, ymin + 0.1]), np.array([xmax - 0.1, ymax - 0.1])
        # doors: centres of the free blocks just outside the room, where corridors enter it
        bx0, by0, bx1, by1 = (int(round(v / b)) for v in (xmin, ymin, xmax, ymax))
        doors = []
        for k in range(bx0, bx1):
            for kk in (by0 - 1, by1):
                if 0 <= kk < free.shape[1] and free[k, kk]:
                    doors.append(((k + 0.5) * b, (kk + 0.5) * b))
        for k in range(by0, by1):
            for kk in (bx0 - 1, bx1):
                if 0 <= kk < free.shape[0] and free[kk, k]:
                    doors.append(((kk + 0.5) * b, (k + 0.5) * b))
        inside = [(nx_, ny_, 0.7) for nx_, ny_ in nodes if xmin < nx_ < xmax and ymin < ny_ < ymax]
        keep = np.array([(dx, dy, 1.2) for dx, dy in doors] + inside, dtype=float).reshape(-1, 3)
        n_items = int(rng.poisson(5.0 * clutter))
        for _ in range(n_items):
            for _try in range(60):
                x, y = rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1])
                parts, r = _furniture_item(rng, x, y)
                if fits(x, y, r, lo, hi, keep):
                    placed.append((x, y, r))
                    for row, tag in parts:
                        rows.append(row)
                        tags.append(tag)
                    break
    # corridor clutter: a box or a bin against a wall of a corridor block
    for e in sorted(edges):
        (i0, j0), (i1, j1) = id_to_ij[e[0]], id_to_ij[e[1]]
        cx, cy = (i0 + i1 + 1.5) * b, (j0 + j1 + 1.5) * b
        if any(xmin < cx < xmax and ymin < cy < ymax for xmin, ymin, xmax, ymax in rooms):
            continue
        if rng.random() >= 0.3 * clutter:
            continue
        horizontal = j0 == j1  # corridor along x: its walls are at y = cy +- b/2
        side = 1.0 if rng.random() < 0.5 else -1.0
        r = rng.uniform(0.12, 0.22)
        off = side * (b / 2 - r - 0.02)
        along = rng.uniform(-b / 3, b / 3)
        x, y = (cx + along, cy + off) if horizontal else (cx + off, cy + along)
        if rng.random() < 0.5:
            rows.append(_cyl(x, y, r, 0.0, rng.uniform(0.5, 1.2)))
            tags.append("bin")
        else:
            rows.append(_box(x, y, r, r, 0.0, rng.uniform(0.3, 1.0)))
            tags.append("crate")
    return World(
        obstacles=np.array(rows, dtype=float),
        tags=tags,
        size=((2 * nx + 1) * b, (2 * ny + 1) * b),
        nodes=nodes,
        edges=np.array(sorted(edges), dtype=np.int64),
        rooms=np.array(rooms, dtype=float),
        seed=int(seed),
    )
