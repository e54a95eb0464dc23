"""OP3 demonstrations: generation by the scripted operator and the on-disk format.

File format (``.npz``, written with ``numpy.savez_compressed``, read with ``allow_pickle=False``):

=================  ============  ===========================================================
key                dtype         shape and meaning
=================  ============  ===========================================================
``format``         str           ``"humanlike.op3.demos/1"``
``meta``           str           JSON: resolution, camera field of view, seed, operator config
``images``         uint8         ``(N, H, W, 3)`` RGB head-camera images
``q``              float64       ``(N, 8)`` joint positions [rad], columns ``joint_names``
``joint_names``    str           ``(8,)``
``episode``        int32         ``(N,)`` episode index (one pick-up each)
``step``           int32         ``(N,)`` frame index within the episode
``phase``          int8          ``(N,)`` 0 pre-grasp, 1 grasp, 2 lift
``key``            str           ``(N,)`` key pressed before the frame (``""`` first frame)
``object``         int8          ``(N,)`` index into ``object_names``
``object_names``   str           ``(n_objects,)``
``object_center``  float64       ``(N, 3)`` object centre in the body frame [m]
=================  ============  ===========================================================

The labels of the paper are the right arm's ``r_sho_roll`` (``joint="roll"``) and ``r_sho_pitch``
(``joint="pitch"``) [rad]; the left arm mirrors them.
"""

from __future__ import annotations

import json
import math
import struct
import zipfile
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from humanlike._io import as_path, atomic_path, check_regular_file, make_output_file, memory_bytes
from humanlike.exceptions import InvalidInputError
from humanlike.op3.exceptions import DatasetFileError, ImageShapeError
from humanlike.op3.paper import PAPER_RESOLUTION
from humanlike.op3.render import Renderer
from humanlike.op3.robot import ARM_JOINTS, Op3Robot, load_op3
from humanlike.op3.scene import OBJECTS, TRAIN_OBJECTS, place_object
from humanlike.op3.teleop import ScriptedOperator, TeleopConfig

__all__ = [
    "Op3Dataset",
    "FORMAT",
    "LABEL_JOINTS",
    "OP3_JOINTS",
    "generate_dataset",
    "save_dataset",
    "load_dataset",
]

FORMAT = "humanlike.op3.demos/1"
OP3_JOINTS = ("head_pan", "head_tilt", *(f"{s}_{j}" for s in "lr" for j in ARM_JOINTS))
"""The eight joints of the OP3 model, the columns of ``q`` (a file may order them otherwise)."""
LABEL_JOINTS = {"roll": "r_sho_roll", "pitch": "r_sho_pitch"}
_ARRAYS = (
    "images",
    "q",
    "joint_names",
    "episode",
    "step",
    "phase",
    "key",
    "object",
    "object_names",
    "object_center",
)


@dataclass
class Op3Dataset:
    """Images and joint positions of teleoperated pick-ups (see the module docstring).

    Attributes:
        images: ``uint8``, shape ``(N, H, W, 3)``.
        q: Joint positions [rad], shape ``(N, 8)``.
        joint_names: Names of the columns of ``q``.
        episode, step, phase, key, object: Per-frame bookkeeping, shape ``(N,)``.
        object_names: Names indexed by ``object``.
        object_center: Object centres [m], shape ``(N, 3)``.
        meta: Generation facts (resolution, seed, operator config).
    """

    images: NDArray[np.uint8]
    q: NDArray[np.float64]
    joint_names: tuple[str, ...]
    episode: NDArray[np.int32]
    step: NDArray[np.int32]
    phase: NDArray[np.int8]
    key: NDArray[np.str_]
    object: NDArray[np.int8]
    object_names: tuple[str, ...]
    object_center: NDArray[np.float64]
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.images.shape[0])

    @property
    def resolution(self) -> tuple[int, int]:
        """``(height, width)`` of the images [px]."""
        return int(self.images.shape[1]), int(self.images.shape[2])

    def labels(self, joint: str, lookahead: int = 0) -> NDArray[np.float64]:
        """The regression target [rad], shape ``(N,)``.

        ``"roll"`` is ``r_sho_roll``, ``"pitch"`` is ``r_sho_pitch``.

        Args:
            joint: ``"roll"`` or ``"pitch"``.
            lookahead: 0 (the paper): the position recorded with the image. ``k > 0``: the
                position ``k`` frames (key presses) later in the same episode, the last frame's
                at the episode's end.

        Raises:
            InvalidInputError: Unknown joint, or a lookahead that is not an integer >= 0.
        """
        if not isinstance(joint, str) or joint not in LABEL_JOINTS:
            raise InvalidInputError(f"expected joint 'roll' or 'pitch', got {joint!r}")
        if (
            isinstance(lookahead, bool)
            or not isinstance(lookahead, (int, np.integer))
            or lookahead < 0
        ):
            raise InvalidInputError(f"expected lookahead >= 0 frames, got {lookahead!r}")
        col = self.q[:, list(self.joint_names).index(LABEL_JOINTS[joint])]
        if lookahead == 0:
            return col.copy()
        idx = np.arange(len(self))
        last = np.zeros(len(self), dtype=int)
        for e in np.unique(self.episode):
            members = np.nonzero(self.episode == e)[0]
            last[members] = members.max()
        return col[np.minimum(idx + int(lookahead), last)].copy()

    def subset(self, idx: NDArray[np.intp]) -> Op3Dataset:
        """The frames ``idx`` as a new data set (arrays are copied).

        Raises:
            InvalidInputError: ``idx`` is not integer indices, a slice or a boolean mask of the
                data set, or indexes outside it.
        """
        try:
            self.q[idx]
        except (IndexError, TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"Expected idx as integer indices, a slice or a boolean mask of {len(self)} "
                f"frames, got {type(idx).__name__} ({exc})"
            ) from None
        return Op3Dataset(
            self.images[idx],
            self.q[idx],
            self.joint_names,
            self.episode[idx],
            self.step[idx],
            self.phase[idx],
            self.key[idx],
            self.object[idx],
            self.object_names,
            self.object_center[idx],
            dict(self.meta),
        )

    def validate(self, source: str = "data set") -> None:
        """Check shapes, dtypes and finiteness of every field.

        Raises:
            DatasetFileError: Inconsistent arrays; the message names the field.
        """
        for name in ("images", "q", "episode", "step", "phase", "key", "object", "object_center"):
            a = getattr(self, name)
            if not isinstance(a, np.ndarray):
                raise DatasetFileError(
                    f"{source}: expected {name} as a numpy array, got {type(a).__name__}"
                )
        im = self.images
        if im.ndim != 4 or im.shape[3] != 3 or im.dtype != np.uint8:
            raise DatasetFileError(
                f"{source}: expected images uint8 of shape (N, H, W, 3), got {im.dtype} {im.shape}"
            )
        n = im.shape[0]
        if len(self.joint_names) != 8:
            raise DatasetFileError(
                f"{source}: expected 8 joint_names (the OP3's joints), got "
                f"{len(self.joint_names)}: {list(self.joint_names)[:10]}"
            )
        if set(self.joint_names) != set(OP3_JOINTS):
            raise DatasetFileError(
                f"{source}: expected joint_names {list(OP3_JOINTS)} (the OP3's joints, in any "
                f"order), got {list(self.joint_names)}"
            )
        if self.q.dtype.kind != "f" or self.q.shape != (n, 8):
            raise DatasetFileError(
                f"{source}: expected q of shape ({n}, 8) float, got {self.q.shape} {self.q.dtype}"
            )
        for name in ("episode", "step", "phase", "object"):
            a = getattr(self, name)
            if a.dtype.kind not in "iu" or a.shape != (n,):
                raise DatasetFileError(
                    f"{source}: expected {name} integers of shape ({n},), got {a.dtype} {a.shape}"
                )
        if self.key.dtype.kind != "U" or self.key.shape != (n,):
            raise DatasetFileError(
                f"{source}: expected key text of shape ({n},), got {self.key.dtype} "
                f"{self.key.shape}"
            )
        if self.object_center.dtype.kind != "f" or self.object_center.shape != (n, 3):
            raise DatasetFileError(
                f"{source}: expected object_center float of shape ({n}, 3), got "
                f"{self.object_center.dtype} {self.object_center.shape}"
            )
        if n and (self.object.min() < 0 or self.object.max() >= len(self.object_names)):
            raise DatasetFileError(
                f"{source}: expected object indices in 0..{len(self.object_names) - 1} "
                f"(object_names), got {int(self.object.min())}..{int(self.object.max())}"
            )
        for name in ("q", "object_center"):
            a = getattr(self, name)
            if not np.all(np.isfinite(a)):
                bad = np.flatnonzero(~np.all(np.isfinite(a), axis=1))
                raise DatasetFileError(
                    f"{source}: expected finite {name}, got NaN/inf at frame(s) {bad[:10].tolist()}"
                )
        if not isinstance(self.meta, dict):
            raise DatasetFileError(
                f"{source}: expected meta as a JSON object, got {type(self.meta).__name__}"
            )


def generate_dataset(
    n_images: int,
    height: int = PAPER_RESOLUTION[0],
    width: int = PAPER_RESOLUTION[1],
    objects: tuple[str, ...] = TRAIN_OBJECTS,
    seed: int = 0,
    robot: Op3Robot | None = None,
    teleop: TeleopConfig | None = None,
    progress: bool = False,
    n_episodes: int | None = None,
) -> Op3Dataset:
    """Teleoperate pick-ups (objects in turn, random placements) and render every frame.

    Args:
        n_images: Number of frames to record (the last episode is cut to fit); the paper: 5102.
        height: Image height [px].
        width: Image width [px].
        objects: Names from :data:`~humanlike.op3.scene.OBJECTS` (a non-empty tuple), used in
            turn.
        seed: Seed of the only random generator (placements and operator); same seed, same data.
        robot: The OP3 (loaded if None).
        teleop: Operator behaviour.
        progress: Show a tqdm progress bar.
        n_episodes: If given, stop after this many episodes even below ``n_images`` (e.g. 1
            for one complete test manipulation).

    Raises:
        InvalidInputError: ``n_images``, ``height``, ``width`` not integers >= 1, ``seed`` not
            an integer >= 0, ``n_episodes`` < 1, no or an unknown object, or a ``robot`` or
            ``teleop`` of another type.
    """
    for name, v, lo in (("n_images", n_images, 1), ("height", height, 1), ("width", width, 1)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise InvalidInputError(f"expected {name} an integer >= {lo}, got {v!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidInputError(f"expected seed an integer >= 0, got {seed!r}")
    if n_episodes is not None and (
        isinstance(n_episodes, bool)
        or not isinstance(n_episodes, (int, np.integer))
        or n_episodes < 1
    ):
        raise InvalidInputError(f"expected n_episodes >= 1 or None, got {n_episodes!r}")
    if isinstance(objects, str) or not isinstance(objects, (tuple, list)) or not objects:
        raise InvalidInputError(
            f"expected objects as a non-empty tuple of names from {sorted(OBJECTS)}, "
            f"got {objects!r}"
        )
    objects = tuple(objects)
    for o in objects:
        if o not in OBJECTS:
            raise InvalidInputError(f"unknown object {o!r}; expected one of {sorted(OBJECTS)}")
    if robot is not None and not isinstance(robot, Op3Robot):
        raise InvalidInputError(
            f"Expected robot as an Op3Robot (humanlike.load_robot('op3')) or None, got "
            f"{type(robot).__name__}"
        )
    if teleop is not None and not isinstance(teleop, TeleopConfig):
        raise InvalidInputError(
            f"Expected teleop as a TeleopConfig or None, got {type(teleop).__name__}"
        )
    need, have = int(n_images) * int(height) * int(width) * 3, memory_bytes()
    if have is not None and need > have:
        raise InvalidInputError(
            f"expected images that fit this machine's memory ({_size(have)}), got "
            f"{n_images} x {height} x {width} x 3 bytes ({_size(need)})"
        )
    robot = robot or load_op3()
    teleop = teleop or TeleopConfig()
    renderer = Renderer(robot, height, width)
    operator = ScriptedOperator(robot, teleop)
    rng = np.random.default_rng(seed)
    n = int(n_images)
    images = np.zeros((n, height, width, 3), dtype=np.uint8)
    rows: list[tuple] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n, desc="render", unit="img")
    ep = 0
    while len(rows) < n and (n_episodes is None or ep < n_episodes):
        name = objects[ep % len(objects)]
        obj = place_object(name, rng)
        frames = operator.run(obj, rng)
        for k, fr in enumerate(frames):
            if len(rows) >= n:
                break
            obj.center = fr.object_center
            images[len(rows)] = renderer.render(fr.q, obj)
            rows.append((fr.q, ep, k, fr.phase, fr.key, objects.index(name), fr.object_center))
            if bar is not None:
                bar.update(1)
        ep += 1
    if bar is not None:
        bar.close()
    images = images[: len(rows)]
    meta = {
        "height": height,
        "width": width,
        "hfov": renderer.camera.hfov,
        "seed": seed,
        "objects": list(objects),
        "teleop": asdict(teleop),
        "n_episodes": ep,
    }
    return Op3Dataset(
        images=images,
        q=np.array([r[0] for r in rows]),
        joint_names=tuple(robot.joint_names),
        episode=np.array([r[1] for r in rows], dtype=np.int32),
        step=np.array([r[2] for r in rows], dtype=np.int32),
        phase=np.array([r[3] for r in rows], dtype=np.int8),
        key=np.array([r[4] for r in rows], dtype="<U1"),
        object=np.array([r[5] for r in rows], dtype=np.int8),
        object_names=tuple(objects),
        object_center=np.array([r[6] for r in rows]),
        meta=meta,
    )


def save_dataset(ds: Op3Dataset, path: str | Path) -> Path:
    """Write ``ds`` in the documented ``.npz`` format, atomically; returns the path.

    Raises:
        InvalidInputError: ``ds`` is not an Op3Dataset, or ``path`` is not a path, is a folder,
            lies under a file or in a folder that cannot be made or written.
        DatasetFileError: ``ds`` is inconsistent (see :meth:`Op3Dataset.validate`).

    Both are checked before anything is written: the data set first, then the path.
    """
    if not isinstance(ds, Op3Dataset):
        raise InvalidInputError(f"Expected ds as an Op3Dataset, got {type(ds).__name__}")
    ds.validate()
    p = make_output_file(path, "path")
    arrays: dict[str, Any] = {name: np.asarray(getattr(ds, name)) for name in _ARRAYS}
    arrays["joint_names"] = np.array(ds.joint_names, dtype=str)
    arrays["object_names"] = np.array(ds.object_names, dtype=str)
    arrays["format"] = np.array(FORMAT)
    arrays["meta"] = np.array(json.dumps(ds.meta))
    with atomic_path(p) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **arrays)
    return p


_NPZ_MAGIC = b"PK\x03\x04"


def _npy_header(fh: Any, source: str) -> tuple[tuple[int, ...], bool, np.dtype]:
    """``(shape, fortran_order, dtype)`` from the header of an ``.npy`` stream."""
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        return np.lib.format.read_array_header_1_0(fh)
    if version == (2, 0):
        return np.lib.format.read_array_header_2_0(fh)
    raise DatasetFileError(f"{source}: expected an .npy array of format 1.0 or 2.0, got {version}")


def _read_npz(p: Path, keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The arrays ``keys`` of the ``.npz`` file ``p``, each checked before it is allocated.

    Each member's header is read first: an array of Python objects (a pickle) is refused, and
    so is a header whose shape and dtype claim more (or fewer) bytes than the member stores, so
    that a forged header (say, 1 TiB) never reaches the allocation.
    """
    check_regular_file(p, "OP3 demonstration file", DatasetFileError)
    with open(p, "rb") as fh:
        head = fh.read(4)
    if head != _NPZ_MAGIC:
        raise DatasetFileError(
            f"cannot read OP3 demonstration file {p}: expected an .npz (zip) archive written "
            f"by humanlike.op3.save_dataset, got a file starting with {head!r}"
        )
    out: dict[str, np.ndarray] = {}
    try:
        with zipfile.ZipFile(p) as z:
            members = {i.filename: i for i in z.infolist()}
            missing = [k for k in keys if f"{k}.npy" not in members]
            if missing:
                raise DatasetFileError(f"{p}: not an OP3 demonstration file, missing {missing}")
            for k in keys:
                info = members[f"{k}.npy"]
                src = f"{p} [{k}]"
                with z.open(info) as fh:
                    shape, fortran, dtype = _npy_header(fh, src)
                    if dtype.hasobject:
                        raise DatasetFileError(
                            f"{src}: expected an array of numbers or text, got Python objects "
                            "(a pickle, which humanlike never loads)"
                        )
                    claimed = math.prod(shape) * dtype.itemsize
                    stored = info.file_size - fh.tell()
                    if claimed > (memory_bytes() or claimed):
                        raise DatasetFileError(
                            f"{src}: the array header claims {shape} {dtype} "
                            f"({_size(claimed)}), more than this machine's memory: refused"
                        )
                    if claimed != stored:
                        raise DatasetFileError(
                            f"{src}: the array header claims {shape} {dtype} "
                            f"({_size(claimed)}), the file stores {_size(stored)}: corrupt"
                        )
                    fh.seek(0)
                    out[k] = np.lib.format.read_array(fh, allow_pickle=False)
    except DatasetFileError:
        raise
    except (
        zipfile.BadZipFile,  # a broken archive
        zlib.error,  # a broken compressed stream
        struct.error,
        OSError,
        ValueError,  # numpy's header parser, a bad CRC
        EOFError,
        KeyError,
        RuntimeError,  # an encrypted member
        NotImplementedError,  # an unknown compression method
        MemoryError,
    ) as exc:
        raise DatasetFileError(
            f"cannot read OP3 demonstration file {p}: corrupt or truncated "
            f"({type(exc).__name__}); expected a .npz written by humanlike.op3.save_dataset"
        ) from None
    return out


def _size(n: int) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= scale:
            return f"{n / scale:.2f} {unit}"
    return f"{n} bytes"


def load_dataset(path: str | Path, expect_resolution: tuple[int, int] | None = None) -> Op3Dataset:
    """Read a file written by :func:`save_dataset`.

    Args:
        path: The ``.npz`` file.
        expect_resolution: If given, the required ``(height, width)`` [px].

    Raises:
        DatasetFileError: Missing, not a regular file, corrupt, truncated, another format, an
            array of the wrong dtype or shape, NaN/inf joint positions, an array header
            claiming more data than the file holds, or an array of Python objects (never
            loaded: no pickle).
        ImageShapeError: The images are not of ``expect_resolution``.
    """
    p = as_path(path, "OP3 demonstration file", DatasetFileError)
    arrays = _read_npz(p, ("format", "meta", *_ARRAYS))
    fmt = str(arrays["format"]) if arrays["format"].dtype.kind == "U" else repr(arrays["format"])
    if fmt != FORMAT:
        raise DatasetFileError(f"{p}: expected format {FORMAT!r}, got {fmt!r}")
    if arrays["meta"].dtype.kind != "U" or arrays["meta"].shape != ():
        raise DatasetFileError(f"{p}: expected meta as one JSON text, got {arrays['meta'].dtype}")
    try:
        meta = json.loads(str(arrays["meta"]))
    except ValueError as exc:
        raise DatasetFileError(
            f"{p}: expected meta as JSON text, got invalid JSON ({exc})"
        ) from None
    data = arrays
    for name in ("joint_names", "object_names"):
        if data[name].dtype.kind != "U" or data[name].ndim != 1:
            raise DatasetFileError(
                f"{p}: expected {name} as a 1-D array of text, got {data[name].dtype} "
                f"{data[name].shape}"
            )
    for name in ("q", "object_center"):
        if data[name].dtype.kind != "f":
            raise DatasetFileError(f"{p}: expected {name} float, got {data[name].dtype}")
    ds = Op3Dataset(
        images=data["images"],
        q=data["q"].astype(np.float64),
        joint_names=tuple(str(s) for s in data["joint_names"]),
        episode=data["episode"],
        step=data["step"],
        phase=data["phase"],
        key=data["key"],
        object=data["object"],
        object_names=tuple(str(s) for s in data["object_names"]),
        object_center=data["object_center"].astype(np.float64),
        meta=meta,
    )
    ds.validate(str(p))
    if expect_resolution is not None and ds.resolution != tuple(expect_resolution):
        raise ImageShapeError(
            f"{p}: expected images of {expect_resolution[0]} x "
            f"{expect_resolution[1]} px, got {ds.resolution[0]} x "
            f"{ds.resolution[1]}"
        )
    return ds
