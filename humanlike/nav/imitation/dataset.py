"""The aggregated data set of a collection run: every visited step, labelled or not.

Each row is one step of one episode: the observation (stored as uint8, ``round(255 x)``), the
task, the executed action, the label (the action the policy is trained toward) and whether the
step has a label at all, who was driving, and the episode, step and iteration it belongs to.
Unlabelled steps are kept because SMIL-LSTM needs the whole image sequence to build its memory:
its loss is masked to the labelled steps (HG-DAgger labels only the expert's takeovers), while
SMIL trains on the labelled rows alone.

Saved as one ``.npz`` written atomically (:func:`save_dataset`); :func:`load_dataset` checks
every array's name, dtype and shape and refuses anything else with a
:class:`~humanlike.nav.imitation.exceptions.CollectionStateError`.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from humanlike._io import atomic_path, check_regular_file
from humanlike.nav.imitation.exceptions import CollectionStateError

__all__ = ["Demonstrations", "EXPERT", "POLICY", "save_dataset", "load_dataset"]

EXPERT = 1
"""Value of :attr:`Demonstrations.driver` when the expert drove the step."""
POLICY = 0
"""Value of :attr:`Demonstrations.driver` when the policy drove the step."""


def _empty(shape: tuple[int, ...], dtype: type) -> NDArray:
    return np.zeros((0, *shape), dtype=dtype)


@dataclass
class Demonstrations:
    """The visited steps of a collection run (``N`` rows; see the module docstring).

    Attributes:
        obs: Observations, uint8, ``(N, C, H, W)``; the image is ``obs / 255``.
        task: Task index per row, int64 ``(N,)``.
        action: Executed action ([m/s^2], [rad/s]), float32 ``(N, 2)``.
        label: Training target, float32 ``(N, 2)`` (meaningful where ``labelled``).
        labelled: Whether the row has a label, bool ``(N,)``.
        expert_label: Whether the label came from the expert (else: the policy's own action,
            safe imitation's flaw), bool ``(N,)``.
        driver: :data:`EXPERT` or :data:`POLICY`, int8 ``(N,)``.
        episode: Episode number (unique in the run), int64 ``(N,)``.
        t: Step index inside the episode, int64 ``(N,)``.
        iteration: Collection iteration, int64 ``(N,)``.
    """

    obs: NDArray[np.uint8] = field(default_factory=lambda: _empty((1, 1, 1), np.uint8))
    task: NDArray[np.int64] = field(default_factory=lambda: _empty((), np.int64))
    action: NDArray[np.float32] = field(default_factory=lambda: _empty((2,), np.float32))
    label: NDArray[np.float32] = field(default_factory=lambda: _empty((2,), np.float32))
    labelled: NDArray[np.bool_] = field(default_factory=lambda: _empty((), np.bool_))
    expert_label: NDArray[np.bool_] = field(default_factory=lambda: _empty((), np.bool_))
    driver: NDArray[np.int8] = field(default_factory=lambda: _empty((), np.int8))
    episode: NDArray[np.int64] = field(default_factory=lambda: _empty((), np.int64))
    t: NDArray[np.int64] = field(default_factory=lambda: _empty((), np.int64))
    iteration: NDArray[np.int64] = field(default_factory=lambda: _empty((), np.int64))

    def __len__(self) -> int:
        return len(self.task)

    @property
    def n_labels(self) -> int:
        """Number of labelled rows."""
        return int(self.labelled.sum())

    def concat(self, other: Demonstrations) -> Demonstrations:
        """The rows of ``self`` followed by those of ``other``."""
        if len(self) == 0:
            return other
        if len(other) == 0:
            return self
        return Demonstrations(
            **{
                f.name: np.concatenate([getattr(self, f.name), getattr(other, f.name)])
                for f in fields(self)
            }
        )

    @staticmethod
    def from_rows(rows: list[dict], obs_shape: tuple[int, int, int]) -> Demonstrations:
        """Build from a list of per-step dictionaries with the attribute names as keys."""
        if not rows:
            return Demonstrations(obs=_empty(obs_shape, np.uint8))
        obs = np.stack(
            [np.round(np.clip(r["obs"], 0.0, 1.0) * 255.0).astype(np.uint8) for r in rows]
        )
        return Demonstrations(
            obs=obs,
            task=np.array([r["task"] for r in rows], dtype=np.int64),
            action=np.array([r["action"] for r in rows], dtype=np.float32).reshape(-1, 2),
            label=np.array([r["label"] for r in rows], dtype=np.float32).reshape(-1, 2),
            labelled=np.array([r["labelled"] for r in rows], dtype=np.bool_),
            expert_label=np.array([r["expert_label"] for r in rows], dtype=np.bool_),
            driver=np.array([r["driver"] for r in rows], dtype=np.int8),
            episode=np.array([r["episode"] for r in rows], dtype=np.int64),
            t=np.array([r["t"] for r in rows], dtype=np.int64),
            iteration=np.array([r["iteration"] for r in rows], dtype=np.int64),
        )


_DTYPES = {
    "obs": np.uint8,
    "task": np.int64,
    "action": np.float32,
    "label": np.float32,
    "labelled": np.bool_,
    "expert_label": np.bool_,
    "driver": np.int8,
    "episode": np.int64,
    "t": np.int64,
    "iteration": np.int64,
}


def save_dataset(data: Demonstrations, path: str | Path) -> Path:
    """Write ``data`` to ``path`` (``.npz``) atomically; return the path."""
    p = Path(path)
    with atomic_path(p) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **{name: getattr(data, name) for name in _DTYPES})
    return p


def load_dataset(path: str | Path) -> Demonstrations:
    """Read a data set written by :func:`save_dataset`.

    Raises:
        CollectionStateError: The file is missing, not an npz archive, or an array is missing
            or of another dtype or length.
    """
    p = Path(path)
    check_regular_file(p, "imitation data set", CollectionStateError)
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {name: z[name] for name in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise CollectionStateError(
            f"{p}: expected an npz data set written by save_dataset, got {exc}"
        ) from None
    missing = sorted(set(_DTYPES) - set(arrays))
    if missing:
        raise CollectionStateError(f"{p}: expected the arrays {sorted(_DTYPES)}, missing {missing}")
    n = len(arrays["task"])
    for name, dt in _DTYPES.items():
        a = arrays[name]
        if a.dtype != dt or len(a) != n:
            raise CollectionStateError(
                f"{p}: expected {name} of dtype {np.dtype(dt)} and length {n}, got {a.dtype} "
                f"and length {len(a)}"
            )
    if (
        arrays["obs"].ndim != 4
        or arrays["action"].shape[1:] != (2,)
        or arrays["label"].shape[1:] != (2,)
    ):
        raise CollectionStateError(f"{p}: expected obs (N, C, H, W) and actions (N, 2)")
    return Demonstrations(**arrays)
