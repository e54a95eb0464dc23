"""``Demonstration``: one recording of a human arm, and its swivel angle and model inputs."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from humanlike._checks import as_real_array
from humanlike.datasets.conditioning import (
    MIN_AXIS_ANGLE,
    MIN_ELBOW_OFFSET,
    well_conditioned_frames,
)
from humanlike.datasets.features import (
    mirror_pose,
    pose_features,
    quat_to_rotation,
    shoulder_frame,
)
from humanlike.exceptions import InvalidInputError
from humanlike.swivel import swivel_angle

__all__ = ["Demonstration", "split_segments"]


@dataclass
class Demonstration:
    """One recording of one arm: time, shoulder/elbow/wrist centres, optional hand orientation.

    All positions are in the recording's own frame (camera, motion-capture, world...), in metres;
    ``down`` says where gravity points in that frame. See :mod:`humanlike.datasets.features` for
    the shoulder frame and the feature convention.

    Attributes:
        t: Sample times [s], shape ``(n,)``, increasing.
        shoulder: Shoulder centres S [m], shape ``(n, 3)``.
        elbow: Elbow centres E [m], shape ``(n, 3)``.
        wrist: Wrist centres W [m], shape ``(n, 3)``.
        hand_quat: Hand orientations as unit quaternions ``(x, y, z, w)`` in the recording's frame,
            shape ``(n, 4)``, or None (position-only recording).
        name: Short identifier (file stem, task name...).
        subject: Subject label, ``""`` when unknown (readers parse it from the file name, see
            :mod:`humanlike.datasets.naming`).
        task: Task label, ``""`` when unknown (from the file name, likewise).
        repetition: Repetition number of the task by this subject (from the file name:
            ``ADL001_FR3_R`` is repetition 3), None when unknown.
        down: Gravity direction in the recording's frame, shape ``(3,)``, unit.
        side: ``"right"`` or ``"left"`` arm.
        left: The subject's left direction in the recording's frame (from the shoulder line),
            shape ``(3,)``, or None.
        forward: The subject's forward direction, shape ``(3,)``, used when ``left`` is None;
            None means the recording's x axis made horizontal.
        source: Where it was read from (path) or ``"synthetic"``.
        dropped_lines: Line numbers (1-based, in the source file) of bad rows that were dropped.
        meta: Free-form extra information (generator parameters, frame notes; from the readers
            ``"format"``, and ``"name_pattern"`` and ``"name_fields"`` when the file name matched
            a pattern).

    Raises:
        InvalidInputError: At construction: an array that is not real numbers (text, complex
            values, ragged), of the wrong shape, with NaN/inf entries (``t`` too), times not
            strictly increasing, fewer than 2 samples, a bad ``side``, ``repetition``, or a
            zero/non-finite ``down``, ``left`` or ``forward``. The message names the field.
    """

    t: NDArray[np.float64]
    shoulder: NDArray[np.float64]
    elbow: NDArray[np.float64]
    wrist: NDArray[np.float64]
    hand_quat: NDArray[np.float64] | None = None
    name: str = "demo"
    subject: str = ""
    task: str = ""
    repetition: int | None = None
    down: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))
    side: str = "right"
    left: NDArray[np.float64] | None = None
    forward: NDArray[np.float64] | None = None
    source: str = ""
    dropped_lines: list[int] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = as_real_array(self.t, "t to be real sample times [s]")
        if t.ndim != 1:
            raise InvalidInputError(f"Expected t to have shape (n,) [s], got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            bad = np.flatnonzero(~np.isfinite(t))
            raise InvalidInputError(
                f"Expected finite times t [s], got NaN/inf at samples {bad[:10].tolist()}"
            )
        self.t = t
        n = self.t.shape[0]
        for name in ("shoulder", "elbow", "wrist"):
            a = as_real_array(getattr(self, name), f"{name} to be real positions [m]")
            if a.shape != (n, 3):
                raise InvalidInputError(
                    f"Expected {name} to have shape ({n}, 3) to match t, got {a.shape}"
                )
            if not np.all(np.isfinite(a)):
                bad = np.flatnonzero(~np.all(np.isfinite(a), axis=1))
                raise InvalidInputError(
                    f"Expected finite {name} positions [m], got NaN/inf at samples "
                    f"{bad[:10].tolist()}"
                )
            setattr(self, name, a)
        if self.hand_quat is not None:
            q = as_real_array(self.hand_quat, "hand_quat to be real quaternions (x, y, z, w)")
            if q.shape != (n, 4):
                raise InvalidInputError(f"Expected hand_quat to have shape ({n}, 4), got {q.shape}")
            with np.errstate(over="ignore", invalid="ignore"):
                norm = np.linalg.norm(q, axis=1)
            if not np.all(np.isfinite(norm)) or np.any(norm < 1e-9):
                raise InvalidInputError("Expected finite non-zero hand quaternions (x, y, z, w)")
            self.hand_quat = q / norm[:, None]
        if n < 2:
            raise InvalidInputError(f"Expected at least 2 samples, got {n}")
        if np.any(np.diff(self.t) <= 0):
            i = int(np.flatnonzero(np.diff(self.t) <= 0)[0])
            raise InvalidInputError(
                f"Expected strictly increasing times t, got t[{i + 1}] = {self.t[i + 1]} after "
                f"t[{i}] = {self.t[i]}"
            )
        if self.repetition is not None:
            if isinstance(self.repetition, bool) or not isinstance(
                self.repetition, (int, np.integer)
            ):
                raise InvalidInputError(
                    f"Expected repetition as an int or None, got {self.repetition!r}"
                )
            self.repetition = int(self.repetition)
        if self.side not in ("right", "left"):
            raise InvalidInputError(f"Expected side 'right' or 'left', got {self.side!r}")
        self.down = _direction(self.down, "down")
        for name in ("left", "forward"):
            v = getattr(self, name)
            if v is not None:
                setattr(self, name, _direction(v, name, unit=False))

    # ------------------------------------------------------------------ basics
    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return len(self)

    @property
    def has_orientation(self) -> bool:
        """True when the hand orientation was recorded (6-D inputs available)."""
        return self.hand_quat is not None

    @property
    def source_name(self) -> str:
        """The file name it was read from (``ADL001_FR1_R.csv``), else its :attr:`name`."""
        return Path(self.source).name if self.source and self.source != "synthetic" else self.name

    def __repr__(self) -> str:
        kind = "pose" if self.has_orientation else "position-only"
        return (
            f"Demonstration(name={self.name!r}, subject={self.subject!r}, task={self.task!r}, "
            f"repetition={self.repetition!r}, side={self.side!r}, n={len(self)}, {kind})"
        )

    def select(self, idx: NDArray[Any] | slice, name: str | None = None) -> Demonstration:
        """A new demonstration with the samples ``idx`` (indices, mask or slice).

        Raises:
            InvalidInputError: ``idx`` is not a slice, integer indices or a boolean mask of
                ``len(self)``, indexes outside the recording, or selects fewer than 2 samples
                (the Demonstration's own check).
        """
        try:
            t = self.t[idx]
        except (IndexError, TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"Expected idx as a slice, integer indices or a boolean mask of {len(self)} for "
                f"{self.name!r}, got {type(idx).__name__} ({exc})"
            ) from None
        return replace(
            self,
            t=t,
            shoulder=self.shoulder[idx],
            elbow=self.elbow[idx],
            wrist=self.wrist[idx],
            hand_quat=None if self.hand_quat is None else self.hand_quat[idx],
            name=self.name if name is None else name,
            dropped_lines=list(self.dropped_lines),
            meta=dict(self.meta),
        )

    # ------------------------------------------------------------------ geometry
    def arm_lengths(self) -> tuple[float, float]:
        """Median upper-arm and forearm lengths ``(|E - S|, |W - E|)`` [m]."""
        l1 = float(np.median(np.linalg.norm(self.elbow - self.shoulder, axis=1)))
        l2 = float(np.median(np.linalg.norm(self.wrist - self.elbow, axis=1)))
        return l1, l2

    def shoulder_frame(self) -> NDArray[np.float64]:
        """Rotation ``(3, 3)`` whose columns are the shoulder-frame axes in the recording's frame.

        x forward, y to the subject's left, z up (minus ``down``); see
        :func:`humanlike.datasets.features.shoulder_frame`.
        """
        return shoulder_frame(self.down, self.left, self.forward)

    def psi(self) -> NDArray[np.float64]:
        """Swivel angle [rad] in (-pi, pi], shape ``(n,)``, with gravity down as reference.

        The geometric angle of :func:`humanlike.swivel_angle` (right-hand rule about S -> W) for
        either arm; where the arm points straight down the forward direction is the fallback
        reference. Use :meth:`target_psi` for the right-arm (mirrored) value the models learn.

        Raises:
            DegenerateGeometryError: A frame with the elbow on the shoulder-wrist line or the
                wrist on the shoulder (the readers drop such rows; a hand-made recording may
                hold them).
        """
        fwd = self.shoulder_frame()[:, 0]
        return np.asarray(
            swivel_angle(self.shoulder, self.elbow, self.wrist, self.down, fallback_reference=fwd)
        )

    def well_conditioned(
        self,
        min_elbow_offset: float = MIN_ELBOW_OFFSET,
        min_axis_angle: float = MIN_AXIS_ANGLE,
    ) -> NDArray[np.bool_]:
        """Mask of the frames on which psi is well conditioned, shape ``(n,)``.

        True where the elbow is at least ``min_elbow_offset`` [m] (default 0.03) off the
        shoulder-wrist line and that line at least ``min_axis_angle`` [rad] (default 18 deg) from
        the vertical ``down``; see :mod:`humanlike.datasets.conditioning`. Score swivel models on
        these frames.
        """
        return well_conditioned_frames(
            self.shoulder,
            self.elbow,
            self.wrist,
            self.down,
            min_elbow_offset=min_elbow_offset,
            min_axis_angle=min_axis_angle,
        )

    def target_psi(self) -> NDArray[np.float64]:
        """Psi of the arm mirrored to a right arm [rad]: ``psi`` (right) or ``-psi`` (left)."""
        psi = self.psi()
        return psi if self.side == "right" else -psi

    def hand_rotations(self) -> NDArray[np.float64] | None:
        """Hand orientations in the recording's frame, shape ``(n, 3, 3)``, or None."""
        return None if self.hand_quat is None else quat_to_rotation(self.hand_quat)

    def hand_pose_in_shoulder_frame(
        self,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """Wrist position and hand orientation in the shoulder frame (x fwd, y left, z up).

        Returns:
            ``(positions, rotations)``: wrist centre minus shoulder centre in the shoulder frame
            [m], shape ``(n, 3)`` (true scale, not normalised, not mirrored), and hand orientations
            in that frame, shape ``(n, 3, 3)`` (None for position-only recordings).
        """
        Rf = self.shoulder_frame()
        pos = (self.wrist - self.shoulder) @ Rf
        R = self.hand_rotations()
        rot = None if R is None else np.einsum("ji,njk->nik", Rf, R)
        return pos, rot

    def features(self, use_orientation: bool | None = None) -> NDArray[np.float64]:
        """Model inputs, shape ``(n, 6)`` or ``(n, 3)`` (see :mod:`humanlike.datasets.features`).

        Positions are in the right-arm shoulder frame (left arms mirrored), scaled by the
        reference arm length over this subject's arm length.

        Args:
            use_orientation: True for ``[x, y, z, theta_x, theta_y, theta_z]``, False for
                ``[x, y, z]``; None means 6-D when the recording has orientations.

        Raises:
            InvalidInputError: ``use_orientation`` is not True, False or None; 6-D features
                were asked of a position-only recording, or the median arm length is zero
                (shoulder, elbow and wrist on one point).
        """
        if use_orientation is None:
            use_orientation = self.has_orientation
        elif not isinstance(use_orientation, (bool, np.bool_)):  # "no" would be truthy
            raise InvalidInputError(
                f"Expected use_orientation True, False or None, got {use_orientation!r}"
            )
        if use_orientation and not self.has_orientation:
            raise InvalidInputError(
                f"Expected a recording with hand orientations for 6-D inputs; {self.name!r} is "
                "position-only (use 3-D inputs)"
            )
        pos, rot = self.hand_pose_in_shoulder_frame()
        if self.side == "left":
            pos, rot = mirror_pose(pos, rot)
        l1, l2 = self.arm_lengths()
        if not (math.isfinite(l1 + l2) and l1 + l2 > 1e-6):
            raise InvalidInputError(
                f"Expected an arm of positive length to scale the features of {self.name!r}, "
                f"got median upper arm {l1:.3g} m and forearm {l2:.3g} m (shoulder, elbow and "
                "wrist on one point)"
            )
        return pose_features(pos, rot if use_orientation else None, arm_length=l1 + l2)

    def split(self, k: int) -> list[Demonstration]:
        """K contiguous segments of (nearly) equal length; see :func:`split_segments`."""
        return split_segments(self, k)


def _direction(v: object, name: str, unit: bool = True) -> NDArray[np.float64]:
    """A finite non-zero real 3-vector (any array of 3 entries), made unit length if ``unit``."""
    d = as_real_array(v, f"{name} as a real 3-vector")
    d = d.reshape(3) if d.size == 3 else d
    with np.errstate(over="ignore", invalid="ignore"):
        norm = float(np.linalg.norm(d)) if d.shape == (3,) else math.nan
    if not (math.isfinite(norm) and norm >= 1e-12):
        raise InvalidInputError(f"Expected {name} as a finite non-zero 3-vector, got {v!r}")
    return d / norm if unit else d


def split_segments(demo: Demonstration, k: int) -> list[Demonstration]:
    """Split one recording into ``k`` contiguous segments (for leave-one-segment-out).

    Args:
        demo: The recording.
        k: Number of segments, ``2 <= k <= len(demo) // 10``.

    Returns:
        ``k`` demonstrations named ``<name>[i/k]``, in time order.

    Raises:
        InvalidInputError: ``k`` not an integer or out of range, or a recording of fewer
            than 20 samples.
    """
    if not isinstance(demo, Demonstration):
        raise InvalidInputError(f"Expected demo as a Demonstration, got {type(demo).__name__}")
    n = len(demo)
    k_max = n // 10
    if k_max < 2:
        raise InvalidInputError(
            f"Expected a recording of at least 20 samples to split into segments (2 or more, "
            f"10 samples each at least), got {demo.name!r} of {n} samples"
        )
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 2 <= k <= k_max:
        raise InvalidInputError(
            f"Expected k segments with 2 <= k <= {k_max} (10 samples each at least) "
            f"for {demo.name!r} of {n} samples, got {k!r}"
        )
    edges = np.linspace(0, n, int(k) + 1).round().astype(int)
    return [
        demo.select(slice(edges[i], edges[i + 1]), name=f"{demo.name}[{i + 1}/{k}]")
        for i in range(int(k))
    ]
