"""Depth frames labelled by the operator's joystick, the paper's balanced sampling, the npz file.

:func:`collect_frames` lets a :class:`~humanlike.nav.operator.HumanOperator` explore each world
(seeded) for a time limit with the camera on, and keeps every ``every``-th step: the depth image
the operator saw and the joystick command it gave while seeing it (``axis``, ``omega``, the
class). A collision ends the run's episode and the robot restarts at a fresh free pose (both
seeded). Only the kept steps are rendered. Depth is stored as ``uint16`` millimetres (0 =
missing), which is exact to the camera's noise and a quarter of float32's size. The operator
explores by what it sees unless ``operator`` says otherwise
(:class:`~humanlike.nav.operator.OperatorConfig` ``explore``).

The paper "sampled 1104 depth images ... where different control categories are almost equally
distributed after selection" and used 750 for training and 354 for testing:
:func:`balanced_subset` draws ``n`` frames with the classes as equal as the pool allows, and
:func:`stratified_split` splits them keeping the class proportions.

**File** (:meth:`Frames.save`, :func:`load_frames`): one ``.npz`` with the arrays of
:class:`Frames` and a ``format`` entry; a file that cannot be read or lacks an array raises
:class:`~humanlike.exceptions.DataFormatError`, naming the file.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from humanlike._io import atomic_path, check_regular_file
from humanlike.exceptions import DataFormatError, InvalidInputError
from humanlike.nav.base import DiffDriveBase
from humanlike.nav.camera import DepthCamera
from humanlike.nav.env import NavEnv
from humanlike.nav.operator import HumanOperator, OperatorConfig
from humanlike.nav.world import World, generate_world

__all__ = ["Frames", "collect_frames", "balanced_subset", "stratified_split", "load_frames"]

_FORMAT = "humanlike.nav.frames/1"


@dataclass
class Frames:
    """Labelled depth frames (all arrays of length ``n``).

    Attributes:
        depth_mm: Depth images [mm], uint16, shape ``(n, 120, 160)``, 0 for missing.
        axis: Joystick value in ``[-1, 1]`` (positive left).
        omega: Angular velocity it commanded [rad/s].
        label: Class 0-4 (:func:`~humanlike.nav.operator.discretise`).
        pose: Robot pose ``(x, y, yaw)`` [m, m, rad], shape ``(n, 3)``.
        world: Seed of the world the frame comes from.
        t: Time in its run [s].
    """

    depth_mm: NDArray[np.uint16]
    axis: NDArray[np.float64]
    omega: NDArray[np.float64]
    label: NDArray[np.int64]
    pose: NDArray[np.float64]
    world: NDArray[np.int64]
    t: NDArray[np.float64]

    def __len__(self) -> int:
        return int(len(self.label))

    def depth(self, idx: NDArray[np.int64] | slice | None = None) -> NDArray[np.float32]:
        """Depth images [m], float32, of the frames ``idx`` (all by default)."""
        d = self.depth_mm if idx is None else self.depth_mm[idx]
        return d.astype(np.float32) / np.float32(1000.0)

    def take(self, idx: NDArray[np.int64]) -> Frames:
        """The frames at ``idx``."""
        return Frames(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})

    @staticmethod
    def concat(parts: list[Frames]) -> Frames:
        """All frames of ``parts`` in order."""
        return Frames(
            **{f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Frames)}
        )

    def class_counts(self) -> list[int]:
        """Frames per class 0-4."""
        return np.bincount(self.label, minlength=5).tolist()

    def save(self, path: str | Path) -> Path:
        """Write the frames as one ``.npz`` (atomically); return the path."""
        p = Path(path)
        with atomic_path(p) as tmp, open(tmp, "wb") as fh:
            np.savez(
                fh,
                format=np.array(_FORMAT),
                **{f.name: getattr(self, f.name) for f in fields(self)},
            )
        return p


def load_frames(path: str | Path) -> Frames:
    """Read frames written by :meth:`Frames.save`.

    Raises:
        DataFormatError: Missing, unreadable, another format, or an array missing or of the
            wrong shape; the message names the file.
    """
    p = Path(path)
    check_regular_file(p, "frames file", DataFormatError)
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise DataFormatError(f"{p}: expected an npz frames file, got {exc}") from None
    if str(arrays.get("format", "")) != _FORMAT:
        raise DataFormatError(f"{p}: expected format {_FORMAT!r}, got {arrays.get('format')!r}")
    names = [f.name for f in fields(Frames)]
    missing = [k for k in names if k not in arrays]
    if missing:
        raise DataFormatError(f"{p}: expected arrays {names}, missing {missing}")
    n = len(arrays["label"])
    if arrays["depth_mm"].ndim != 3 or any(len(arrays[k]) != n for k in names):
        raise DataFormatError(f"{p}: expected {n} frames in every array, depth (n, h, w)")
    return Frames(**{k: arrays[k] for k in names})


def collect_frames(
    world_seeds: list[int],
    seconds: float,
    every: int = 2,
    seed: int = 0,
    camera: DepthCamera | None = None,
    base: DiffDriveBase | None = None,
    operator: OperatorConfig | None = None,
    dt: float = 0.1,
    worlds: dict[int, World] | None = None,
) -> Frames:
    """Let the operator explore each world and keep labelled frames (module docstring).

    Args:
        world_seeds: Worlds to drive in (:func:`~humanlike.nav.world.generate_world` seeds).
        seconds: Driving time per world [s].
        every: Keep every ``every``-th step.
        seed: Seed of the runs (camera noise, starts, operator).
        camera: The camera (default :class:`DepthCamera`).
        base: The base (default :class:`DiffDriveBase`).
        operator: The operator's parameters (default :class:`OperatorConfig`).
        dt: Step [s].
        worlds: Already generated worlds by seed (others are generated).

    Returns:
        The frames, in the order driven.
    """
    if not seconds > 0.0 or int(every) < 1:
        raise InvalidInputError(f"Expected seconds > 0 and every >= 1, got {seconds}, {every}")
    parts = []
    for ws in world_seeds:
        world = (worlds or {}).get(int(ws)) or generate_world(int(ws))
        env = NavEnv(
            world,
            base=base or DiffDriveBase(),
            camera=camera or DepthCamera(),
            dt=dt,
            seed=seed * 100003 + int(ws),
        )
        op = HumanOperator(world, env.base, config=operator, seed=seed * 7919 + int(ws), dt=dt)
        obs = env.reset()
        op.reset(obs.pose)
        rows: dict[str, list] = {f.name: [] for f in fields(Frames)}
        n_steps = int(round(seconds / dt))
        t = 0.0
        for k in range(n_steps):
            cmd = op(obs)
            if k % every == 0:
                rows["depth_mm"].append(np.round(obs.depth * 1000.0).astype(np.uint16))
                rows["axis"].append(cmd.axis)
                rows["omega"].append(cmd.omega)
                rows["label"].append(cmd.label)
                rows["pose"].append(obs.pose)
                rows["world"].append(int(ws))
                rows["t"].append(t)
            env.render = (k + 1) % every == 0  # render only the frames kept
            obs = env.step(cmd.omega)
            t += dt
            if obs.collided:
                obs = env.reset()
                op.reset(obs.pose)
        parts.append(
            Frames(
                depth_mm=np.stack(rows["depth_mm"]),
                axis=np.array(rows["axis"], dtype=float),
                omega=np.array(rows["omega"], dtype=float),
                label=np.array(rows["label"], dtype=np.int64),
                pose=np.array(rows["pose"], dtype=float).reshape(-1, 3),
                world=np.array(rows["world"], dtype=np.int64),
                t=np.array(rows["t"], dtype=float),
            )
        )
    return Frames.concat(parts)


def balanced_subset(
    labels: NDArray[np.int64], n: int, rng: np.random.Generator
) -> NDArray[np.int64]:
    """Indices of ``n`` frames with the five classes as equal as the pool allows.

    Each class gets ``n // 5`` (the first ``n % 5`` classes one more); a class with fewer frames
    gives all it has and the rest is shared out among the others, the same way.

    Raises:
        InvalidInputError: The pool has fewer than ``n`` frames.
    """
    labels = np.asarray(labels)
    if n > len(labels):
        raise InvalidInputError(f"Expected at least {n} frames in the pool, got {len(labels)}")
    pools = [rng.permutation(np.flatnonzero(labels == k)) for k in range(5)]
    quota = np.zeros(5, dtype=np.int64)
    left = n
    open_ = [k for k in range(5) if len(pools[k])]
    while left > 0 and open_:
        share = [
            left // len(open_) + (1 if i < left % len(open_) else 0) for i in range(len(open_))
        ]
        for k, s in zip(list(open_), share, strict=True):
            take = min(s, len(pools[k]) - quota[k])
            quota[k] += take
            left -= take
        open_ = [k for k in open_ if quota[k] < len(pools[k])]
    return np.sort(np.concatenate([pools[k][: quota[k]] for k in range(5)]))


def stratified_split(
    labels: NDArray[np.int64], n_first: int, rng: np.random.Generator
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Split positions ``0..len(labels)-1`` into ``n_first`` and the rest, keeping the class
    proportions (largest remainders), shuffled within each class.
    """
    labels = np.asarray(labels)
    n = len(labels)
    if not 0 < n_first < n:
        raise InvalidInputError(f"Expected 0 < n_first < {n}, got {n_first}")
    counts = np.bincount(labels, minlength=5)
    exact = counts * n_first / n
    q = np.floor(exact).astype(np.int64)
    for k in np.argsort(-(exact - q), kind="stable")[: n_first - int(q.sum())]:
        q[k] += 1
    first, second = [], []
    for k in range(5):
        idx = rng.permutation(np.flatnonzero(labels == k))
        first.append(idx[: q[k]])
        second.append(idx[q[k] :])
    return np.sort(np.concatenate(first)), np.sort(np.concatenate(second))
