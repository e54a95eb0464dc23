"""``SwivelModel``: a trained swivel-angle predictor, its fast path, and its file format.

File format (one ``.safetensors`` file, nothing is unpickled): the tensors of the network's
``state_dict`` under ``module.<name>``; the training-set input statistics ``x_mean``, ``x_std``
and the clipping bounds ``x_lo``, ``x_hi`` (float64); a metadata entry ``humanlike`` holding
JSON: ``format`` (``"humanlike.swivel"``), ``format_version``, ``library_version``, ``kind``,
``config`` (the dataclass fields), ``n_features``, ``psi_center`` and ``train_info``.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from humanlike._version import __version__
from humanlike.datasets import Demonstration
from humanlike.datasets.features import REFERENCE_ARM_LENGTH
from humanlike.exceptions import InvalidInputError, ModelFileError
from humanlike.learning import _kernels as K
from humanlike.learning.fast import compile_fast
from humanlike.learning.inputs import lstm_windows, network_input
from humanlike.learning.models import MODEL_KINDS, SwivelConfig, build_module, config_class
from humanlike.swivel.angles import wrap_angle, wrap_scalar

__all__ = ["SwivelModel", "load_swivel", "FORMAT", "FORMAT_VERSION"]

FORMAT = "humanlike.swivel"
FORMAT_VERSION = 1


def _library_version() -> str:
    return __version__


class SwivelModel:
    """A trained swivel-angle model: hand pose -> elbow swivel angle psi [rad].

    Built by :func:`humanlike.learning.fit_swivel` or :func:`load_swivel`. Inputs follow the
    convention of :mod:`humanlike.datasets.features` (wrist position [m, reference scale] and
    hand rotation vector [rad] in the right-arm shoulder frame).

    Not thread-safe: the single-sample path (:meth:`predict` of one input, :meth:`predict_one`,
    :meth:`predict_pose`, the callable of :meth:`pose_predictor`) writes into work buffers that
    the model owns and allocates once (the packed network's ``work`` array, the feature and
    clipping buffers, the LSTM's window of past inputs), so two threads predicting with one
    model at once can silently get each other's numbers. Give each thread its own model:
    ``copy.deepcopy(model)`` (own buffers, identical predictions) or :func:`load_swivel` per
    thread. Batch predictions (``predict`` of ``(n, d)``, :meth:`predict_demo`) allocate their
    arrays and share nothing.

    Attributes:
        kind: ``"dcnn"``, ``"ffnn"``, ``"cfnn"`` or ``"lstm"``.
        config: The model's config dataclass.
        module: The trained ``torch.nn.Module`` (eval mode).
        n_features_: 6 (pose) or 3 (position only).
        x_mean_: Training-set mean of the inputs, shape ``(n_features_,)`` (Eq. 1).
        x_std_: Training-set standard deviation of the inputs, shape ``(n_features_,)``.
        psi_center_: Circular mean of the training psi [rad] (the angle head predicts offsets).
        x_lo_: Lower clipping bound of the inputs (training minimum less 5 % of the range).
        x_hi_: Upper clipping bound of the inputs (used when ``config.clip_inputs``).
        train_info_: Epochs, losses, sample counts, training time [s].
        library_version_: humanlike version that trained the model.
    """

    def __init__(
        self,
        kind: str,
        config: SwivelConfig,
        module: torch.nn.Module,
        x_mean: NDArray[np.float64],
        x_std: NDArray[np.float64],
        psi_center: float,
        train_info: dict[str, Any] | None = None,
        library_version: str | None = None,
        x_range: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    ) -> None:
        self.kind = kind
        self.config = config
        self.module = module.eval()
        self.x_mean_ = np.asarray(x_mean, dtype=np.float64)
        self.x_std_ = np.asarray(x_std, dtype=np.float64)
        self.n_features_ = int(self.x_mean_.shape[0])
        self.psi_center_ = float(psi_center)
        self.train_info_ = dict(train_info or {})
        self.library_version_ = library_version or _library_version()
        self._window = int(getattr(config, "window", 1))
        self._fast = compile_fast(kind, self.module, self.x_mean_, self.x_std_, self._window)
        self._x1 = np.empty(self.n_features_)
        self._xc = np.empty(self.n_features_)
        self._sincos = config.head == "sincos"
        if x_range is None:
            x_range = (np.full(self.n_features_, -np.inf), np.full(self.n_features_, np.inf))
        self.x_lo_ = np.asarray(x_range[0], dtype=np.float64)
        self.x_hi_ = np.asarray(x_range[1], dtype=np.float64)
        self._clip = bool(getattr(config, "clip_inputs", False))
        self._ones = np.ones(self.n_features_)
        self._clip_one = self._clip
        if self._clip and hasattr(self._fast, "set_clip"):
            self._fast.set_clip(self.x_lo_, self.x_hi_)  # clipped inside the fast path
            self._clip_one = False
        # DCNN / FFNN / CFNN: one Numba kernel per single prediction (None: the LSTM)
        self._net = getattr(self._fast, "single", None)
        if self._net is not None:
            self._net.set_head(self._sincos, self.psi_center_)
        self._R0 = np.zeros((3, 3))  # rotation argument of 3-D models (unused by the kernel)

    # ------------------------------------------------------------------ info
    @property
    def n_params(self) -> int:
        """Number of trainable parameters of the network."""
        return int(sum(p.numel() for p in self.module.parameters() if p.requires_grad))

    def __repr__(self) -> str:
        return (
            f"SwivelModel(kind={self.kind!r}, n_features={self.n_features_}, "
            f"head={self.config.head!r}, n_params={self.n_params})"
        )

    # ------------------------------------------------------------------ prediction
    def _finish(self, o: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._sincos:
            return np.arctan2(o[:, 0], o[:, 1])
        return np.asarray(wrap_angle(o[:, 0] + self.psi_center_))

    def _finish_one(self, o: NDArray[np.float64]) -> float:
        if self._sincos:
            return math.atan2(o[0], o[1])
        return wrap_scalar(o[0] + self.psi_center_)

    def _check_x(self, x: ArrayLike) -> NDArray[np.float64]:
        a = np.asarray(x, dtype=np.float64)
        d = self.n_features_
        if a.shape != (d,) and not (a.ndim == 2 and a.shape[1] == d):
            raise InvalidInputError(
                f"Expected x to have shape ({d},) or (n, {d}) "
                f"({'[x, y, z, theta_x, theta_y, theta_z]' if d == 6 else '[x, y, z]'}), "
                f"got {a.shape}"
            )
        if not np.all(np.isfinite(a)):
            raise InvalidInputError("Expected finite inputs x, got NaN/inf")
        return a

    def predict(self, x: ArrayLike) -> NDArray[np.float64] | float:
        """Predict psi [rad] in (-pi, pi] from model inputs.

        Args:
            x: One input ``(d,)`` or a batch ``(n, d)``, ``d = n_features_`` (6:
                ``[x, y, z, theta_x, theta_y, theta_z]`` [m, rad]; 3: ``[x, y, z]``), in the
                convention of :mod:`humanlike.datasets.features`. For the LSTM the rows of a batch
                are consecutive samples of one recording; a single input is appended to the
                online history (see :meth:`reset`).

        Returns:
            A float for one input, shape ``(n,)`` for a batch.

        Raises:
            InvalidInputError: Wrong shape or non-finite values.
        """
        a = np.asarray(x, dtype=np.float64)
        if a.shape == self._ones.shape:
            # one sample: a cheap finiteness test (the sum of finite inputs is finite)
            if not math.isfinite(a.dot(self._ones)):
                raise InvalidInputError("Expected finite inputs x, got NaN/inf")
            return self.predict_one(a)
        return self._predict_rows(self._check_x(a))

    def _predict_rows(self, a: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._clip:
            a = np.clip(a, self.x_lo_, self.x_hi_)
        if self.kind == "lstm":
            Z = lstm_windows((a - self.x_mean_) / self.x_std_, self._window)
            return self._finish(self._fast.predict_batch(Z))
        return self._finish(self._fast.predict_batch(a))

    def predict_one(self, x: NDArray[np.float64]) -> float:
        """Fast single-sample path: ``x`` a float64 array ``(d,)``, trusted (no validation).

        Writes into the model's work buffers: one thread per model (see the class docstring).
        """
        net = self._net
        if net is not None:
            return K.x_psi(x, net.fpar, net.ipar, net.work)
        if self._clip_one:  # maximum + minimum with out=: less than half the cost of np.clip
            x = np.minimum(np.maximum(x, self.x_lo_, out=self._xc), self.x_hi_, out=self._xc)
        return self._finish_one(self._fast.predict_one(x))

    def reset(self) -> None:
        """Forget the online history (LSTM); a no-op for the other models."""
        if hasattr(self._fast, "reset"):
            self._fast.reset()

    def predict_pose(
        self,
        position: ArrayLike,
        rotation: ArrayLike | None = None,
        *,
        side: str = "right",
        arm_length: float | None = None,
    ) -> float:
        """Predict psi [rad] from a hand pose in the shoulder frame (the control loop's path).

        Args:
            position: Wrist centre relative to the shoulder centre in the shoulder frame (x
                forward, y left, z up) [m], shape ``(3,)``, at human scale.
            rotation: Hand orientation in the shoulder frame, shape ``(3, 3)`` (hand frame of
                :mod:`humanlike.datasets.features`); required by 6-D models, ignored by 3-D ones.
            side: ``"right"`` or ``"left"`` arm (left poses are mirrored, psi negated).
            arm_length: Upper arm + forearm [m] of the arm; default the reference human arm
                (0.563 m, no scaling).

        Returns:
            psi [rad] in (-pi, pi] (gravity-down reference, right-hand rule about S -> W).

        Raises:
            InvalidInputError: Wrong shapes, non-finite values, or a missing rotation.
        """
        p = np.asarray(position, dtype=np.float64)
        if p.shape != (3,):
            raise InvalidInputError(f"Expected position to have shape (3,), got {p.shape}")
        R = self._R0
        if self.n_features_ == 6:
            if rotation is None:
                raise InvalidInputError(
                    "Expected a hand rotation (3, 3): this model uses 6-D pose inputs"
                )
            R = np.asarray(rotation, dtype=np.float64)
            if R.shape != (3, 3):
                raise InvalidInputError(f"Expected rotation to have shape (3, 3), got {R.shape}")
        if side == "left":
            mirror = True
        elif side == "right":
            mirror = False
        else:
            raise InvalidInputError(f"Expected side 'right' or 'left', got {side!r}")
        s = 1.0 if arm_length is None else REFERENCE_ARM_LENGTH / float(arm_length)
        # one compiled layout per kernel argument type: C-contiguous (free when it already is)
        p = np.ascontiguousarray(p)
        R = np.ascontiguousarray(R)
        net = self._net
        if net is not None:
            psi = K.pose_psi(p, R, s, mirror, net.fpar, net.ipar, net.work)
            if math.isnan(psi):
                raise InvalidInputError("Expected a finite hand pose, got NaN/inf")
            return psi
        x = self._x1
        if not K.pose_features(p, R, s, mirror, x):
            raise InvalidInputError("Expected a finite hand pose, got NaN/inf")
        psi = self.predict_one(x)
        return -psi if mirror else psi

    def pose_predictor(
        self,
        position_scale: float = 1.0,
        hand_offset: ArrayLike = (0.0, 0.0, 0.0),
        origin: ArrayLike = (0.0, 0.0, 0.0),
        rotation_offset: ArrayLike | None = None,
        *,
        side: str = "right",
        arm_length: float | None = None,
    ):
        """A compiled ``psi(p, R)`` for a pose mapped into the shoulder frame, or None (LSTM).

        ``psi(p, R)`` is :meth:`predict_pose` of the hand pose
        ``(position_scale * p + R @ hand_offset - origin, R @ rotation_offset)`` in one kernel
        call (the identity map by default), for trusted inputs: float64 ``p (3,)`` and
        ``R (3, 3)``, C-contiguous (other layouts are correct but compile once more). It raises
        InvalidInputError for a non-finite pose. The callable shares the model's work buffer:
        use it from one thread, or build it from a copy per thread. Used by
        :class:`humanlike.control.teleop.HumanSwivelSource` in the 1 kHz loop.

        Returns:
            The callable, or None where the model has no compiled single-sample path.
        """
        net = self._net
        if net is None:
            return None
        if side not in ("right", "left"):
            raise InvalidInputError(f"Expected side 'right' or 'left', got {side!r}")
        pre = np.zeros(K.PRE_SIZE)
        pre[0] = float(position_scale)
        pre[1:4] = np.asarray(hand_offset, dtype=np.float64).reshape(3)
        pre[4:7] = np.asarray(origin, dtype=np.float64).reshape(3)
        Q = np.eye(3) if rotation_offset is None else np.asarray(rotation_offset, np.float64)
        if Q.shape != (3, 3):
            raise InvalidInputError(f"Expected rotation_offset of shape (3, 3), got {Q.shape}")
        pre[7] = float(np.array_equal(Q, np.eye(3)))
        pre[8:17] = Q.ravel()
        if not np.all(np.isfinite(pre)):
            raise InvalidInputError("Expected a finite pose mapping, got NaN/inf")
        s = 1.0 if arm_length is None else REFERENCE_ARM_LENGTH / float(arm_length)
        mirror = side == "left"
        fpar, ipar, work = net.fpar, net.ipar, net.work
        kern = K.mapped_pose_psi

        def psi(p: NDArray[np.float64], R: NDArray[np.float64]) -> float:
            v = kern(p, R, pre, s, mirror, fpar, ipar, work)
            if v != v:
                raise InvalidInputError("Expected a finite hand pose, got NaN/inf")
            return v

        return psi

    def predict_demo(self, demo: Demonstration) -> NDArray[np.float64]:
        """Predicted geometric psi [rad] for every sample of a demonstration, shape ``(n,)``.

        Computes the demonstration's features; for a left arm the mirrored prediction is
        negated back, so the result compares directly with ``demo.psi()``.
        """
        X = demo.features(self.n_features_ == 6)
        psi = self._predict_rows(X)
        return -psi if demo.side == "left" else psi

    def torch_forward(self, x: ArrayLike) -> NDArray[np.float64]:
        """The same prediction through the eager PyTorch module (for checks and benchmarks)."""
        a = np.atleast_2d(self._check_x(x))
        if self._clip:
            a = np.clip(a, self.x_lo_, self.x_hi_)
        inp = network_input(self.kind, a, self.x_mean_, self.x_std_, self._window)
        with torch.no_grad():
            o = self.module(torch.as_tensor(inp, dtype=torch.float32)).double().numpy()
        return self._finish(o)

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Write the model to one ``.safetensors`` file (weights + JSON metadata, no pickle).

        Returns:
            The path written.
        """
        from safetensors.torch import save_file

        p = Path(path)
        tensors = {
            f"module.{k}": v.detach().contiguous() for k, v in self.module.state_dict().items()
        }
        tensors["x_mean"] = torch.as_tensor(self.x_mean_, dtype=torch.float64)
        tensors["x_std"] = torch.as_tensor(self.x_std_, dtype=torch.float64)
        tensors["x_lo"] = torch.as_tensor(self.x_lo_, dtype=torch.float64)
        tensors["x_hi"] = torch.as_tensor(self.x_hi_, dtype=torch.float64)
        meta = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "library_version": self.library_version_,
            "kind": self.kind,
            "config": asdict(self.config),
            "n_features": self.n_features_,
            "psi_center": self.psi_center_,
            "train_info": self.train_info_,
        }
        save_file(tensors, str(p), metadata={"humanlike": json.dumps(meta)})
        return p


def load_swivel(path: str | Path) -> SwivelModel:
    """Load a model written by :meth:`SwivelModel.save`.

    Raises:
        ModelFileError: Missing, truncated or corrupt file, not a humanlike swivel model, an
            unsupported format version, or weights that do not match the stored config.
    """
    from safetensors import safe_open

    p = Path(path)
    if not p.is_file():
        raise ModelFileError(f"{p}: no such model file")
    try:
        with safe_open(str(p), framework="pt") as fh:
            meta_raw = fh.metadata() or {}
            tensors = {k: fh.get_tensor(k) for k in fh.keys()}
    except Exception as exc:  # safetensors raises its own error types for corrupt files
        raise ModelFileError(
            f"{p}: cannot read the model file: it is truncated or corrupt, or not a safetensors "
            f"file ({type(exc).__name__}: {exc})"
        ) from None
    if "humanlike" not in meta_raw:
        raise ModelFileError(
            f"{p}: a safetensors file without humanlike metadata: not a humanlike swivel model"
        )
    try:
        meta = json.loads(meta_raw["humanlike"])
    except json.JSONDecodeError as exc:
        raise ModelFileError(f"{p}: corrupt humanlike metadata ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ModelFileError(f"{p}: expected format {FORMAT!r}, got {meta.get('format')!r}")
    if meta.get("format_version") != FORMAT_VERSION:
        raise ModelFileError(
            f"{p}: format version {meta.get('format_version')!r}, this humanlike reads version "
            f"{FORMAT_VERSION}; re-train or upgrade humanlike (file written by humanlike "
            f"{meta.get('library_version')})"
        )
    kind = meta.get("kind")
    if kind not in MODEL_KINDS:
        raise ModelFileError(f"{p}: unknown model kind {kind!r}; expected one of {MODEL_KINDS}")
    try:
        cls = config_class(kind)
        names = {f.name for f in fields(cls)}
        cfg = cls(**{k: v for k, v in meta["config"].items() if k in names})
        n_features = int(meta["n_features"])
        psi_center = float(meta["psi_center"])
        x_mean = tensors.pop("x_mean").numpy()
        x_std = tensors.pop("x_std").numpy()
        x_range = (tensors.pop("x_lo").numpy(), tensors.pop("x_hi").numpy())
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"{p}: incomplete model file, missing or bad {exc}") from None
    if any(a.shape != (n_features,) for a in (x_mean, x_std, *x_range)):
        raise ModelFileError(
            f"{p}: input statistics of shape {x_mean.shape}/{x_std.shape} do not match "
            f"n_features = {n_features}"
        )
    module = build_module(kind, n_features, cfg)
    state = {k[len("module.") :]: v for k, v in tensors.items() if k.startswith("module.")}
    expected = module.state_dict()
    if set(state) != set(expected):
        raise ModelFileError(
            f"{p}: weights do not match a {kind} network: missing "
            f"{sorted(set(expected) - set(state))}, unexpected {sorted(set(state) - set(expected))}"
        )
    bad = [k for k in expected if tuple(expected[k].shape) != tuple(state[k].shape)]
    if bad:
        raise ModelFileError(
            f"{p}: weight shapes do not match the stored config for {bad[:5]} (e.g. {bad[0]}: "
            f"expected {tuple(expected[bad[0]].shape)}, got {tuple(state[bad[0]].shape)})"
        )
    module.load_state_dict(state)
    return SwivelModel(
        kind,
        cfg,
        module,
        x_mean,
        x_std,
        psi_center,
        meta.get("train_info"),
        meta.get("library_version"),
        x_range=x_range,
    )
