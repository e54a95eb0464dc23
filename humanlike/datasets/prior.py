"""The comfort prior: where people put the elbow, as the minimum of a comfort cost.

A structured, physiological model of the swivel angle with six numbers and no training data
needed at run time. For a hand pose it places the elbow on its circle (the circle of elbow
positions that keep the wrist centre where it is, for given upper-arm and forearm lengths) where
the comfort cost of the synthetic generator (:func:`humanlike.datasets.synthetic.elbow_law`,
without its smoothness term) is lowest, then turns it by a constant offset::

    psi = argmin_psi J(psi) + psi_offset
    J = elbow height / L1 + w_wrist * (1 - f . a) + w_pronation * ((phi - phi0) / (pi / 2))^2
        + w_torso * (elbow inside the torso)^2 + w_back * (elbow behind the back)^2

with ``f`` the forearm direction, ``a`` the wrist-to-fingers direction and ``phi`` the forearm
rotation that brings the thumb where the hand has it (the generator's module doc defines every
term). The weights are relative to the elbow-height weight (the arg-min does not change when all
weights are scaled together). The arg-min is taken on the law's 72-point grid (5 degrees) and
refined by a parabola through the minimum and its two neighbours, exactly as ``elbow_law`` does.

**The offset.** Real people do not keep the elbow where the cost alone puts it: on the ue_adl
recordings the fitted law is, in effect, "elbow as low as it can go, pulled towards keeping the
forearm in line with the hand, then turned out by 0.48 rad" (``psi_offset`` -0.48). Docs and
measurements: ``docs/learning.md``, section "The comfort prior" (in "The embedded default data").

**Fitting** (:meth:`ComfortPrior.fit`): inverse optimisation. The cost terms are computed once
on the elbow circle of every fitted frame; Nelder-Mead (SciPy, with bounds) then searches the
log-weights of the four cost terms (each bounded to ``[1e-4, 1e4]``) and ``phi0``, minimising the
wrap-aware RMSE between the arg-min psi and the recorded psi of well-conditioned frames
(:meth:`Demonstration.well_conditioned`, :meth:`Demonstration.target_psi`) plus a weight decay
(``weight_decay`` times the sum of the four weights: a term the frames do not ask for is switched
off instead of drifting to a bound). The offset is not searched: for given weights the
RMSE-optimal offset has a closed form (the circular mean of the residuals, refined by the mean
of the wrapped residuals about it), so each cost evaluation fits it exactly. One evaluation is
one pass over the frames' ``(n, 72)`` cost grid; a fit is a few hundred evaluations per start
(``fit_info`` records the count and the time).

**Inputs.** The prior needs the hand orientation (6-D inputs) and the arm's segment lengths:
:meth:`~ComfortPrior.predict_demo` takes them from the recording (median lengths),
:meth:`~ComfortPrior.predict_pose` from ``lengths=`` (default the reference human arm,
:data:`REFERENCE_LENGTHS`), and :meth:`~ComfortPrior.predict` on the model features
(:mod:`humanlike.datasets.features`, positions scaled to the reference arm length) uses the
reference arm unless ``lengths=`` gives the subject's, which undoes the scaling. A wrist beyond
reach (or closer than ``|L1 - L2|``) is treated as 1 mm inside the reachable shell.

**Files**: :meth:`~ComfortPrior.save` writes plain JSON (``format``
``"humanlike.comfort_prior"``, ``format_version``, ``library_version``, ``weights``,
``fit_info``); :func:`load_prior` reads it; :meth:`~ComfortPrior.to_dict` /
:meth:`~ComfortPrior.from_dict` are the same content as a dict, to embed in another model file.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import as_real_array
from humanlike._io import as_path, atomic_write_text, check_output_file
from humanlike._jit import kernel
from humanlike._version import __version__
from humanlike.datasets.comfort import (
    GRID,
    GRID_STEP,
    CostTerms,
    cost_argmin,
    cost_terms,
)
from humanlike.datasets.demonstration import Demonstration
from humanlike.datasets.features import (
    REFERENCE_ARM_LENGTH,
    check_pose_mapping,
    mirror_pose,
)
from humanlike.datasets.synthetic import SubjectParams
from humanlike.exceptions import DegenerateGeometryError, InvalidInputError, ModelFileError
from humanlike.swivel.angles import wrap_angle, wrap_scalar

__all__ = [
    "HAND_CHOSEN",
    "PRIOR_FORMAT",
    "PRIOR_FORMAT_VERSION",
    "REFERENCE_LENGTHS",
    "WEIGHT_NAMES",
    "ComfortPrior",
    "load_prior",
]

PRIOR_FORMAT = "humanlike.comfort_prior"
"""The ``format`` entry of a saved prior."""

PRIOR_FORMAT_VERSION = 1
"""The file format version this module writes and reads."""

REFERENCE_LENGTHS = (0.276, 0.287)
"""Upper arm and forearm of the default human arm [m] (they sum to ``REFERENCE_ARM_LENGTH``)."""

HAND_CHOSEN = {
    "w_wrist": 1.5,
    "w_pronation": 0.8,
    "w_torso": 4.0,
    "w_back": 2.0,
    "phi0": -0.3,
    "psi_offset": 0.0,
}
"""The synthetic generator's weights before its calibration, chosen by hand from no recording.

The start of fits that must not depend on ue_adl (cross-validation on it): the defaults of
:class:`ComfortPrior` were fitted on all of ue_adl. See :meth:`ComfortPrior.hand_chosen`.
"""

WEIGHT_NAMES = ("w_wrist", "w_pronation", "w_torso", "w_back", "phi0", "psi_offset")
"""The six numbers of a prior, in the order of :meth:`ComfortPrior.as_array`."""

_GRID = GRID
_STEP = GRID_STEP
_COS = np.cos(GRID)
_SIN = np.sin(GRID)
_REACH_MARGIN = 1e-3  # [m]: an unreachable wrist is moved this far inside the reachable shell
_LOG_BOUND = math.log(1e4)  # log-weights are searched in [-_LOG_BOUND, _LOG_BOUND]
_CHUNK = 20000  # frames per block of the batch arg-min (memory: 72 x 3 floats per frame)


def _default(name: str) -> float:
    sp = SubjectParams()
    if name == "psi_offset":
        return float(sp.psi_offset)
    if name == "phi0":
        return float(sp.phi0)
    return float(getattr(sp, name)) / float(sp.w_height)


@dataclass(frozen=True)
class ComfortPrior:
    """The comfort-law prior of the swivel angle (see the module doc).

    The defaults are the weights fitted on all ue_adl recordings, both arms: the default
    synthetic subject's (:class:`~humanlike.datasets.synthetic.SubjectParams`), divided by its
    height weight.

    Attributes:
        w_wrist: Weight of the wrist-deviation term, relative to the height term [-].
        w_pronation: Weight of the forearm-rotation term [-].
        w_torso: Weight of the elbow-inside-the-torso term [-].
        w_back: Weight of the elbow-behind-the-back term [-].
        phi0: Most comfortable forearm rotation [rad].
        psi_offset: Constant added to the arg-min [rad] (negative: elbow turned out).
        fit_info: How the weights were fitted (empty when they were given); JSON-able.
    """

    w_wrist: float = field(default_factory=lambda: _default("w_wrist"))
    w_pronation: float = field(default_factory=lambda: _default("w_pronation"))
    w_torso: float = field(default_factory=lambda: _default("w_torso"))
    w_back: float = field(default_factory=lambda: _default("w_back"))
    phi0: float = field(default_factory=lambda: _default("phi0"))
    psi_offset: float = field(default_factory=lambda: _default("psi_offset"))
    fit_info: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        for name in WEIGHT_NAMES:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise InvalidInputError(f"Expected {name} as a finite number, got {v!r}")
            v = float(v)
            if not math.isfinite(v):
                raise InvalidInputError(f"Expected {name} as a finite number, got {v!r}")
            if name.startswith("w_") and v < 0.0:
                raise InvalidInputError(f"Expected {name} >= 0, got {v!r}")
            object.__setattr__(self, name, v)
        if not isinstance(self.fit_info, dict):
            raise InvalidInputError(f"Expected fit_info as a dict, got {type(self.fit_info)}")
        try:
            json.dumps(self.fit_info)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"Expected a JSON-able fit_info, got one that is not ({exc})"
            ) from None
        self._params()  # the kernel's parameter vector, cached

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_subject(cls, subject: SubjectParams) -> ComfortPrior:
        """The prior of a synthetic subject's elbow law (weights divided by its height weight).

        Raises:
            InvalidInputError: ``subject`` is not a SubjectParams or its height weight is not > 0.
        """
        if not isinstance(subject, SubjectParams):
            raise InvalidInputError(f"Expected a SubjectParams, got {type(subject).__name__}")
        h = float(subject.w_height)
        if not h > 0.0:
            raise InvalidInputError(f"Expected subject.w_height > 0, got {h!r}")
        return cls(
            w_wrist=subject.w_wrist / h,
            w_pronation=subject.w_pronation / h,
            w_torso=subject.w_torso / h,
            w_back=subject.w_back / h,
            phi0=subject.phi0,
            psi_offset=subject.psi_offset,
        )

    @classmethod
    def hand_chosen(cls) -> ComfortPrior:
        """The prior of :data:`HAND_CHOSEN` (no data behind it): cross-validated fits start here."""
        h = HAND_CHOSEN
        return cls(
            h["w_wrist"], h["w_pronation"], h["w_torso"], h["w_back"], h["phi0"], h["psi_offset"]
        )

    def as_array(self) -> NDArray[np.float64]:
        """The six numbers in the order of :data:`WEIGHT_NAMES`, shape ``(6,)``."""
        return np.array([getattr(self, n) for n in WEIGHT_NAMES], dtype=np.float64)

    def weights(self) -> dict[str, float]:
        """The six numbers by name (:data:`WEIGHT_NAMES`)."""
        return {n: float(getattr(self, n)) for n in WEIGHT_NAMES}

    def _params(self) -> NDArray[np.float64]:
        cached = self.__dict__.get("_param_cache")
        if cached is None:
            cached = self.as_array()
            object.__setattr__(self, "_param_cache", cached)
        return cached

    # ------------------------------------------------------------------ prediction
    def predict_pose(
        self,
        position: ArrayLike,
        rotation: ArrayLike,
        *,
        side: str = "right",
        lengths: tuple[float, float] | None = None,
    ) -> float:
        """The prior's psi [rad] for one hand pose in the shoulder frame (one compiled call).

        Args:
            position: Wrist centre relative to the shoulder centre in the shoulder frame (x
                forward, y left, z up) [m], shape ``(3,)``, at human scale.
            rotation: Hand orientation in the shoulder frame, shape ``(3, 3)`` (the hand frame
                of :mod:`humanlike.datasets.features`; its thumb column ``x`` and finger
                direction ``-y`` are used).
            side: ``"right"`` or ``"left"`` arm (a left pose is mirrored, psi negated back).
            lengths: ``(upper_arm, forearm)`` [m]; default :data:`REFERENCE_LENGTHS`.

        Returns:
            psi [rad] in (-pi, pi] (gravity-down reference, right-hand rule about S -> W), the
            geometric angle of that arm (what :meth:`Demonstration.psi` measures).

        Raises:
            InvalidInputError: Wrong shapes, non-finite values, a bad side or bad lengths.
            DegenerateGeometryError: The wrist is on the shoulder.
        """
        p = as_real_array(position, "position to be a numeric array of shape (3,) [m]")
        if p.shape != (3,):
            raise InvalidInputError(f"Expected position to have shape (3,) [m], got {p.shape}")
        R = as_real_array(rotation, "rotation to be a numeric array of shape (3, 3)")
        if R.shape != (3, 3):
            raise InvalidInputError(f"Expected rotation to have shape (3, 3), got {R.shape}")
        mirror = _check_side(side)
        L1, L2 = _check_lengths(lengths)
        if mirror:
            p, R_m = mirror_pose(p, R)
            R = R if R_m is None else R_m
        psi = _pose_psi(np.ascontiguousarray(p), np.ascontiguousarray(R), L1, L2, self._params())
        if math.isnan(psi):
            if not (np.all(np.isfinite(p)) and np.all(np.isfinite(R))):
                raise InvalidInputError("Expected a finite hand pose, got NaN/inf")
            refuse_huge_entries(np.concatenate([p, R.ravel()])[None, :], "the hand pose")
            raise DegenerateGeometryError(
                f"Expected the wrist off the shoulder, got |position| = {np.linalg.norm(p):.3g} m"
            )
        return -psi if mirror else psi

    def predict(
        self, x: ArrayLike, *, lengths: tuple[float, float] | None = None
    ) -> NDArray[np.float64] | float:
        """The prior's psi [rad] from model inputs (:mod:`humanlike.datasets.features`).

        The features are in the right-arm shoulder frame (left arms already mirrored) with the
        position scaled to the reference arm length, so the result is the right-arm psi the
        models learn (:meth:`Demonstration.target_psi`).

        Args:
            x: One input ``(6,)`` or a batch ``(n, 6)``: ``[x, y, z, theta_x, theta_y,
                theta_z]`` [m at reference scale, rad].
            lengths: The subject's ``(upper_arm, forearm)`` [m]: undoes the features' scaling
                and uses the subject's segment ratio (then ``predict(demo.features(),
                lengths=demo.arm_lengths())`` is :meth:`predict_demo` of a right arm). Default:
                the reference human arm :data:`REFERENCE_LENGTHS`, exact in total length.

        Returns:
            A float for one input, shape ``(n,)`` for a batch.

        Raises:
            InvalidInputError: Not 6-D (the prior needs the hand orientation), wrong shape,
                non-finite values or bad lengths.
            DegenerateGeometryError: A wrist on the shoulder.
        """
        a = as_real_array(x, "x to be a numeric array of shape (6,) or (n, 6)")
        if a.shape != (6,) and not (a.ndim == 2 and a.shape[1] == 6):
            raise InvalidInputError(
                "Expected x to have shape (6,) or (n, 6) ([x, y, z, theta_x, theta_y, theta_z]; "
                f"the comfort prior needs the hand orientation), got {a.shape}"
            )
        if not np.all(np.isfinite(a)):
            raise InvalidInputError("Expected finite inputs x, got NaN/inf")
        L1, L2 = _check_lengths(lengths)
        rows = np.ascontiguousarray(np.atleast_2d(a))
        out = np.empty(len(rows))
        _feature_psi_rows(rows, L1, L2, self._params(), out)  # the compiled path, row by row
        if np.isnan(out).any():
            bad = np.flatnonzero(np.isnan(out))[:10].tolist()
            refuse_huge_entries(rows[bad], "x", bad)
            raise DegenerateGeometryError(
                f"Expected the wrist off the shoulder, got it on at {bad}"
            )
        return float(out[0]) if a.ndim == 1 else out

    def predict_one(self, x: NDArray[np.float64]) -> float:
        """Fast single-sample :meth:`predict`: ``x`` a float64 array ``(6,)``, trusted.

        One compiled call on the reference arm (no validation; NaN for a non-finite input or a
        wrist on the shoulder). The path of a residual model's base in the control loop. Writes
        into work buffers the prior owns: one thread per prior (``copy.deepcopy`` for another).
        """
        buf = self.__dict__.get("_work")
        if buf is None:
            buf = (np.empty(3), np.empty((3, 3)))
            object.__setattr__(self, "_work", buf)
        return _feature_psi(x, REFERENCE_LENGTHS[0], REFERENCE_LENGTHS[1], self._params(), *buf)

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
        """A ``psi(p, R)`` for a pose mapped into the shoulder frame (the control loop's path).

        The call protocol of :meth:`humanlike.learning.SwivelModel.pose_predictor`, so the prior
        can drive the controller's swivel task on its own: ``psi(p, R)`` is :meth:`predict_pose`
        of ``(position_scale * p + R @ hand_offset - origin, R @ rotation_offset)`` for trusted
        float64 ``p (3,)``, ``R (3, 3)``; it raises InvalidInputError for a non-finite pose or
        a wrist on the shoulder. ``arm_length`` [m] scales the reference arm's segments (default
        :data:`REFERENCE_LENGTHS`). The callable owns its work buffers: one thread each.

        Raises:
            InvalidInputError: A bad side, arm length or mapping, or ``return_std`` (the prior
                has no uncertainty estimate).
        """
        if return_std:
            raise InvalidInputError(
                "Expected return_std=False: the comfort prior has no uncertainty estimate"
            )
        mirror = _check_side(side)
        L1, L2 = REFERENCE_LENGTHS
        if arm_length is not None:
            k = float(arm_length) / (L1 + L2)
            if not (math.isfinite(k) and k > 0.0):
                raise InvalidInputError(f"Expected arm_length > 0 [m], got {arm_length!r}")
            L1, L2 = L1 * k, L2 * k
        c, off, o, Q0 = check_pose_mapping(position_scale, hand_offset, origin, rotation_offset)
        Q = np.eye(3) if Q0 is None else Q0
        w = self._params()
        pm = np.empty(3)
        Rm = np.empty((3, 3))

        def psi(p: NDArray[np.float64], R: NDArray[np.float64]) -> float:
            np.dot(R, off, out=pm)
            pm[:] = pm + c * p - o
            np.matmul(R, Q, out=Rm)
            if mirror:
                p_r, R_r = mirror_pose(pm, Rm)
                v = -_pose_psi(p_r, np.ascontiguousarray(R_r), L1, L2, w)
            else:
                v = _pose_psi(pm, Rm, L1, L2, w)
            if v != v:
                raise InvalidInputError(
                    "Expected a finite hand pose with the wrist off the shoulder, got "
                    f"position {np.asarray(p).tolist()}"
                )
            return v

        return psi

    def predict_demo(self, demo: Demonstration) -> NDArray[np.float64]:
        """The prior's geometric psi [rad] for every sample of a recording, shape ``(n,)``.

        Uses the recording's median segment lengths; a left arm is mirrored and the result
        negated back, so it compares directly with ``demo.psi()`` (as
        ``SwivelModel.predict_demo``).

        Raises:
            InvalidInputError: Not a Demonstration, or a position-only recording.
            DegenerateGeometryError: A sample with the wrist on the shoulder.
        """
        psi = self.predict_target(demo)
        return -psi if demo.side == "left" else psi

    def predict_target(self, demo: Demonstration) -> NDArray[np.float64]:
        """The prior's right-arm (mirrored) psi [rad] of a recording, shape ``(n,)``.

        It compares with ``demo.target_psi()``, what the learned models fit: the base of a
        residual model. For a right arm it is :meth:`predict_demo`; for a left arm its negative.

        Raises:
            As :meth:`predict_demo`.
        """
        P, R, L1, L2 = _demo_pose(demo)
        return self._predict_batch(P, R, np.full(len(P), L1), np.full(len(P), L2))

    def _predict_batch(
        self,
        P: NDArray[np.float64],
        R: NDArray[np.float64],
        L1: NDArray[np.float64],
        L2: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        out = np.empty(len(P))
        for s in range(0, len(P), _CHUNK):
            sl = slice(s, s + _CHUNK)
            terms = _cost_terms(P[sl], R[sl], L1[sl], L2[sl])
            out[sl] = _cost_argmin(terms, self._params(), self.psi_offset)
        return out

    # ------------------------------------------------------------------ fitting
    def fit(
        self,
        demos: Sequence[Demonstration],
        *,
        frames_step: int | None = None,
        max_frames: int = 4000,
        n_random_starts: int = 1,
        maxiter: int = 300,
        weight_decay: float = 1e-3,
        seed: int = 0,
        progress: bool = False,
    ) -> ComfortPrior:
        """Fit the weights to recordings by inverse optimisation (see the module doc).

        Starts from this prior's weights (``ComfortPrior.hand_chosen().fit(...)`` for a fit that
        owes nothing to ue_adl: the defaults were fitted on it) and from ``n_random_starts``
        random perturbations of them (log-weights + N(0, 1), phi0 + N(0, 0.5), drawn from
        ``seed``), runs Nelder-Mead from each (at most ``maxiter`` iterations) and keeps the
        best. Deterministic for given recordings and arguments. About 10 s on ue_adl (4000
        frames, two starts of 300 iterations, one core).

        Args:
            demos: Recordings with hand orientations (either arm; left arms are mirrored).
            frames_step: Fit on every ``frames_step``-th well-conditioned frame of each
                recording; None picks the smallest step that keeps at most ``max_frames``
                frames (psi changes slowly: 100 Hz recordings are very redundant).
            max_frames: Frame budget when ``frames_step`` is None.
            n_random_starts: Random starts besides this prior's weights.
            maxiter: Nelder-Mead iterations per start.
            weight_decay: Added to the RMSE [rad] per unit of the four cost weights' sum, so that
                a term the frames do not ask for is switched off rather than left anywhere (an
                unconstrained torso weight of 1e4, fitted without reach-across frames, puts the
                elbow of a reach across 0.9 rad off).
            seed: Seed of the random starts.
            progress: Show a tqdm progress bar over the iterations.

        Returns:
            A new :class:`ComfortPrior` with the fitted weights and ``fit_info`` (training
            RMSE [rad], frames, step, starts, evaluations, time [s]).

        Raises:
            InvalidInputError: No recordings, a position-only one, bad arguments, or no
                well-conditioned frame to fit on.
        """
        demos = _check_demos(demos)
        for name, v, lo in (("max_frames", max_frames, 10), ("maxiter", maxiter, 1)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise InvalidInputError(f"Expected {name} as an int >= {lo}, got {v!r}")
        if (
            isinstance(n_random_starts, bool)
            or not isinstance(n_random_starts, (int, np.integer))
            or n_random_starts < 0
        ):
            raise InvalidInputError(
                f"Expected n_random_starts as an int >= 0, got {n_random_starts!r}"
            )
        try:
            decay = float(weight_decay)
        except (TypeError, ValueError):
            decay = math.nan
        if not (math.isfinite(decay) and decay >= 0.0):
            raise InvalidInputError(f"Expected weight_decay >= 0 [rad], got {weight_decay!r}")
        t0 = time.perf_counter()
        frames = [np.flatnonzero(d.well_conditioned()) for d in demos]
        n_wc = int(sum(len(f) for f in frames))
        if n_wc == 0:
            raise InvalidInputError(
                f"Expected well-conditioned frames to fit on, got none in {len(demos)} recordings"
            )
        if frames_step is None:
            step = max(1, math.ceil(n_wc / int(max_frames)))
        elif (
            isinstance(frames_step, bool)
            or not isinstance(frames_step, (int, np.integer))
            or frames_step < 1
        ):
            raise InvalidInputError(f"Expected frames_step as an int >= 1, got {frames_step!r}")
        else:
            step = int(frames_step)
        Ps, Rs, L1s, L2s, ys = [], [], [], [], []
        for d, idx in zip(demos, frames, strict=True):
            idx = idx[::step]
            if len(idx) == 0:
                continue
            P, R, l1, l2 = _demo_pose(d)
            Ps.append(P[idx])
            Rs.append(R[idx])
            L1s.append(np.full(len(idx), l1))
            L2s.append(np.full(len(idx), l2))
            ys.append(d.target_psi()[idx])
        y = np.concatenate(ys)
        terms = _cost_terms(
            np.concatenate(Ps), np.concatenate(Rs), np.concatenate(L1s), np.concatenate(L2s)
        )
        result = _nelder_mead_fit(
            terms, y, self, decay, int(n_random_starts), int(maxiter), int(seed), progress
        )
        info = {
            "optimiser": "Nelder-Mead (scipy), log-weights bounded to [1e-4, 1e4], "
            "psi_offset profiled in closed form",
            "objective": "rmse + weight_decay * (w_wrist + w_pronation + w_torso + w_back)",
            "weight_decay": decay,
            "rmse_train": result.rmse,
            "n_recordings": len(demos),
            "n_frames": int(len(y)),
            "n_well_conditioned": n_wc,
            "frames_step": step,
            "starts": result.starts,
            "evaluations": result.evaluations,
            "seed": int(seed),
            "maxiter": int(maxiter),
            "time_s": round(time.perf_counter() - t0, 3),
        }
        return ComfortPrior(**result.weights, fit_info=info)

    def rmse(self, demos: Sequence[Demonstration]) -> float:
        """Wrap-aware RMSE [rad] of :meth:`predict_demo` on the well-conditioned frames.

        Raises:
            InvalidInputError: As :meth:`fit`.
        """
        demos = _check_demos(demos)
        sq, n = 0.0, 0
        for d in demos:
            m = d.well_conditioned()
            e = wrap_angle(self.predict_demo(d)[m] - d.psi()[m])
            sq += float(np.sum(e * e))
            n += int(m.sum())
        if n == 0:
            raise InvalidInputError("Expected well-conditioned frames to score, got none")
        return math.sqrt(sq / n)

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able content (what :meth:`save` writes), for another model file's metadata."""
        return {
            "format": PRIOR_FORMAT,
            "format_version": PRIOR_FORMAT_VERSION,
            "library_version": __version__,
            "weights": self.weights(),
            "fit_info": json.loads(json.dumps(self.fit_info)),
        }

    @classmethod
    def from_dict(cls, content: Any, *, where: str = "prior") -> ComfortPrior:
        """The prior of :meth:`to_dict`'s content.

        Args:
            content: The dict.
            where: What to name in error messages (a file path).

        Raises:
            ModelFileError: Not a dict of this format and version, or missing, extra or bad
                weights.
        """
        if not isinstance(content, dict):
            raise ModelFileError(
                f"{where}: expected a JSON object (dict), got {type(content).__name__}"
            )
        if content.get("format") != PRIOR_FORMAT:
            raise ModelFileError(
                f"{where}: expected format {PRIOR_FORMAT!r}, got {content.get('format')!r}"
            )
        if content.get("format_version") != PRIOR_FORMAT_VERSION:
            raise ModelFileError(
                f"{where}: format version {content.get('format_version')!r}, this humanlike "
                f"reads version {PRIOR_FORMAT_VERSION} (written by humanlike "
                f"{content.get('library_version')})"
            )
        w = content.get("weights")
        if not isinstance(w, dict) or set(w) != set(WEIGHT_NAMES):
            got = sorted(w) if isinstance(w, dict) else type(w).__name__
            raise ModelFileError(f"{where}: expected weights {list(WEIGHT_NAMES)}, got {got}")
        info = content.get("fit_info", {})
        if not isinstance(info, dict):
            raise ModelFileError(f"{where}: expected fit_info as an object, got {info!r}")
        try:
            return cls(**{n: w[n] for n in WEIGHT_NAMES}, fit_info=info)
        except InvalidInputError as exc:
            raise ModelFileError(f"{where}: bad weights: {exc}") from None

    def save(self, path: str | Path) -> Path:
        """Write the prior as JSON (:meth:`to_dict`); atomic (no partial file on failure).

        Returns:
            The path written.

        Raises:
            InvalidInputError: ``path`` is not a path, is a folder, or its folder is missing or
                cannot be written (checked before writing).
        """
        p = check_output_file(as_path(path, "path"), "path")
        text = json.dumps(self.to_dict(), indent=1, sort_keys=True) + "\n"
        return atomic_write_text(p, text)


def load_prior(path: str | Path) -> ComfortPrior:
    """Read a prior written by :meth:`ComfortPrior.save`.

    Raises:
        ModelFileError: Not a path, a missing file, not JSON, or not a prior of this format
            version (the message names the file and what was wrong).
    """
    p = as_path(path, "prior file", ModelFileError)
    if not p.is_file():
        raise ModelFileError(f"{p}: no such prior file")
    try:
        content = json.loads(p.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFileError(f"{p}: corrupt prior file, not JSON ({exc})") from None
    return ComfortPrior.from_dict(content, where=str(p))


# ---------------------------------------------------------------------- validation helpers
def _check_side(side: str) -> bool:
    if side == "right":
        return False
    if side == "left":
        return True
    raise InvalidInputError(f"Expected side 'right' or 'left', got {side!r}")


def _check_lengths(lengths: tuple[float, float] | None) -> tuple[float, float]:
    if lengths is None:
        return REFERENCE_LENGTHS
    try:
        L1, L2 = (float(v) for v in lengths)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise InvalidInputError(
            f"Expected lengths as (upper_arm, forearm) [m], got {lengths!r}"
        ) from None
    if not (math.isfinite(L1) and math.isfinite(L2) and L1 > 0.0 and L2 > 0.0):
        raise InvalidInputError(
            f"Expected lengths (upper_arm, forearm) > 0 and finite [m], got {lengths!r}"
        )
    return L1, L2


def _check_demos(demos: Sequence[Demonstration]) -> list[Demonstration]:
    if isinstance(demos, Demonstration):
        demos = [demos]
    try:
        out = list(demos)
    except TypeError:
        raise InvalidInputError(
            f"Expected a list of Demonstration, got {type(demos).__name__}"
        ) from None
    if not out:
        raise InvalidInputError("Expected at least one Demonstration, got none")
    for d in out:
        _check_demo(d, "Demonstration items")
    return out


def _check_demo(demo: object, what: str = "a Demonstration") -> Demonstration:
    """``demo`` if it is a Demonstration with hand orientations, else InvalidInputError."""
    if not isinstance(demo, Demonstration):
        raise InvalidInputError(f"Expected {what}, got {type(demo).__name__}")
    if not demo.has_orientation:
        raise InvalidInputError(
            f"Expected a recording with hand orientations (the comfort prior needs them); "
            f"{demo.name!r} is position-only"
        )
    return demo


def _demo_pose(
    demo: Demonstration,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float, float]:
    """Mirrored (right-arm) wrist positions [m], hand rotations and median lengths [m]."""
    _check_demo(demo)
    P, R = demo.hand_pose_in_shoulder_frame()
    if demo.side == "left":
        P, R = mirror_pose(P, R)
    assert R is not None
    L1, L2 = demo.arm_lengths()
    return P, R, L1, L2


# ---------------------------------------------------------------------- the cost on the grid
def _cost_terms(
    P: NDArray[np.float64],
    R: NDArray[np.float64],
    L1: NDArray[np.float64],
    L2: NDArray[np.float64],
) -> CostTerms:
    """The cost terms (:func:`humanlike.datasets.comfort.cost_terms`) of right-arm poses.

    Args:
        P: Wrist centres [m], ``(n, 3)``.
        R: Hand rotations, ``(n, 3, 3)`` (fingers along ``-y``, thumb along ``x``).
        L1: Upper-arm lengths [m], ``(n,)``.
        L2: Forearm lengths [m], ``(n,)``.
    """
    d = np.linalg.norm(P, axis=1)
    if np.any(d < 1e-9):
        bad = np.flatnonzero(d < 1e-9)[:10].tolist()
        raise DegenerateGeometryError(f"Expected the wrist off the shoulder, got it on at {bad}")
    return cost_terms(P, -R[:, :, 1], R[:, :, 0], L1, L2, margin=_REACH_MARGIN)


def _cost_argmin(
    terms: CostTerms, w: NDArray[np.float64], offset: float = 0.0
) -> NDArray[np.float64]:
    """Psi [rad] at the cost's grid arg-min for the parameter vector ``w`` (:data:`WEIGHT_NAMES`),
    shape ``(n,)``: :func:`~humanlike.datasets.comfort.cost_argmin` with ``w_height = 1``.
    """
    return cost_argmin(terms, 1.0, w[0], w[1], w[2], w[3], w[4], offset)


# ---------------------------------------------------------------------- inverse optimisation
class _FitResult(NamedTuple):
    weights: dict[str, float]
    rmse: float
    starts: list[dict[str, float]]
    evaluations: int


def _best_offset(r: NDArray[np.float64]) -> float:
    """The constant c minimising the RMSE of wrap(r - c) (circular mean, then one LS step)."""
    c = math.atan2(float(np.mean(np.sin(r))), float(np.mean(np.cos(r))))
    return float(wrap_angle(np.array(c + np.mean(wrap_angle(r - c)))))


def _nelder_mead_fit(
    terms: CostTerms,
    y: NDArray[np.float64],
    start: ComfortPrior,
    decay: float,
    n_random: int,
    maxiter: int,
    seed: int,
    progress: bool,
) -> _FitResult:
    from scipy.optimize import minimize

    def unpack(z: NDArray[np.float64]) -> NDArray[np.float64]:
        w = np.empty(6)
        w[:4] = np.exp(np.clip(z[:4], -_LOG_BOUND, _LOG_BOUND))
        w[4] = z[4]
        w[5] = 0.0
        return w

    n_evals = 0

    def residuals(z: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
        nonlocal n_evals
        n_evals += 1
        r = np.asarray(wrap_angle(y - _cost_argmin(terms, unpack(z))))
        c = _best_offset(r)
        return np.asarray(wrap_angle(r - c)), c

    def objective(z: NDArray[np.float64]) -> float:
        e, _ = residuals(z)
        return float(np.sqrt(np.mean(e * e))) + decay * float(np.sum(unpack(z)[:4]))

    w0 = start.as_array()
    z0 = np.concatenate(
        [np.log(np.clip(w0[:4], math.exp(-_LOG_BOUND), math.exp(_LOG_BOUND))), w0[4:5]]
    )
    rng = np.random.default_rng(seed)
    starts = [z0] + [
        np.concatenate(
            [
                np.clip(z0[:4] + rng.normal(0.0, 1.0, 4), -_LOG_BOUND, _LOG_BOUND),
                z0[4:] + rng.normal(0.0, 0.5, 1),
            ]
        )
        for _ in range(n_random)
    ]
    bounds = [(-_LOG_BOUND, _LOG_BOUND)] * 4 + [(None, None)]
    bar = None
    callback: Callable[..., None] | None = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(starts) * maxiter, desc="fit prior", unit="it", mininterval=0.5)

        def callback(*_: Any) -> None:
            assert bar is not None
            bar.update(1)

    best: tuple[float, NDArray[np.float64]] | None = None
    log: list[dict[str, float]] = []
    try:
        for zs in starts:
            done = bar.n if bar is not None else 0
            res = minimize(
                objective,
                zs,
                method="Nelder-Mead",
                bounds=bounds,
                callback=callback,
                options={"maxiter": maxiter, "xatol": 1e-3, "fatol": 1e-6},
            )
            if bar is not None:  # a start that converged early: count its unused iterations
                bar.update(done + maxiter - bar.n)
            e, _ = residuals(np.asarray(res.x))
            rmse = float(np.sqrt(np.mean(e * e)))
            log.append({"objective": float(res.fun), "rmse": rmse, "iterations": int(res.nit)})
            if best is None or res.fun < best[0]:
                best = (float(res.fun), np.asarray(res.x))
    finally:
        if bar is not None:
            bar.close()
    assert best is not None
    e, c = residuals(best[1])
    w = unpack(best[1])
    weights = {
        "w_wrist": float(w[0]),
        "w_pronation": float(w[1]),
        "w_torso": float(w[2]),
        "w_back": float(w[3]),
        "phi0": float(wrap_angle(np.array(w[4]))),
        "psi_offset": c,
    }
    return _FitResult(weights, float(np.sqrt(np.mean(e * e))), log, n_evals)


# ---------------------------------------------------------------------- the compiled path
_REF_LENGTH = float(REFERENCE_ARM_LENGTH)

_MAX_ENTRY = 1e150  # beyond, the squared norms of the compiled prior overflow to inf


def refuse_huge_entries(
    rows: NDArray[np.float64], what: str, index: list[int] | None = None
) -> None:
    """Raise where a NaN psi came from entries too large for the kernel, not a degeneracy."""
    big = np.flatnonzero(np.max(np.abs(rows), axis=1) > _MAX_ENTRY)
    if big.size:
        at = "" if index is None else f" at {[index[i] for i in big.tolist()]}"
        raise InvalidInputError(
            f"Expected the entries of {what} within {_MAX_ENTRY:g} in magnitude (larger ones "
            f"overflow), got {float(np.max(np.abs(rows[big[0]]))):.3g}{at}"
        )


@kernel
def _feature_psi_rows(X, L1, L2, w, out) -> None:
    """:func:`_feature_psi` of every row of ``X (n, 6)`` into ``out (n,)``."""
    p = np.empty(3)
    R = np.empty((3, 3))
    for i in range(X.shape[0]):
        out[i] = _feature_psi(X[i], L1, L2, w, p, R)


@kernel
def _feature_psi(x, L1, L2, w, p, R) -> float:
    """Psi of one model input ``x (6,)`` (:mod:`humanlike.datasets.features`) on an arm of
    segments ``L1, L2``: the position unscaled, ``R = NEUTRAL_HAND @ rotvec(x[3:])``, then
    :func:`_pose_psi`; ``p (3,)`` and ``R (3, 3)`` are work buffers.
    """
    scale = (L1 + L2) / _REF_LENGTH
    for i in range(3):
        p[i] = x[i] * scale
    vx, vy, vz = x[3], x[4], x[5]
    th = math.sqrt(vx * vx + vy * vy + vz * vz)
    # unit quaternion of the rotation vector (as rotvec_to_rotation), then its matrix Q
    sh = math.sin(0.5 * th) / th if th > 1e-12 else 0.5
    qx, qy, qz, qw = vx * sh, vy * sh, vz * sh, math.cos(0.5 * th)
    q00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    q01 = 2.0 * (qx * qy - qz * qw)
    q02 = 2.0 * (qx * qz + qy * qw)
    q10 = 2.0 * (qx * qy + qz * qw)
    q11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    q12 = 2.0 * (qy * qz - qx * qw)
    q20 = 2.0 * (qx * qz - qy * qw)
    q21 = 2.0 * (qy * qz + qx * qw)
    q22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    # NEUTRAL_HAND = [[0, -1, 0], [0, 0, -1], [1, 0, 0]]: rows -Q[1], -Q[2], Q[0]
    R[0, 0], R[0, 1], R[0, 2] = -q10, -q11, -q12
    R[1, 0], R[1, 1], R[1, 2] = -q20, -q21, -q22
    R[2, 0], R[2, 1], R[2, 2] = q00, q01, q02
    return _pose_psi(p, R, L1, L2, w)


@kernel
def _pronation2(k, al, rad, ux, uy, uz, e1x, e1y, e1z, e2x, e2y, e2z, wx, wy, wz, tx, ty, tz, phi0,
                il2):  # fmt: skip
    """``((phi - phi0) / (pi / 2))^2`` of the elbow at grid point ``k`` (see :func:`_pose_psi`;
    ``il2 = 1 / L2``).
    """
    ex = al * ux + rad * (_COS[k] * e1x + _SIN[k] * e2x)
    ey = al * uy + rad * (_COS[k] * e1y + _SIN[k] * e2y)
    ez = al * uz + rad * (_COS[k] * e1z + _SIN[k] * e2z)
    fx, fy, fz = (wx - ex) * il2, (wy - ey) * il2, (wz - ez) * il2
    pe = -(ex * fx + ey * fy + ez * fz)
    n0x, n0y, n0z = -ex - pe * fx, -ey - pe * fy, -ez - pe * fz
    pt = tx * fx + ty * fy + tz * fz
    px, py, pz = tx - pt * fx, ty - pt * fy, tz - pt * fz
    cx = n0y * pz - n0z * py
    cy = n0z * px - n0x * pz
    cz = n0x * py - n0y * px
    phi = math.atan2(fx * cx + fy * cy + fz * cz, n0x * px + n0y * py + n0z * pz)
    pr = wrap_scalar(phi - phi0) / (0.5 * math.pi)
    return pr * pr


@kernel
def _pose_psi(p, R, L1, L2, w) -> float:
    """Psi of one right-arm pose: the grid arg-min of the cost, parabola, offset; NaN if the
    wrist is on the shoulder or the pose is not finite (the batch path's formulas, unrolled).
    """
    d = math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
    if not d > 1e-9 or not math.isfinite(d):
        return math.nan
    for i in range(3):
        for j in range(3):
            if not math.isfinite(R[i, j]):
                return math.nan
    ux, uy, uz = p[0] / d, p[1] / d, p[2] / d
    dc = min(max(d, abs(L1 - L2) + _REACH_MARGIN), L1 + L2 - _REACH_MARGIN)
    al = (L1 * L1 - L2 * L2 + dc * dc) / (2.0 * dc)
    rad = math.sqrt(max(L1 * L1 - al * al, 0.0))
    # e1: down (0, 0, -1) made normal to u; u . down = -uz
    e1x, e1y, e1z = uz * ux, uz * uy, -1.0 + uz * uz
    n1 = math.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
    if n1 < 1e-6:
        e1x, e1y, e1z = 1.0 - ux * ux, -ux * uy, -ux * uz
        n1 = math.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
    e1x, e1y, e1z = e1x / n1, e1y / n1, e1z / n1
    e2x = uy * e1z - uz * e1y
    e2y = uz * e1x - ux * e1z
    e2z = ux * e1y - uy * e1x
    wx, wy, wz = ux * dc, uy * dc, uz * dc
    ax, ay, az = -R[0, 1], -R[1, 1], -R[2, 1]
    na = math.sqrt(ax * ax + ay * ay + az * az)
    ax, ay, az = ax / na, ay / na, az / na
    tx, ty, tz = R[0, 0], R[1, 0], R[2, 0]
    # Pass 1: every grid point's cost without the pronation term (which needs an atan2, the
    # dearest part, and is >= 0). Pass 2: the full cost only where that lower bound does not
    # already exceed the best full cost found; every other point cannot be the arg-min. Exact:
    # the same arg-min (first index of the minimum) as evaluating everything.
    # |W - E| = L2 on the whole circle (dc is clamped inside the reach), so the forearm
    # direction is (W - E) / L2: no square root per grid point
    il1, il2 = 1.0 / L1, 1.0 / L2
    CJ = np.empty(144)  # the lower bounds C, then the full costs J
    C = CJ[:72]
    J = CJ[72:]
    for k in range(72):
        ex = al * ux + rad * (_COS[k] * e1x + _SIN[k] * e2x)
        ey = al * uy + rad * (_COS[k] * e1y + _SIN[k] * e2y)
        ez = al * uz + rad * (_COS[k] * e1z + _SIN[k] * e2z)
        height = (ez + L1) * il1
        wrist = 1.0 - ((wx - ex) * ax + (wy - ey) * ay + (wz - ez) * az) * il2
        inside = 0.0
        if ey > 0.03:
            inside = (ey - 0.03) / 0.05 / (1.0 + math.exp((ex - 0.10) / 0.03))
        back = max(-ex - 0.05, 0.0) / 0.10
        C[k] = height + w[0] * wrist + w[2] * inside * inside + w[3] * back * back
        J[k] = np.inf
    k0 = 0
    for k in range(72):
        if C[k] < C[k0]:
            k0 = k
    J[k0] = C[k0] + w[1] * _pronation2(k0, al, rad, ux, uy, uz, e1x, e1y, e1z, e2x, e2y, e2z,
                                       wx, wy, wz, tx, ty, tz, w[4], il2)  # fmt: skip
    best = J[k0]
    for k in range(72):
        if k != k0 and C[k] <= best:
            J[k] = C[k] + w[1] * _pronation2(k, al, rad, ux, uy, uz, e1x, e1y, e1z, e2x, e2y,
                                            e2z, wx, wy, wz, tx, ty, tz, w[4], il2)  # fmt: skip
            if J[k] < best:
                best = J[k]
    kbest = 0
    for k in range(72):
        if J[k] < J[kbest]:
            kbest = k
    km = kbest - 1 if kbest > 0 else 71
    kp = (kbest + 1) % 72
    for kk in (km, kp):  # the parabola's neighbours need their full cost
        if J[kk] == np.inf:
            J[kk] = C[kk] + w[1] * _pronation2(kk, al, rad, ux, uy, uz, e1x, e1y, e1z, e2x, e2y,
                                              e2z, wx, wy, wz, tx, ty, tz, w[4], il2)  # fmt: skip
    jm = J[km]
    j0 = J[kbest]
    jp = J[kp]
    den = jm - 2.0 * j0 + jp
    off = 0.5 * (jm - jp) / den if den > 1e-12 else 0.0
    off = min(max(off, -1.0), 1.0)
    return wrap_scalar(_GRID[kbest] + off * _STEP + w[5])
