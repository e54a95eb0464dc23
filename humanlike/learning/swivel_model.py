"""``SwivelModel``: a trained swivel-angle predictor, its fast path, and its file format.

File format (one ``.safetensors`` file, nothing is unpickled): the tensors of the network's
``state_dict`` under ``module.<name>``; the training-set input statistics ``x_mean``, ``x_std``
and the clipping bounds ``x_lo``, ``x_hi`` (float64); a metadata entry ``humanlike`` holding
JSON: ``format`` (``"humanlike.swivel"``), ``format_version``, ``library_version``, ``kind``,
``config`` (the dataclass fields), ``n_features``, ``psi_center`` and ``train_info``.

Format version 2 adds ensembles: the weights of member ``k >= 1`` under ``member{k}.<name>``
(member 0 keeps ``module.<name>``) and ``ensemble`` in the JSON (``n_members``, ``seeds``). The
JSON may also hold ``uncertainty`` (the calibration ``a``, ``b`` of the standard deviation and
how it was fitted) and ``adaptation`` (what :meth:`SwivelModel.adapt` used). A model with one
member is written as version 1 (older humanlike versions read it); version 1 files load.

A residual model (``config.base == "prior"``) also stores its comfort prior in the JSON under
``base`` (:meth:`humanlike.datasets.ComfortPrior.to_dict`); a file without ``base`` is a model
of the network alone (``base = "none"``, whatever the config default).
"""

from __future__ import annotations

import copy
import json
import math
import os
from collections.abc import Sequence
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any, Literal, NoReturn, TypeGuard, overload

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import as_real_array, check_range
from humanlike._io import as_path, atomic_path, check_output_file
from humanlike._version import __version__
from humanlike.datasets import Demonstration
from humanlike.datasets.features import REFERENCE_ARM_LENGTH, check_pose_mapping
from humanlike.datasets.prior import ComfortPrior, refuse_huge_entries
from humanlike.exceptions import DegenerateGeometryError, InvalidInputError, ModelFileError
from humanlike.learning import _kernels as K
from humanlike.learning import ensemble as E
from humanlike.learning.fast import compile_fast
from humanlike.learning.inputs import lstm_windows, network_input
from humanlike.learning.models import (
    MAX_SEED,
    MODEL_KINDS,
    SwivelConfig,
    build_module,
    check_config,
    config_class,
)
from humanlike.learning.shipped import SHIPPED, shipped_path
from humanlike.swivel.angles import angle_diff, wrap_angle, wrap_scalar

__all__ = ["SwivelModel", "load_swivel", "FORMAT", "FORMAT_VERSION"]

FORMAT = "humanlike.swivel"
FORMAT_VERSION = 2
_READ_VERSIONS = (1, 2)


def _library_version() -> str:
    return __version__


def _length_scale(arm_length: object) -> float:
    """Reference / actual arm length [-]; 1 for None. InvalidInputError unless > 0 [m]."""
    if arm_length is None:
        return 1.0
    if isinstance(arm_length, (str, bytes, bool)):
        raise InvalidInputError(f"Expected arm_length > 0 [m] as a number, got {arm_length!r}")
    return REFERENCE_ARM_LENGTH / check_range(
        arm_length, "arm_length", 0.0, None, "[m]", lo_open=True
    )


def _mapped_pose_error(p: NDArray[np.float64], R: NDArray[np.float64]) -> Exception:
    """Why a :meth:`SwivelModel.pose_predictor` callable got a NaN psi for ``(p, R)``."""
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(R))):
        return InvalidInputError("Expected a finite hand pose, got NaN/inf")
    try:  # the comfort prior's own bound on its entries
        refuse_huge_entries(np.concatenate([np.ravel(p), np.ravel(R)])[None, :], "the hand pose")
    except InvalidInputError as exc:
        return exc
    return DegenerateGeometryError(
        f"Expected the mapped wrist off the shoulder, got position {np.asarray(p).tolist()}"
    )


class SwivelModel:
    """A trained swivel-angle model: hand pose -> elbow swivel angle psi [rad].

    Built by :func:`humanlike.learning.fit_swivel` or :func:`load_swivel`. Inputs follow the
    convention of :mod:`humanlike.datasets.features` (wrist position [m, reference scale] and
    hand rotation vector [rad] in the right-arm shoulder frame).

    An *ensemble* (``fit_swivel(..., ensemble=M)``) holds ``M`` networks of one kind and config
    that differ by their seed and share the input normalisation; it predicts the circular mean of
    their psi. With ``return_std=True`` a prediction also gives a standard deviation [rad]:
    ``sqrt((a s)^2 + b^2)`` of the members' circular spread ``s``, ``a`` and ``b`` fitted out of
    fold (:mod:`humanlike.learning.ensemble`; ``uncertainty_``). A calibrated single network
    (``ensemble=1, calibrate=True``) reports the constant ``b``; an uncalibrated ensemble
    reports the raw spread (``a = 1, b = 0``), which is over-confident on new people.

    A *residual* model (``config.base == "prior"``, :attr:`base_` a fitted
    :class:`~humanlike.datasets.ComfortPrior`) predicts ``wrap(prior(x) + network(x))``: the
    networks learn what the comfort prior leaves, and every path (batch, single sample, pose,
    standard deviation, adaptation) adds the prior's psi of the same input. The standard
    deviation is the networks' (the prior is deterministic).

    Not thread-safe: the single-sample path (:meth:`predict` of one input, :meth:`predict_one`,
    :meth:`predict_one_std`, :meth:`predict_pose`, the callable of :meth:`pose_predictor`)
    writes into work buffers that the model owns and allocates once (the packed network's and
    the packed ensemble's ``work`` arrays, the feature and clipping buffers, the LSTM's window of
    past inputs), so two threads predicting with one model at once can silently get each other's
    numbers. Give each thread its own model: ``copy.deepcopy(model)`` (own buffers, identical
    predictions) or :func:`load_swivel` per thread. Batch predictions (``predict`` of ``(n, d)``,
    :meth:`predict_demo`) allocate their arrays and share nothing. :meth:`adapt` returns a new
    model and reads this one only.

    Attributes:
        kind: ``"dcnn"``, ``"ffnn"``, ``"cfnn"`` or ``"lstm"``.
        config: The model's config dataclass (member 0's seed).
        module: The trained ``torch.nn.Module`` of member 0 (eval mode).
        members: Every member's module, ``[module, ...]`` (length 1 for a single network).
        n_features_: 6 (pose) or 3 (position only).
        x_mean_: Training-set mean of the inputs, shape ``(n_features_,)`` (Eq. 1).
        x_std_: Training-set standard deviation of the inputs, shape ``(n_features_,)``.
        psi_center_: Circular mean of the training psi [rad] (the angle head predicts offsets).
        x_lo_: Lower clipping bound of the inputs (training minimum less 5 % of the range).
        x_hi_: Upper clipping bound of the inputs (used when ``config.clip_inputs``).
        train_info_: Epochs, losses, sample counts, training time [s] (member 0; the other
            members' under ``"members"``).
        seeds_: The members' seeds.
        uncertainty_: None, or the calibration of the standard deviation: ``a`` [-], ``b``
            [rad] and how they were fitted (``source``, ``by``, ``n_folds``, ``n_frames``, the
            out-of-fold ``rmse`` and ``coverage_1sd`` / ``coverage_2sd``).
        adaptation_: None, or what :meth:`adapt` used (method, seconds, recordings, offset).
        base_: The comfort prior a residual model adds (``config.base == "prior"``), else None.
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
        *,
        extra_members: Sequence[torch.nn.Module] = (),
        seeds: Sequence[int] | None = None,
        uncertainty: dict[str, Any] | None = None,
        adaptation: dict[str, Any] | None = None,
        base: ComfortPrior | None = None,
    ) -> None:
        want = getattr(config, "base", "none")
        if want not in ("none", "prior"):
            raise InvalidInputError(
                f"Expected a trained model's config.base 'none' or 'prior', got {want!r}"
            )
        if (want == "prior") != (base is not None):
            raise InvalidInputError(
                f"Expected a ComfortPrior base exactly when config.base == 'prior', got "
                f"config.base={want!r} and base={type(base).__name__}"
            )
        if base is not None and (not isinstance(base, ComfortPrior) or len(x_mean) != 6):
            raise InvalidInputError(
                "Expected a ComfortPrior base on 6-D pose inputs (the prior needs the hand "
                f"orientation), got {type(base).__name__} with {len(x_mean)} inputs"
            )
        self.base_ = base
        self.kind = kind
        self.config = config
        self.module = module.eval()
        self.members: list[torch.nn.Module] = [self.module] + [m.eval() for m in extra_members]
        n_members = len(self.members)
        self.seeds_ = (
            [int(config.seed) + k for k in range(n_members)] if seeds is None else list(seeds)
        )
        if len(self.seeds_) != n_members:
            raise InvalidInputError(
                f"Expected one seed per member ({n_members}), got {len(self.seeds_)}"
            )
        self.x_mean_ = np.asarray(x_mean, dtype=np.float64)
        self.x_std_ = np.asarray(x_std, dtype=np.float64)
        self.n_features_ = int(self.x_mean_.shape[0])
        self.psi_center_ = float(psi_center)
        self.train_info_ = dict(train_info or {})
        self.library_version_ = library_version or _library_version()
        self.uncertainty_ = None if uncertainty is None else dict(uncertainty)
        self.adaptation_ = None if adaptation is None else dict(adaptation)
        self._window = int(getattr(config, "window", 1))
        self._fasts = [
            compile_fast(kind, m, self.x_mean_, self.x_std_, self._window) for m in self.members
        ]
        self._fast = self._fasts[0]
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
            for f in self._fasts:
                f.set_clip(self.x_lo_, self.x_hi_)  # clipped inside the fast path
            self._clip_one = False
        # DCNN / FFNN / CFNN: one Numba kernel per single prediction (None: the LSTM)
        self._net = getattr(self._fast, "single", None)
        if self._net is not None:
            for f in self._fasts:
                f.single.set_head(self._sincos, self.psi_center_)
        if self.uncertainty_ is not None:
            a, b = float(self.uncertainty_["a"]), float(self.uncertainty_["b"])
            if not (math.isfinite(a) and math.isfinite(b) and a >= 0.0 and b >= 0.0):
                raise InvalidInputError(
                    f"Expected a calibration with finite a >= 0 and b >= 0, got a={a!r}, b={b!r}"
                )
        else:
            a, b = 1.0, 0.0
        self._a, self._b = a, b
        self._has_std = n_members > 1 or self.uncertainty_ is not None
        # ensembles of packed networks: every member in one kernel call
        self._ens: K.PackedEnsemble | None = None
        if n_members > 1 and self._net is not None:
            self._ens = K.PackedEnsemble([f.single for f in self._fasts], (a, b))
        self._R0 = np.zeros((3, 3))  # rotation argument of 3-D models (unused by the kernel)
        # a residual model's prior: its parameters and work buffers for the fused kernels
        if base is not None:
            self._bw = base.as_array()
            self._bp = np.empty(3)
            self._bR = np.empty((3, 3))

    @classmethod
    def from_members(
        cls, models: Sequence[SwivelModel], uncertainty: dict[str, Any] | None = None
    ) -> SwivelModel:
        """An ensemble of trained single models of one kind, config and input normalisation.

        Args:
            models: The members (:class:`SwivelModel` of one network each), e.g. trained on the
                same data with seeds ``seed .. seed + M - 1``.
            uncertainty: The calibration (see ``uncertainty_``), or None.

        Raises:
            InvalidInputError: No models, ensembles among them, or members that differ in kind,
                config (other than the seed), inputs or normalisation.
        """
        if isinstance(models, (str, bytes)) or not isinstance(models, Sequence):
            raise InvalidInputError(
                f"Expected models as a sequence of SwivelModel, got {type(models).__name__}"
            )
        models = list(models)
        strays = [type(m).__name__ for m in models if not isinstance(m, SwivelModel)]
        if strays:
            raise InvalidInputError(f"Expected SwivelModel members, got {strays}")
        if not models or any(m.n_members != 1 for m in models):
            raise InvalidInputError(
                f"Expected one or more single-network models, got members "
                f"{[m.n_members for m in models]}"
            )
        m0 = models[0]
        ref = dict(asdict(m0.config), seed=0)
        for m in models[1:]:
            same = (
                m.kind == m0.kind
                and type(m.config) is type(m0.config)
                and dict(asdict(m.config), seed=0) == ref
                and np.array_equal(m.x_mean_, m0.x_mean_)
                and np.array_equal(m.x_std_, m0.x_std_)
                and np.array_equal(m.x_lo_, m0.x_lo_)
                and np.array_equal(m.x_hi_, m0.x_hi_)
                and m.psi_center_ == m0.psi_center_
                and m.base_ == m0.base_
            )
            if not same:
                raise InvalidInputError(
                    "Expected ensemble members of one kind, config (but the seed), input "
                    f"normalisation and psi centre; member {m!r} differs from {m0!r}"
                )
        info = dict(m0.train_info_)
        if len(models) > 1:
            info["members"] = [m.train_info_ for m in models[1:]]
        return cls(
            m0.kind,
            m0.config,
            m0.module,
            m0.x_mean_,
            m0.x_std_,
            m0.psi_center_,
            info,
            m0.library_version_,
            x_range=(m0.x_lo_, m0.x_hi_),
            extra_members=[m.module for m in models[1:]],
            seeds=[m.config.seed for m in models],
            uncertainty=uncertainty,
            base=m0.base_,
        )

    def _replace(self, members: Sequence[torch.nn.Module], **changes: Any) -> SwivelModel:
        """A new model with other member networks (and other uncertainty/adaptation)."""
        kw: dict[str, Any] = {
            "seeds": self.seeds_,
            "uncertainty": self.uncertainty_,
            "adaptation": self.adaptation_,
            "base": self.base_,
        }
        kw.update(changes)
        return SwivelModel(
            self.kind,
            self.config,
            members[0],
            self.x_mean_,
            self.x_std_,
            self.psi_center_,
            self.train_info_,
            self.library_version_,
            x_range=(self.x_lo_, self.x_hi_),
            extra_members=list(members[1:]),
            **kw,
        )

    # ------------------------------------------------------------------ info
    @property
    def n_params(self) -> int:
        """Number of trainable parameters of the network (of one member)."""
        return int(sum(p.numel() for p in self.module.parameters() if p.requires_grad))

    @property
    def n_members(self) -> int:
        """Number of networks (1 for a single model)."""
        return len(self.members)

    @property
    def has_std(self) -> bool:
        """Whether ``return_std=True`` is available (an ensemble or a calibrated model)."""
        return self._has_std

    def __repr__(self) -> str:
        extra = f", n_members={self.n_members}" if self.n_members > 1 else ""
        if self.base_ is not None:
            extra += ", base='prior'"
        return (
            f"SwivelModel(kind={self.kind!r}, n_features={self.n_features_}, "
            f"head={self.config.head!r}, n_params={self.n_params}{extra})"
        )

    # ------------------------------------------------------------------ prediction
    def _finish(self, o: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._sincos:
            return np.arctan2(o[:, 0], o[:, 1])
        return np.asarray(wrap_angle(o[:, 0] + self.psi_center_))

    def _real(self, x: ArrayLike) -> NDArray[np.float64]:
        """``x`` as float64 numbers: a float64 array as it is (the hot path), else checked."""
        if type(x) is np.ndarray and x.dtype == np.float64:
            return x
        d = self.n_features_
        return as_real_array(x, f"x to be a numeric array of shape ({d},) or (n, {d})")

    def _finish_one(self, o: NDArray[np.float64]) -> float:
        if self._sincos:
            return math.atan2(o[0], o[1])
        return wrap_scalar(o[0] + self.psi_center_)

    def _check_x(self, x: ArrayLike) -> NDArray[np.float64]:
        a = self._real(x)
        d = self.n_features_
        if a.shape != (d,) and not (a.ndim == 2 and a.shape[1] == d):
            raise InvalidInputError(
                f"Expected x to have shape ({d},) or (n, {d}) "
                f"({'[x, y, z, theta_x, theta_y, theta_z]' if d == 6 else '[x, y, z]'}), "
                f"got {a.shape}"
            )
        if not np.all(np.isfinite(a)):
            raise InvalidInputError("Expected finite inputs x, got NaN/inf")
        if a.ndim == 2 and a.shape[0] == 0:
            raise InvalidInputError(f"Expected at least one input row in x, got shape {a.shape}")
        return a

    def _refuse_nan(self, a: NDArray[np.float64]) -> NoReturn:
        """Raise why the finite input ``a (d,)`` gave a NaN psi: never return it silently.

        Only a residual model's base gives NaN for finite inputs (a wrist on the shoulder,
        entries over 1e150); its own check names the cause.
        """
        if self.base_ is not None:
            self.base_.predict(a[None, :])  # raises DegenerateGeometryError / InvalidInputError
        raise InvalidInputError(f"Expected inputs x with a defined psi, got NaN for {a.tolist()}")

    def _refuse_pose_nan(
        self, p: NDArray[np.float64], R: NDArray[np.float64], side: str = "right"
    ) -> NoReturn:
        """Raise why the hand pose ``(p, R)`` gave a NaN psi, naming the cause."""
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(R))):
            raise InvalidInputError("Expected a finite hand pose, got NaN/inf")
        if self.base_ is not None:
            self.base_.predict_pose(p, R, side=side)  # raises: degenerate or too large
        raise InvalidInputError(
            f"Expected a hand pose with a defined psi, got position {p.tolist()}"
        )

    def _need_std(self) -> None:
        if not self._has_std:
            raise InvalidInputError(
                "Expected a model with an uncertainty estimate for return_std=True (an "
                "ensemble, fit_swivel(..., ensemble=5), or a calibrated model, calibrate=True), "
                "got a single uncalibrated network"
            )

    @overload
    def predict(
        self, x: ArrayLike, *, return_std: Literal[False] = ...
    ) -> NDArray[np.float64] | float: ...

    @overload
    def predict(
        self, x: ArrayLike, *, return_std: Literal[True]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | tuple[float, float]: ...

    def predict(self, x: ArrayLike, *, return_std: bool = False) -> Any:
        """Predict psi [rad] in (-pi, pi] from model inputs.

        Args:
            x: One input ``(d,)`` or a batch ``(n, d)``, ``d = n_features_`` (6:
                ``[x, y, z, theta_x, theta_y, theta_z]`` [m, rad]; 3: ``[x, y, z]``), in the
                convention of :mod:`humanlike.datasets.features`. For the LSTM the rows of a batch
                are consecutive samples of one recording; a single input is appended to the
                online history (see :meth:`reset`).
            return_std: Also return the standard deviation of each prediction [rad] (see the
                class docstring; needs :attr:`has_std`).

        Returns:
            A float for one input, shape ``(n,)`` for a batch; with ``return_std`` the pair
            ``(psi, std)`` of two floats or two ``(n,)`` arrays.

        Raises:
            InvalidInputError: Wrong shape, an empty batch or non-finite values; ``return_std``
                of a model without an uncertainty estimate; for a residual model, entries over
                1e150 (the prior's bound).
            DegenerateGeometryError: A residual model's input with the wrist on the shoulder
                (one sample as a batch: never a NaN psi).
        """
        a = self._real(x)
        if a.shape == self._ones.shape:
            # one sample: a cheap finiteness test (the sum of finite inputs is finite; an
            # overflowing sum of finite ones goes on); a NaN psi is explained, never returned
            if not math.isfinite(a.dot(self._ones)):
                self._check_x(a)
            if return_std:
                self._need_std()
                v = self.predict_one_std(a)
                if v[0] != v[0]:
                    self._refuse_nan(a)
                return v
            psi = self.predict_one(a)
            if psi != psi:
                self._refuse_nan(a)
            return psi
        a = self._check_x(a)
        if return_std:
            self._need_std()
            return self._predict_rows_std(a)
        return self._predict_rows(a)

    def _base_rows(self, a: NDArray[np.float64]) -> NDArray[np.float64] | float:
        """The base prior's psi [rad] of the rows ``a (n, d)`` (0.0 without a base)."""
        if self.base_ is None:
            return 0.0
        return np.asarray(self.base_.predict(a), dtype=np.float64)

    def _member_rows(self, a: NDArray[np.float64]) -> NDArray[np.float64]:
        """Every member's psi [rad] for the rows ``a (n, d)``, shape ``(M, n)``."""
        base = self._base_rows(a)
        if self._clip:
            a = np.clip(a, self.x_lo_, self.x_hi_)
        if self.kind == "lstm":
            Z = lstm_windows((a - self.x_mean_) / self.x_std_, self._window)
            P = np.stack([self._finish(f.predict_batch(Z)) for f in self._fasts])
        else:
            P = np.stack([self._finish(f.predict_batch(a)) for f in self._fasts])
        return P if self.base_ is None else np.asarray(wrap_angle(P + base))

    def _predict_rows(self, a: NDArray[np.float64]) -> NDArray[np.float64]:
        if len(self._fasts) > 1:
            return E.circular_stats(self._member_rows(a))[0]
        base = self._base_rows(a)
        if self._clip:
            a = np.clip(a, self.x_lo_, self.x_hi_)
        if self.kind == "lstm":
            Z = lstm_windows((a - self.x_mean_) / self.x_std_, self._window)
            psi = self._finish(self._fast.predict_batch(Z))
        else:
            psi = self._finish(self._fast.predict_batch(a))
        return psi if self.base_ is None else np.asarray(wrap_angle(psi + base))

    def _predict_rows_std(
        self, a: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if len(self._fasts) == 1:
            psi = self._predict_rows(a)
            return psi, np.full(psi.shape, self._b)
        mu, spread = E.circular_stats(self._member_rows(a))
        return mu, E.calibrated_std(spread, self._a, self._b)

    def predict_one(self, x: NDArray[np.float64]) -> float:
        """Fast single-sample path: ``x`` a float64 array ``(d,)``, trusted (no validation).

        An ensemble gives the circular mean of its members (one kernel call for all); a
        residual model adds its prior's psi (one more compiled call). Writes into the model's
        work buffers: one thread per model (see the class docstring).
        """
        if self.base_ is not None:
            e = self._ens
            if e is not None:
                return K.res_ens_x_psi(
                    x, e.fpar, e.ipar, e.work, e.eo, self._bw, self._bp, self._bR
                )
            net = self._net
            if net is not None:
                return K.res_x_psi(x, net.fpar, net.ipar, net.work, self._bw, self._bp, self._bR)
            return wrap_scalar(self._net_one(x) + self.base_.predict_one(x))  # the LSTM
        return self._net_one(x)

    def _net_one(self, x: NDArray[np.float64]) -> float:
        """:meth:`predict_one` of the networks alone (without a residual model's base)."""
        e = self._ens
        if e is not None:
            return K.ens_x_psi(x, e.fpar, e.ipar, e.work, e.eo)
        net = self._net
        if net is not None:
            return K.x_psi(x, net.fpar, net.ipar, net.work)
        if self._clip_one:  # maximum + minimum with out=: less than half the cost of np.clip
            x = np.minimum(np.maximum(x, self.x_lo_, out=self._xc), self.x_hi_, out=self._xc)
        if len(self._fasts) == 1:
            return self._finish_one(self._fast.predict_one(x))
        return self._lstm_members_one(x)[0]

    def _lstm_members_one(self, x: NDArray[np.float64]) -> tuple[float, float]:
        """(psi, calibrated std) of an ensemble without packed networks (LSTM), one sample."""
        P = np.array([[self._finish_one(f.predict_one(x))] for f in self._fasts])
        mu, spread = E.circular_stats(P)
        return float(mu[0]), float(E.calibrated_std(spread, self._a, self._b)[0])

    def predict_one_std(self, x: NDArray[np.float64]) -> tuple[float, float]:
        """:meth:`predict_one` and the standard deviation [rad]: ``(psi, std)``.

        ``x`` a float64 array ``(d,)``, trusted; one kernel call for a packed ensemble. Same
        thread rule as :meth:`predict_one`.

        Raises:
            InvalidInputError: The model has no uncertainty estimate (:attr:`has_std`).
        """
        if self.base_ is not None:
            e = self._ens
            if e is not None:
                return K.res_ens_x_psi_std(
                    x, e.fpar, e.ipar, e.work, e.eo, e.cal, self._bw, self._bp, self._bR
                )
            psi, sd = self._net_one_std(x)
            return wrap_scalar(psi + self.base_.predict_one(x)), sd
        return self._net_one_std(x)

    def _net_one_std(self, x: NDArray[np.float64]) -> tuple[float, float]:
        """:meth:`predict_one_std` of the networks alone."""
        e = self._ens
        if e is not None:
            return K.ens_x_psi_std(x, e.fpar, e.ipar, e.work, e.eo, e.cal)
        if not self._has_std:
            self._need_std()
        if len(self._fasts) == 1:
            return self._net_one(x), self._b
        if self._clip_one:
            x = np.minimum(np.maximum(x, self.x_lo_, out=self._xc), self.x_hi_, out=self._xc)
        return self._lstm_members_one(x)

    def reset(self) -> None:
        """Forget the online history (LSTM); a no-op for the other models."""
        for f in self._fasts:
            if hasattr(f, "reset"):
                f.reset()

    def predict_pose(
        self,
        position: ArrayLike,
        rotation: ArrayLike | None = None,
        *,
        side: str = "right",
        arm_length: float | None = None,
        return_std: bool = False,
    ) -> Any:
        """Predict psi [rad] from a hand pose in the shoulder frame (the control loop's path).

        Args:
            position: Wrist centre relative to the shoulder centre in the shoulder frame (x
                forward, y left, z up) [m], shape ``(3,)``, at human scale.
            rotation: Hand orientation in the shoulder frame, shape ``(3, 3)`` (hand frame of
                :mod:`humanlike.datasets.features`); required by 6-D models, ignored by 3-D ones.
            side: ``"right"`` or ``"left"`` arm (left poses are mirrored, psi negated).
            arm_length: Upper arm + forearm [m] of the arm; default the reference human arm
                (0.563 m, no scaling).
            return_std: Return ``(psi, std)`` [rad] (needs :attr:`has_std`).

        Returns:
            psi [rad] in (-pi, pi] (gravity-down reference, right-hand rule about S -> W), a
            float; with ``return_std`` the pair ``(psi, std)``.

        Raises:
            InvalidInputError: Wrong shapes, non-finite values, or a missing rotation;
                ``return_std`` of a model without an uncertainty estimate; for a residual
                model, entries over 1e150.
            DegenerateGeometryError: A residual model's pose with the wrist on the shoulder.
        """
        p = (
            position
            if type(position) is np.ndarray and position.dtype == np.float64
            else as_real_array(position, "position to be a numeric array of shape (3,) [m]")
        )
        if p.shape != (3,):
            raise InvalidInputError(f"Expected position to have shape (3,), got {p.shape}")
        R = self._R0
        if self.n_features_ == 6:
            if rotation is None:
                raise InvalidInputError(
                    "Expected a hand rotation (3, 3): this model uses 6-D pose inputs"
                )
            R = (
                rotation
                if type(rotation) is np.ndarray and rotation.dtype == np.float64
                else as_real_array(rotation, "rotation to be a numeric array of shape (3, 3)")
            )
            if R.shape != (3, 3):
                raise InvalidInputError(f"Expected rotation to have shape (3, 3), got {R.shape}")
        if side == "left":
            mirror = True
        elif side == "right":
            mirror = False
        else:
            raise InvalidInputError(f"Expected side 'right' or 'left', got {side!r}")
        if return_std:
            self._need_std()
        s = _length_scale(arm_length)
        # one compiled layout per kernel argument type: C-contiguous (free when it already is)
        p = np.ascontiguousarray(p)
        R = np.ascontiguousarray(R)
        e = None if self.base_ is not None else self._ens
        if e is not None:
            psi, sd = K.ens_pose_psi_std(
                p, R, s, mirror, e.fpar, e.ipar, e.work, e.eo, e.cal, e.xbuf
            )
            if math.isnan(psi):
                self._refuse_pose_nan(p, R, side)
            return (psi, sd) if return_std else psi
        net = None if self.base_ is not None else self._net
        if net is not None:
            psi = K.pose_psi(p, R, s, mirror, net.fpar, net.ipar, net.work)
            if math.isnan(psi):
                self._refuse_pose_nan(p, R, side)
            return (psi, self._b) if return_std else psi
        x = self._x1
        if not K.pose_features(p, R, s, mirror, x):
            self._refuse_pose_nan(p, R, side)
        if return_std:
            psi, sd = self.predict_one_std(x)
        else:
            psi = self.predict_one(x)
        if psi != psi:
            self._refuse_pose_nan(p, R, side)
        psi = -psi if mirror else psi
        return (psi, sd) if return_std else psi

    def pose_predictor(
        self,
        position_scale: float = 1.0,
        hand_offset: ArrayLike = (0.0, 0.0, 0.0),
        origin: ArrayLike = (0.0, 0.0, 0.0),
        rotation_offset: ArrayLike | None = None,
        *,
        side: str = "right",
        arm_length: float | None = None,
        return_std: bool = False,
    ):
        """A compiled ``psi(p, R)`` for a pose mapped into the shoulder frame, or None (LSTM).

        ``psi(p, R)`` is :meth:`predict_pose` of the hand pose
        ``(position_scale * p + R @ hand_offset - origin, R @ rotation_offset)`` in one kernel
        call (the identity map by default), for trusted inputs: float64 ``p (3,)`` and
        ``R (3, 3)``, C-contiguous (other layouts are correct but compile once more). It raises
        InvalidInputError for a non-finite pose or entries over 1e150, DegenerateGeometryError
        for a residual model's wrist mapped onto the shoulder (never a NaN psi). With
        ``return_std`` it returns ``(psi, std)`` [rad] (needs :attr:`has_std`). The callable
        shares the model's work buffer: use it from one thread, or build it from a copy per
        thread. Used by
        :class:`humanlike.control.teleop.HumanSwivelSource` in the 1 kHz loop.

        Returns:
            The callable, or None where the model has no compiled single-sample path.
        """
        net = self._net
        if net is None:
            return None
        if side not in ("right", "left"):
            raise InvalidInputError(f"Expected side 'right' or 'left', got {side!r}")
        if return_std:
            self._need_std()
        scale, offset, org, Q = check_pose_mapping(
            position_scale, hand_offset, origin, rotation_offset
        )
        pre = np.zeros(K.PRE_SIZE)
        pre[0] = scale
        pre[1:4] = offset
        pre[4:7] = org
        pre[7] = float(Q is None)
        pre[8:17] = (np.eye(3) if Q is None else Q).ravel()
        s = _length_scale(arm_length)
        mirror = side == "left"
        if self.base_ is not None:
            return self._residual_pose_predictor(pre, s, mirror, return_std)
        e = self._ens
        if e is not None:
            efpar, eipar, ework, eo, cal, xbuf = e.fpar, e.ipar, e.work, e.eo, e.cal, e.xbuf
            ekern = K.ens_mapped_pose_psi_std

            def psi_std(p: NDArray[np.float64], R: NDArray[np.float64]) -> tuple[float, float]:
                v = ekern(p, R, pre, s, mirror, efpar, eipar, ework, eo, cal, xbuf)
                if v[0] != v[0]:
                    raise _mapped_pose_error(p, R)
                return v

            def psi_mean(p: NDArray[np.float64], R: NDArray[np.float64]) -> float:
                v = ekern(p, R, pre, s, mirror, efpar, eipar, ework, eo, cal, xbuf)[0]
                if v != v:
                    raise _mapped_pose_error(p, R)
                return v

            return psi_std if return_std else psi_mean
        fpar, ipar, work = net.fpar, net.ipar, net.work
        kern = K.mapped_pose_psi
        b = self._b

        def psi(p: NDArray[np.float64], R: NDArray[np.float64]) -> float:
            v = kern(p, R, pre, s, mirror, fpar, ipar, work)
            if v != v:
                raise _mapped_pose_error(p, R)
            return v

        def psi_b(p: NDArray[np.float64], R: NDArray[np.float64]) -> tuple[float, float]:
            return psi(p, R), b

        return psi_b if return_std else psi

    def _residual_pose_predictor(self, pre, s, mirror, return_std):
        """:meth:`pose_predictor` of a residual model (packed networks): map, features,
        networks and prior in one kernel call (its arguments packed: ``pre`` with the length
        scale and the mirror flag appended, one scratch array for the features and the prior).
        """
        pre = np.concatenate([pre, [s, 1.0 if mirror else 0.0]])
        scratch = np.empty(self.n_features_ + 12)
        bw = self._bw
        e = self._ens
        if e is not None:
            efpar, eipar, ework, eo, cal = e.fpar, e.ipar, e.work, e.eo, e.cal
            ekern = K.res_ens_mapped_pose_psi_std

            def psi_std(p: NDArray[np.float64], R: NDArray[np.float64]) -> tuple[float, float]:
                v = ekern(p, R, pre, efpar, eipar, ework, eo, cal, bw, scratch)
                if v[0] != v[0]:
                    raise _mapped_pose_error(p, R)
                return v

            def psi_mean(p: NDArray[np.float64], R: NDArray[np.float64]) -> float:
                return psi_std(p, R)[0]

            return psi_std if return_std else psi_mean
        net = self._net
        assert net is not None  # pose_predictor returns None before this without one
        fpar, ipar, work = net.fpar, net.ipar, net.work
        kern = K.res_mapped_pose_psi
        b = self._b

        def psi(p: NDArray[np.float64], R: NDArray[np.float64]) -> float:
            v = kern(p, R, pre, fpar, ipar, work, bw, scratch)
            if v != v:
                raise _mapped_pose_error(p, R)
            return v

        def psi_b(p: NDArray[np.float64], R: NDArray[np.float64]) -> tuple[float, float]:
            return psi(p, R), b

        return psi_b if return_std else psi

    def predict_demo(self, demo: Demonstration, *, return_std: bool = False) -> Any:
        """Predicted geometric psi [rad] for every sample of a demonstration, shape ``(n,)``.

        Computes the demonstration's features; for a left arm the mirrored prediction is
        negated back, so the result compares directly with ``demo.psi()``. With
        ``return_std`` the pair ``(psi, std)`` of ``(n,)`` arrays [rad].
        """
        X = demo.features(self.n_features_ == 6)
        if return_std:
            self._need_std()
            psi, sd = self._predict_rows_std(X)
            return (-psi if demo.side == "left" else psi), sd
        psi = self._predict_rows(X)
        return -psi if demo.side == "left" else psi

    def torch_forward(self, x: ArrayLike) -> NDArray[np.float64]:
        """The same prediction through the eager PyTorch modules (for checks and benchmarks)."""
        a = np.atleast_2d(self._check_x(x))
        base = self._base_rows(a)
        if self._clip:
            a = np.clip(a, self.x_lo_, self.x_hi_)
        inp = torch.as_tensor(
            network_input(self.kind, a, self.x_mean_, self.x_std_, self._window),
            dtype=torch.float32,
        )
        with torch.no_grad():
            P = [self._finish(m(inp).double().numpy()) for m in self.members]
        if self.base_ is not None:
            P = [np.asarray(wrap_angle(q + base)) for q in P]
        return P[0] if len(P) == 1 else E.circular_stats(np.stack(P))[0]

    # ------------------------------------------------------------------ adaptation
    def _adapt_blocks(
        self, blocks: Sequence[E.AdaptationBlock]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Network inputs, the networks' target psi [rad] (less a residual model's base) and
        the networks' current predictions [rad] of the frames.
        """
        use6 = self.n_features_ == 6
        inputs, ys, preds = [], [], []
        for blk in blocks:
            X = blk.demo.features(use6)[: blk.n_window]
            y = blk.demo.target_psi()[: blk.n_window][blk.idx]
            pred = self._predict_rows(X)[blk.idx]
            if self.base_ is not None:  # the networks adapt to the residual
                b = np.asarray(self.base_.predict(X[blk.idx]), dtype=np.float64)
                y = np.asarray(wrap_angle(y - b))
                pred = np.asarray(wrap_angle(pred - b))
            preds.append(pred)
            if self._clip:
                X = np.clip(X, self.x_lo_, self.x_hi_)
            inputs.append(
                network_input(self.kind, X, self.x_mean_, self.x_std_, self._window)[blk.idx]
            )
            ys.append(y)
        return np.concatenate(inputs), np.concatenate(ys), np.concatenate(preds)

    def _adapted_members(
        self,
        data: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
        opts: tuple[Any, ...],
    ) -> tuple[list[torch.nn.Module], float]:
        """Adapted copies of the members and the offset added [rad] (see :meth:`adapt`)."""
        inputs, y, pred = data
        method, epochs, lr, anchor, layers, seed = opts
        members = [copy.deepcopy(m) for m in self.members]
        offset = 0.0
        if method in ("offset", "offset+finetune"):
            r = np.asarray(angle_diff(y, pred))
            offset = float(np.arctan2(np.sin(r).mean(), np.cos(r).mean()))
            for m in members:
                E.shift_output(m, self.kind, self.config.head, offset)
        if method in ("finetune", "offset+finetune"):
            if self._sincos:
                t = np.stack([np.sin(y), np.cos(y)], axis=1)
            else:
                t = np.asarray(wrap_angle(y - self.psi_center_))[:, None]
            members = [
                E.finetune(
                    m,
                    self.kind,
                    inputs,
                    t,
                    self.config.head,
                    epochs=epochs,
                    lr=lr,
                    anchor=anchor,
                    layers=layers,
                    batch_size=int(self.config.batch_size),
                    seed=seed + k,
                )
                for k, m in enumerate(members)
            ]
        return members, offset

    def adapt(
        self,
        demos: Demonstration | Sequence[Demonstration],
        *,
        seconds: float = 30.0,
        method: str = "offset+finetune",
        epochs: int = 10,
        lr: float = 3e-4,
        anchor: float = 0.0,
        layers: str = "all",
        rate: float = 25.0,
        min_seconds: float = 3.0,
        recalibrate: bool | str = True,
        seed: int = 0,
    ) -> SwivelModel:
        """A copy of this model adapted to a new person from a little of their motion.

        Uses the first ``seconds`` of ``demos`` (in the order given; their well-conditioned
        frames at most ``rate`` Hz, :func:`humanlike.learning.ensemble.adaptation_frames`).
        ``method``: ``"offset"`` adds the circular mean of the residual psi (a person's constant
        offset) to every member; ``"finetune"`` trains a copy of every member for ``epochs``
        passes (Adam ``lr``, eval mode, ``anchor`` pulling toward the original weights,
        ``layers`` ``"all"`` or ``"last"``); ``"offset+finetune"`` (default) does both in that
        order. The input normalisation and clipping range stay the original ones. This model is
        not changed. The defaults (offset, then 10 gentle epochs at lr 3e-4 on every layer) are
        what measured best on ue_adl, leave-one-subject-out (``examples/swivel_people.py``):
        longer fine-tuning (30 epochs at 1e-3) was as good on most people but doubled the error
        of one, on poses outside the adaptation data.

        With ``recalibrate`` (and an uncertainty estimate), ``b`` of the standard deviation is
        refitted (``a`` kept) on the adaptation's own out-of-fold errors: the adaptation is
        repeated with part of its frames held out, and the held-out frames' errors are the
        sample. ``"recording"`` holds out each recording in turn (at most 5 folds; pessimistic
        when the recordings are different tasks), ``"halves"`` the first and the second half of
        every recording (also used for a single recording).

        Args:
            demos: One or more demonstrations of the new person (any side; left arms are
                mirrored as in training). 6-D models need hand orientations.
            seconds: Motion budget [s] (at most this much of the recordings is read).
            method: ``"offset"``, ``"finetune"`` or ``"offset+finetune"``.
            epochs: Fine-tuning passes over the adaptation frames.
            lr: Fine-tuning learning rate (Adam).
            anchor: Weight of ``sum ||w - w_0||^2`` in the fine-tuning loss.
            layers: ``"all"`` or ``"last"`` (output layer(s)) weights fine-tuned.
            rate: Highest frame rate used [Hz].
            min_seconds: Least well-conditioned motion [s] accepted.
            recalibrate: Refit the standard deviation's floor ``b`` (see above): False,
                ``"halves"``, ``"recording"``; True means ``"halves"``.
            seed: Seed of the fine-tuning's shuffling (member ``k``: ``seed + k``).

        Returns:
            The adapted :class:`SwivelModel` (``adaptation_`` says what was used).

        Raises:
            InvalidInputError: Bad options, data that is not demonstrations, position-only
                recordings for a 6-D model, or fewer than ``min_seconds`` of well-conditioned
                motion in the first ``seconds``.
        """
        if method not in E.ADAPT_METHODS:
            raise InvalidInputError(f"Expected method in {E.ADAPT_METHODS}, got {method!r}")
        if layers not in ("all", "last"):
            raise InvalidInputError(f"Expected layers 'all' or 'last', got {layers!r}")
        least = 0 if method == "offset" else 1  # fine-tuning for 0 epochs does nothing
        if not (isinstance(epochs, int) and not isinstance(epochs, bool) and epochs >= least):
            raise InvalidInputError(
                f"Expected epochs an integer >= {least} for method {method!r}, got {epochs!r}"
            )
        if not (isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed <= MAX_SEED):
            raise InvalidInputError(f"Expected seed an integer in 0..{MAX_SEED}, got {seed!r}")
        if not (math.isfinite(lr) and lr > 0 and math.isfinite(anchor) and anchor >= 0):
            raise InvalidInputError(f"Expected lr > 0 and anchor >= 0, got {lr!r}, {anchor!r}")
        if recalibrate not in (True, False, "halves", "recording"):
            raise InvalidInputError(
                f"Expected recalibrate True, False, 'halves' or 'recording', got {recalibrate!r}"
            )
        blocks, info = E.adaptation_frames(
            demos, seconds=seconds, min_seconds=min_seconds, rate=rate
        )
        opts = (method, epochs, lr, anchor, layers, seed)
        members, offset = self._adapted_members(self._adapt_blocks(blocks), opts)
        info.update(
            method=method, offset=offset, epochs=epochs, lr=lr, anchor=anchor, layers=layers,
            rate=rate,
        )  # fmt: skip
        unc = self.uncertainty_
        if recalibrate and self._has_std:
            split = recalibrate if isinstance(recalibrate, str) else "halves"
            unc = self._adaptation_calibration(self._adaptation_oof(blocks, opts, split))
        return self._replace(members, uncertainty=unc, adaptation=info)

    def _adaptation_oof(
        self, blocks: list[E.AdaptationBlock], opts: tuple[Any, ...], split: str
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], str, int]:
        """Out-of-fold errors [rad] and spreads [rad] of an adaptation, the split, n folds."""
        if split == "recording" and len(blocks) >= 2:
            k = min(5, len(blocks))
            parts = [[b for i, b in enumerate(blocks) if i % k == f] for f in range(k)]
        else:  # the first and the second half of every recording
            split = "halves"
            parts = [[], []]
            for b in blocks:
                n = max(1, b.idx.size // 2)
                parts[0].append(E.AdaptationBlock(b.demo, b.n_window, b.idx[:n]))
                parts[1].append(E.AdaptationBlock(b.demo, b.n_window, b.idx[n:]))
        use6 = self.n_features_ == 6
        errs, spreads = [], []
        for f, held in enumerate(parts):
            rest = [b for g, p in enumerate(parts) if g != f for b in p if b.idx.size]
            held = [b for b in held if b.idx.size]
            if not rest or not held:
                continue
            members, _ = self._adapted_members(self._adapt_blocks(rest), opts)
            fold = self._replace(members, uncertainty=None, adaptation=None)
            y = np.concatenate([b.demo.target_psi()[: b.n_window][b.idx] for b in held])
            P = np.concatenate(
                [fold._member_rows(b.demo.features(use6)[: b.n_window])[:, b.idx] for b in held],
                axis=1,
            )
            mu, sp = E.circular_stats(P)
            errs.append(np.asarray(angle_diff(mu, y)))
            spreads.append(sp)
        s = np.concatenate(spreads)
        return np.concatenate(errs), np.where(np.isfinite(s), s, np.pi), split, len(parts)

    def _adaptation_calibration(
        self, oof: tuple[NDArray[np.float64], NDArray[np.float64], str, int]
    ) -> dict[str, Any]:
        """``uncertainty_`` refitted on out-of-fold errors of the adaptation (``a`` kept)."""
        e, s, split, n_folds = oof
        return E.uncertainty_info(
            e,
            s,
            a=self._a,
            method=(self.uncertainty_ or {}).get("method", "coverage"),
            source="adaptation out-of-fold",
            by=split,
            n_folds=n_folds,
            before=self.uncertainty_,
        )

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Write the model to one ``.safetensors`` file (weights + JSON metadata, no pickle).

        Atomic: written to a temporary file in the same folder, then renamed over ``path``
        (an interruption leaves the old file or none, never a torn one).

        Returns:
            The path written.

        Raises:
            InvalidInputError: ``path`` is a folder, or its folder is missing or not writable.
        """
        from safetensors.torch import save_file

        p = check_output_file(as_path(path, "path"), "path")
        tensors = {
            f"module.{k}": v.detach().contiguous() for k, v in self.module.state_dict().items()
        }
        for i, m in enumerate(self.members[1:], start=1):
            tensors.update(
                {f"member{i}.{k}": v.detach().contiguous() for k, v in m.state_dict().items()}
            )
        tensors["x_mean"] = torch.as_tensor(self.x_mean_, dtype=torch.float64)
        tensors["x_std"] = torch.as_tensor(self.x_std_, dtype=torch.float64)
        tensors["x_lo"] = torch.as_tensor(self.x_lo_, dtype=torch.float64)
        tensors["x_hi"] = torch.as_tensor(self.x_hi_, dtype=torch.float64)
        meta: dict[str, Any] = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION if self.n_members > 1 else 1,
            "library_version": self.library_version_,
            "kind": self.kind,
            "config": asdict(self.config),
            "n_features": self.n_features_,
            "psi_center": self.psi_center_,
            "train_info": self.train_info_,
        }
        if self.n_members > 1:
            meta["ensemble"] = {"n_members": self.n_members, "seeds": self.seeds_}
        if self.uncertainty_ is not None:
            meta["uncertainty"] = self.uncertainty_
        if self.adaptation_ is not None:
            meta["adaptation"] = self.adaptation_
        if self.base_ is not None:
            meta["base"] = self.base_.to_dict()
        with atomic_path(p) as tmp:
            save_file(tensors, str(tmp), metadata={"humanlike": json.dumps(meta)})
        return p


def _member_module(p: Path, kind: str, n_features: int, cfg: SwivelConfig, state, label: str):
    """A network of ``kind`` with the weights ``state``, or ModelFileError saying what is off.

    Every tensor must have the network's own dtype and shape and be finite; a BatchNorm
    running variance must be >= 0 (a negative one is a NaN under the square root).
    """
    module = build_module(kind, n_features, cfg)
    expected = module.state_dict()
    if set(state) != set(expected):
        raise ModelFileError(
            f"{p}: weights{label} do not match a {kind} network: missing "
            f"{sorted(set(expected) - set(state))}, unexpected {sorted(set(state) - set(expected))}"
        )
    bad = [k for k in expected if tuple(expected[k].shape) != tuple(state[k].shape)]
    if bad:
        raise ModelFileError(
            f"{p}: weight shapes{label} do not match the stored config for {bad[:5]} (e.g. "
            f"{bad[0]}: expected {tuple(expected[bad[0]].shape)}, got {tuple(state[bad[0]].shape)})"
        )
    for k, ref in expected.items():
        t = state[k]
        if t.dtype != ref.dtype:
            raise ModelFileError(
                f"{p}: weight {k!r}{label}: expected dtype {ref.dtype}, got {t.dtype}"
            )
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            raise ModelFileError(f"{p}: weight {k!r}{label}: expected finite values, got NaN/inf")
        if k.endswith("running_var") and bool((t < 0).any()):
            raise ModelFileError(
                f"{p}: weight {k!r}{label}: expected a running variance >= 0, got {float(t.min())}"
            )
    module.load_state_dict(state)
    return module


# the config fields that decide a prediction but not the weights' shapes (the head and the
# architecture are checked against those): a file must store them, a default would silently
# change the model
_PREDICTION_FIELDS = {
    "dcnn": ("clip_inputs",),
    "ffnn": ("clip_inputs",),
    "cfnn": ("clip_inputs",),
    "lstm": ("clip_inputs", "window"),
}


def _file_config(p: Path, kind: str, stored: object) -> SwivelConfig:
    """The config stored in a model file, every field checked (ModelFileError naming it)."""
    if not isinstance(stored, dict):
        raise ModelFileError(f"{p}: expected config as a JSON object, got {type(stored).__name__}")
    missing = [k for k in _PREDICTION_FIELDS[kind] if k not in stored]
    if missing:
        raise ModelFileError(f"{p}: config lacks {missing}, which a {kind} prediction needs")
    cls = config_class(kind)
    names = {f.name for f in fields(cls)}
    stored = dict(stored)
    stored.setdefault("base", "none")  # files from before residual models
    cfg = cls(**{k: v for k, v in stored.items() if k in names})
    try:
        return check_config(cfg, trained=True)
    except InvalidInputError as exc:
        raise ModelFileError(f"{p}: bad config field: {exc}") from None


def _file_stats(p: Path, tensors: dict[str, torch.Tensor], n_features: int):
    """``x_mean, x_std, (x_lo, x_hi)`` of a model file: float64 ``(n_features,)``, checked."""
    out = {}
    for name in ("x_mean", "x_std", "x_lo", "x_hi"):
        if name not in tensors:
            raise ModelFileError(f"{p}: incomplete model file, missing tensor {name!r}")
        t = tensors.pop(name)
        if t.dtype != torch.float64 or tuple(t.shape) != (n_features,):
            raise ModelFileError(
                f"{p}: expected {name} float64 of shape ({n_features},) (n_features), got "
                f"{t.dtype} of shape {tuple(t.shape)}"
            )
        out[name] = t.numpy()
    mean, std, lo, hi = out["x_mean"], out["x_std"], out["x_lo"], out["x_hi"]
    if not np.all(np.isfinite(mean)):
        raise ModelFileError(f"{p}: expected a finite x_mean, got {mean}")
    if not np.all(np.isfinite(std) & (std > 0)):
        raise ModelFileError(f"{p}: expected a finite x_std > 0, got {std}")
    # the clipping range may be unbounded (-inf, inf), never NaN, empty or beyond infinity
    if not np.all((lo <= hi) & (lo < np.inf) & (hi > -np.inf)):
        raise ModelFileError(
            f"{p}: expected a clipping range x_lo <= x_hi (not NaN), got x_lo {lo}, x_hi {hi}"
        )
    return mean, std, (lo, hi)


def _is_int(v: object) -> TypeGuard[int]:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_real(v: object) -> TypeGuard[float]:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _file_meta(p: Path, meta: dict[str, Any]) -> tuple[int, float, int, list[int] | None]:
    """``n_features, psi_center, n_members, seeds`` of a model file's JSON, types checked."""
    n_features = meta.get("n_features")
    if not (_is_int(n_features) and n_features in (3, 6)):
        raise ModelFileError(f"{p}: expected n_features 3 or 6, got {n_features!r}")
    psi_center = meta.get("psi_center")
    if not (_is_real(psi_center) and abs(psi_center) <= math.pi):
        raise ModelFileError(f"{p}: expected psi_center a number in [-pi, pi], got {psi_center!r}")
    for key, kinds in (
        ("train_info", (dict,)),
        ("uncertainty", (dict,)),
        ("adaptation", (dict,)),
        ("library_version", (str,)),
    ):
        v = meta.get(key)
        if v is not None and not isinstance(v, kinds):
            raise ModelFileError(
                f"{p}: expected {key} as a JSON {'object' if dict in kinds else 'string'} or "
                f"absent, got {type(v).__name__}"
            )
    unc = meta.get("uncertainty")
    if unc is not None and not all(_is_real(unc.get(k)) and unc[k] >= 0 for k in ("a", "b")):
        raise ModelFileError(
            f"{p}: bad ensemble or uncertainty metadata: expected uncertainty a and b finite "
            f"numbers >= 0, got a={unc.get('a')!r}, "
            f"b={unc.get('b')!r}"
        )
    ens = meta.get("ensemble", {"n_members": 1})
    if not isinstance(ens, dict):
        raise ModelFileError(f"{p}: expected ensemble as a JSON object, got {type(ens).__name__}")
    n_members = ens.get("n_members")
    if not (_is_int(n_members) and n_members >= 1):
        raise ModelFileError(f"{p}: expected ensemble n_members an integer >= 1, got {n_members!r}")
    seeds = ens.get("seeds")
    if seeds is not None:
        if not (
            isinstance(seeds, list)
            and len(seeds) == n_members
            and all(_is_int(s) and 0 <= s <= MAX_SEED for s in seeds)
        ):
            raise ModelFileError(
                f"{p}: expected ensemble seeds a list of {n_members} integers in "
                f"0..{MAX_SEED}, got {seeds!r}"
            )
        seeds = list(seeds)
    return n_features, float(psi_center), n_members, seeds


def _check_predictions(p: Path, model: SwivelModel) -> None:
    """Both prediction paths finite on three inputs inside the training statistics."""
    X = model.x_mean_ + np.array([[-1.0], [0.0], [1.0]]) * model.x_std_
    with np.errstate(all="ignore"):
        batch = model.predict(X)
        model.reset()
        one = np.array([model.predict(x) for x in X])
        model.reset()
    if not (np.all(np.isfinite(batch)) and np.all(np.isfinite(one))):
        raise ModelFileError(
            f"{p}: expected finite predictions, got batch {batch} and single-sample {one} on "
            "inputs at x_mean and x_mean +- x_std: the weights overflow"
        )


def load_swivel(path: str | Path) -> SwivelModel:
    """Load a model written by :meth:`SwivelModel.save` (format version 1 or 2), or a shipped one.

    Everything stored is checked before use: every tensor's dtype, shape and finiteness
    (``x_std > 0``, a BatchNorm running variance >= 0, ``x_lo <= x_hi``), every config value's
    type and range (:func:`humanlike.learning.models.check_config`), the JSON's types, and
    finally that both prediction paths give finite numbers on inputs at the training mean.

    Args:
        path: A model file, or the name of a model that ships with humanlike
            (:data:`humanlike.learning.shipped.SHIPPED`: ``"human"``, trained on real people;
            its model card ``human.md`` lies beside it). An existing file of that name wins.

    Raises:
        ModelFileError: A path that is not one (not a str or os.PathLike), a missing,
            truncated or corrupt file, not a humanlike swivel model, an unsupported format
            version, a stored value of the wrong type, shape or range (named in the message),
            weights that do not match the stored config, ensemble members missing, or a bad
            uncertainty calibration or base prior.
    """
    from safetensors import safe_open

    if not isinstance(path, (str, os.PathLike)):
        raise ModelFileError(
            f"Expected a model file path or a shipped model's name, got {type(path).__name__} "
            f"{path!r}"
        )
    p = Path(path)
    if not p.is_file() and isinstance(path, str):
        p = shipped_path(path) or p
    if not p.is_file():
        known = ", ".join(repr(n) for n in SHIPPED)
        raise ModelFileError(f"{p}: no such model file (shipped models by name: {known})")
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
    if not isinstance(meta, dict):
        raise ModelFileError(
            f"{p}: expected the humanlike metadata to be a JSON object, got {type(meta).__name__}"
        )
    if meta.get("format") != FORMAT:
        raise ModelFileError(f"{p}: expected format {FORMAT!r}, got {meta.get('format')!r}")
    if meta.get("format_version") not in _READ_VERSIONS:
        raise ModelFileError(
            f"{p}: format version {meta.get('format_version')!r}, this humanlike reads versions "
            f"{', '.join(map(str, _READ_VERSIONS))}; re-train or upgrade humanlike (file written "
            f"by humanlike {meta.get('library_version')})"
        )
    kind = meta.get("kind")
    if not (isinstance(kind, str) and kind in MODEL_KINDS):
        raise ModelFileError(f"{p}: unknown model kind {kind!r}; expected one of {MODEL_KINDS}")
    if "config" not in meta:
        raise ModelFileError(f"{p}: incomplete model file, missing 'config'")
    cfg = _file_config(p, kind, meta["config"])
    n_features, psi_center, n_members, seeds = _file_meta(p, meta)
    x_mean, x_std, x_range = _file_stats(p, tensors, n_features)
    prefixes = ["module."] + [f"member{i}." for i in range(1, n_members)]
    found = sorted({k.split(".", 1)[0] for k in tensors if k.startswith("member")})
    if found != sorted(q[:-1] for q in prefixes[1:]):
        raise ModelFileError(
            f"{p}: an ensemble of {n_members} member(s) needs weights under "
            f"{[q[:-1] for q in prefixes[1:]]}, found {found}"
        )
    base = None
    if "base" in meta:
        base = ComfortPrior.from_dict(meta["base"], where=f"{p}: base")
    if (base is not None) != (cfg.base == "prior"):
        raise ModelFileError(
            f"{p}: config.base is {cfg.base!r} but the file "
            f"{'holds' if base is not None else 'holds no'} base prior"
        )
    modules = []
    for i, q in enumerate(prefixes):
        state = {k[len(q) :]: v for k, v in tensors.items() if k.startswith(q)}
        modules.append(_member_module(p, kind, n_features, cfg, state, f" of member {i}" * (i > 0)))
    try:
        model = SwivelModel(
            kind,
            cfg,
            modules[0],
            x_mean,
            x_std,
            psi_center,
            meta.get("train_info"),
            meta.get("library_version"),
            x_range=x_range,
            extra_members=modules[1:],
            seeds=seeds,
            uncertainty=meta.get("uncertainty"),
            adaptation=meta.get("adaptation"),
            base=base,
        )
    except (InvalidInputError, KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"{p}: bad ensemble or uncertainty metadata ({exc})") from None
    _check_predictions(p, model)
    return model
