"""Numba kernels of the single-sample swivel path (pose -> features -> network -> psi).

One kernel call per prediction: the 1 kHz controller asks for one psi per cycle, and a Numba call
costs about 0.06 us per array argument (``benchmarks/call_overheads.py``), so a network is packed
once into two flat arrays (:class:`PackedNet`): ``fpar`` (float64: head constants, clipping
bounds, weights, biases) and ``ipar`` (int64: sizes, flags, per-layer offsets, column indices),
plus one float64 ``work`` buffer (input, hidden activations, output). The kernels trust their
inputs: float64, shapes as documented; the Python classes validate at their boundary.

A layer is ``act(W @ v + b)`` on a slice ``v`` of ``work`` with ``W`` stored row by row as its
non-zero entries only (column index + value, every row padded to the same count ``K``): the
BN-folded DCNN matrices are exactly zero wherever a 2x2 convolution does not connect an input to
an output (about 5x fewer products than dense); dense layers (FFNN) keep all columns.

An ensemble (:class:`PackedEnsemble`) is its members' packed arrays laid end to end, with a table
of where each member starts; one kernel call runs every member and returns the circular mean of
their psi and, for the ``*_std`` kernels, the calibrated standard deviation
``sqrt((a s)^2 + b^2)`` of their circular spread ``s = sqrt(-2 ln R)`` (``R`` the mean resultant
length, ``a, b`` the calibration in ``cal``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from humanlike._jit import kernel
from humanlike.datasets.prior import REFERENCE_LENGTHS, _feature_psi
from humanlike.exceptions import InvalidInputError
from humanlike.swivel.angles import wrap_scalar as wrap

__all__ = [
    "PackedNet",
    "rotvec_rel_neutral",
    "pose_features",
    "net_output",
    "x_psi",
    "pose_psi",
    "mapped_pose_psi",
    "PackedEnsemble",
    "ens_x_psi",
    "ens_x_psi_std",
    "ens_pose_psi_std",
    "ens_mapped_pose_psi_std",
    "ACT_LINEAR",
    "ACT_RELU",
    "ACT_TANH",
]

ACT_LINEAR, ACT_RELU, ACT_TANH = 0, 1, 2

# ipar header, then _LF entries per layer, then the column indices
_I_D, _I_K, _I_CLIP, _I_SINCOS, _I_NL, _I_X, _I_O = 0, 1, 2, 3, 4, 5, 6
_I_LAYERS = 7
_LF = 8  # in_off, n_out, out_off, K, idx_off (ipar), val_off (fpar), bias_off (fpar), act
# fpar header: psi_center, then lo (d), hi (d), then weights and biases
_F_PSI, _F_LO = 0, 1
# mapped_pose_psi's `pre`: a, b (3), c (3), identity flag, Q (3x3 row-major)
_P_A, _P_B, _P_C, _P_ID, _P_Q = 0, 1, 4, 7, 8
PRE_SIZE = 17


@kernel
def _rotvec9(r00, r01, r02, r10, r11, r12, r20, r21, r22):
    # NEUTRAL_HAND^T = [[0,0,1],[-1,0,0],[0,-1,0]] -> rows of M = N^T R
    m00, m01, m02 = r20, r21, r22
    m10, m11, m12 = -r00, -r01, -r02
    m20, m21, m22 = -r10, -r11, -r12
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        w, x, y, z = 0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s
    elif m00 > m11 and m00 > m22:
        s = math.sqrt(1.0 + m00 - m11 - m22) * 2.0
        w, x, y, z = (m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s
    elif m11 > m22:
        s = math.sqrt(1.0 + m11 - m00 - m22) * 2.0
        w, x, y, z = (m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s
    else:
        s = math.sqrt(1.0 + m22 - m00 - m11) * 2.0
        w, x, y, z = (m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-12:
        return 2.0 * x, 2.0 * y, 2.0 * z
    k = 2.0 * math.atan2(n, w) / n
    return k * x, k * y, k * z


@kernel
def rotvec_rel_neutral(R):
    """Rotation vector of ``NEUTRAL_HAND^T R`` for one rotation ``(3, 3)``, as a tuple."""
    return _rotvec9(R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2])


@kernel
def _features9(
    px, py, pz, r00, r01, r02, r10, r11, r12, r20, r21, r22, scale, mirror, x, x_off, d
) -> bool:
    """Model inputs of one hand pose into ``x[x_off : x_off + d]``; False if not all finite.

    ``mirror`` (a left arm): ``p -> MIRROR p``, ``R -> MIRROR R diag(1, 1, -1)``
    (:func:`humanlike.datasets.features.mirror_pose`).
    """
    if mirror:
        py = -py
        r02, r10, r11, r22 = -r02, -r10, -r11, -r22
    x[x_off] = px * scale
    x[x_off + 1] = py * scale
    x[x_off + 2] = pz * scale
    if d == 6:
        a, b, c = _rotvec9(r00, r01, r02, r10, r11, r12, r20, r21, r22)
        x[x_off + 3] = a
        x[x_off + 4] = b
        x[x_off + 5] = c
    t = 0.0
    for j in range(d):
        t += x[x_off + j]
    return math.isfinite(t)


@kernel
def pose_features(p, R, scale, mirror, x) -> bool:
    """Model inputs ``x`` ``(d,)`` (3 or 6) of a hand pose ``p (3,)``, ``R (3, 3)``.

    Position scaled by ``scale``, left arms mirrored; returns False if not all finite.
    """
    return _features9(
        p[0], p[1], p[2], R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2],
        R[2, 0], R[2, 1], R[2, 2], scale, mirror, x, 0, x.shape[0],
    )  # fmt: skip


@kernel
def _forward(fpar, ipar, work) -> None:
    """Clip the input in ``work`` (if enabled) and run the layers."""
    d = ipar[_I_D]
    x_off = ipar[_I_X]
    if ipar[_I_CLIP] != 0:
        for j in range(d):
            v = work[x_off + j]
            hi = fpar[_F_LO + d + j]
            lo = fpar[_F_LO + j]
            if v > hi:
                v = hi
            if v < lo:
                v = lo
            work[x_off + j] = v
    for layer in range(ipar[_I_NL]):
        h = _I_LAYERS + _LF * layer
        in_off = ipar[h]
        n_out = ipar[h + 1]
        out_off = ipar[h + 2]
        K = ipar[h + 3]
        idx_off = ipar[h + 4]
        val_off = ipar[h + 5]
        bias_off = ipar[h + 6]
        act = ipar[h + 7]
        # views: simpler address arithmetic than flat offsets (about 2x faster here)
        xin = work[in_off:]
        idx = ipar[idx_off : idx_off + n_out * K].reshape((n_out, K))
        val = fpar[val_off : val_off + n_out * K].reshape((n_out, K))
        bias = fpar[bias_off : bias_off + n_out]
        out = work[out_off : out_off + n_out]
        for i in range(n_out):
            s = 0.0
            for k in range(K):
                s += val[i, k] * xin[idx[i, k]]
            s += bias[i]
            if act == ACT_RELU:
                s = s if s > 0.0 else 0.0
            elif act == ACT_TANH:
                s = math.tanh(s)
            out[i] = s


@kernel
def _head(fpar, ipar, work) -> float:
    o = ipar[_I_O]
    if ipar[_I_SINCOS] != 0:
        return math.atan2(work[o], work[o + 1])
    return wrap(work[o] + fpar[_F_PSI])


@kernel
def net_output(x, fpar, ipar, work) -> None:
    """Raw network output of one input ``x (d,)``, left in ``work[ipar[_I_O]:][:k]``."""
    x_off = ipar[_I_X]
    for j in range(ipar[_I_D]):
        work[x_off + j] = x[j]
    _forward(fpar, ipar, work)


@kernel
def x_psi(x, fpar, ipar, work) -> float:
    """Psi [rad] in (-pi, pi] of one model input ``x (d,)`` (clip, network, head)."""
    net_output(x, fpar, ipar, work)
    return _head(fpar, ipar, work)


@kernel
def _pose9_psi(
    px, py, pz, r00, r01, r02, r10, r11, r12, r20, r21, r22, scale, mirror, fpar, ipar, work
):
    """Features, network and head of one pose given entry by entry; NaN if not finite."""
    ok = _features9(
        px, py, pz, r00, r01, r02, r10, r11, r12, r20, r21, r22,
        scale, mirror, work, ipar[_I_X], ipar[_I_D],
    )  # fmt: skip
    if not ok:
        return math.nan
    _forward(fpar, ipar, work)
    psi = _head(fpar, ipar, work)
    return -psi if mirror else psi


@kernel
def pose_psi(p, R, scale, mirror, fpar, ipar, work) -> float:
    """Psi [rad] of a hand pose in the shoulder frame (``SwivelModel.predict_pose``).

    ``p (3,)``, ``R (3, 3)`` (ignored by 3-D models), ``scale`` = reference / actual arm length,
    ``mirror`` for a left arm (the result is negated back). NaN if the features are not finite.
    """
    return _pose9_psi(
        p[0], p[1], p[2], R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2],
        R[2, 0], R[2, 1], R[2, 2], scale, mirror, fpar, ipar, work,
    )  # fmt: skip


@kernel
def _map_pose9(p, R, pre):
    """The pose ``(a p + R b - c, R Q)`` of ``pre`` (:func:`mapped_pose_psi`), entry by entry."""
    a = pre[_P_A]
    wx = p[0] * a + (R[0, 0] * pre[1] + R[0, 1] * pre[2] + R[0, 2] * pre[3]) - pre[4]
    wy = p[1] * a + (R[1, 0] * pre[1] + R[1, 1] * pre[2] + R[1, 2] * pre[3]) - pre[5]
    wz = p[2] * a + (R[2, 0] * pre[1] + R[2, 1] * pre[2] + R[2, 2] * pre[3]) - pre[6]
    if pre[_P_ID] != 0.0:
        r00, r01, r02 = R[0, 0], R[0, 1], R[0, 2]
        r10, r11, r12 = R[1, 0], R[1, 1], R[1, 2]
        r20, r21, r22 = R[2, 0], R[2, 1], R[2, 2]
    else:
        q = _P_Q
        r00 = R[0, 0] * pre[q] + R[0, 1] * pre[q + 3] + R[0, 2] * pre[q + 6]
        r01 = R[0, 0] * pre[q + 1] + R[0, 1] * pre[q + 4] + R[0, 2] * pre[q + 7]
        r02 = R[0, 0] * pre[q + 2] + R[0, 1] * pre[q + 5] + R[0, 2] * pre[q + 8]
        r10 = R[1, 0] * pre[q] + R[1, 1] * pre[q + 3] + R[1, 2] * pre[q + 6]
        r11 = R[1, 0] * pre[q + 1] + R[1, 1] * pre[q + 4] + R[1, 2] * pre[q + 7]
        r12 = R[1, 0] * pre[q + 2] + R[1, 1] * pre[q + 5] + R[1, 2] * pre[q + 8]
        r20 = R[2, 0] * pre[q] + R[2, 1] * pre[q + 3] + R[2, 2] * pre[q + 6]
        r21 = R[2, 0] * pre[q + 1] + R[2, 1] * pre[q + 4] + R[2, 2] * pre[q + 7]
        r22 = R[2, 0] * pre[q + 2] + R[2, 1] * pre[q + 5] + R[2, 2] * pre[q + 8]
    return wx, wy, wz, r00, r01, r02, r10, r11, r12, r20, r21, r22


@kernel
def mapped_pose_features(p, R, pre, scale, mirror, x) -> bool:
    """Model inputs ``x (d,)`` of the mapped pose of :func:`mapped_pose_psi`; False if not
    finite (the residual models' pose path: the features, then networks + prior).
    """
    wx, wy, wz, r00, r01, r02, r10, r11, r12, r20, r21, r22 = _map_pose9(p, R, pre)
    return _features9(
        wx, wy, wz, r00, r01, r02, r10, r11, r12, r20, r21, r22, scale, mirror, x, 0, x.shape[0]
    )


@kernel
def mapped_pose_psi(p, R, pre, scale, mirror, fpar, ipar, work) -> float:
    """:func:`pose_psi` of the pose ``(a p + R b - c, R Q)`` (``Q = I`` when ``pre[7] != 0``).

    ``pre`` ``(17,)``: ``a, b (3), c (3), identity flag, Q (3x3 row-major)``.
    """
    wx, wy, wz, r00, r01, r02, r10, r11, r12, r20, r21, r22 = _map_pose9(p, R, pre)
    return _pose9_psi(
        wx, wy, wz, r00, r01, r02, r10, r11, r12, r20, r21, r22, scale, mirror, fpar, ipar, work
    )


# ---------------------------------------------------------------------- ensembles
@kernel
def _ens_sum(x, fpar, ipar, work, eo):
    """Sums of ``sin psi_m`` and ``cos psi_m`` over the members ``m`` of a packed ensemble.

    ``eo`` ``(M + 1, 3)``: the start of member ``m`` in ``fpar``, ``ipar`` and ``work``.
    """
    s = 0.0
    c = 0.0
    for m in range(eo.shape[0] - 1):
        p = x_psi(
            x,
            fpar[eo[m, 0] : eo[m + 1, 0]],
            ipar[eo[m, 1] : eo[m + 1, 1]],
            work[eo[m, 2] : eo[m + 1, 2]],
        )
        s += math.sin(p)
        c += math.cos(p)
    return s, c


@kernel
def _spread(s, c, n, cal) -> float:
    """Calibrated std ``sqrt((a sd)^2 + b^2)`` from the sums of ``n`` unit vectors ``(s, c)``."""
    r = math.sqrt(s * s + c * c) / n
    if r > 1.0:
        r = 1.0
    sd = math.sqrt(-2.0 * math.log(r)) if r > 0.0 else math.inf
    a = cal[0] * sd if cal[0] > 0.0 else 0.0  # a = 0: the constant b, even for sd = inf
    return math.sqrt(a * a + cal[1] * cal[1])


@kernel
def ens_x_psi(x, fpar, ipar, work, eo) -> float:
    """Circular mean psi [rad] of the members of a packed ensemble for one input ``x (d,)``."""
    s, c = _ens_sum(x, fpar, ipar, work, eo)
    return math.atan2(s, c)


@kernel
def ens_x_psi_std(x, fpar, ipar, work, eo, cal):
    """``(psi, std)`` [rad] of one input ``x (d,)``: circular mean and calibrated spread."""
    s, c = _ens_sum(x, fpar, ipar, work, eo)
    return math.atan2(s, c), _spread(s, c, eo.shape[0] - 1, cal)


@kernel
def _ens_pose9(
    px, py, pz, r00, r01, r02, r10, r11, r12, r20, r21, r22, scale, mirror,
    fpar, ipar, work, eo, cal, xbuf,
):  # fmt: skip
    ok = _features9(
        px, py, pz, r00, r01, r02, r10, r11, r12, r20, r21, r22,
        scale, mirror, xbuf, 0, xbuf.shape[0],
    )  # fmt: skip
    if not ok:
        return math.nan, math.nan
    s, c = _ens_sum(xbuf, fpar, ipar, work, eo)
    psi = math.atan2(s, c)
    return (-psi if mirror else psi), _spread(s, c, eo.shape[0] - 1, cal)


@kernel
def ens_pose_psi_std(p, R, scale, mirror, fpar, ipar, work, eo, cal, xbuf):
    """``(psi, std)`` [rad] of a hand pose (:func:`pose_psi` for a packed ensemble).

    ``xbuf`` ``(d,)`` receives the features; ``(nan, nan)`` if they are not finite.
    """
    return _ens_pose9(
        p[0], p[1], p[2], R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2],
        R[2, 0], R[2, 1], R[2, 2], scale, mirror, fpar, ipar, work, eo, cal, xbuf,
    )  # fmt: skip


@kernel
def ens_mapped_pose_psi_std(p, R, pre, scale, mirror, fpar, ipar, work, eo, cal, xbuf):
    """``(psi, std)`` [rad] of the mapped pose of :func:`mapped_pose_psi`, for an ensemble."""
    wx, wy, wz, r00, r01, r02, r10, r11, r12, r20, r21, r22 = _map_pose9(p, R, pre)
    return _ens_pose9(
        wx, wy, wz, r00, r01, r02, r10, r11, r12, r20, r21, r22, scale, mirror,
        fpar, ipar, work, eo, cal, xbuf,
    )  # fmt: skip


class PackedNet:
    """A feed-forward network packed for the kernels (see the module docstring).

    Args:
        layers: ``(W, b, act, in_off)`` per layer: ``W (n_out, n_in)``, ``b (n_out,)``, ``act``
            one of ``ACT_*``, ``in_off`` the start of its input in ``work`` (``None``: the
            previous layer's output; the first layer's default is the network input ``x``).
        d: Input size; ``x`` lives at ``work[x_off : x_off + d]``.
        work_size: Length of ``work``; ``x_off``: where ``x`` lives; ``out_offs``: where each
            layer writes (all chosen by the caller, so inputs can be concatenations).
    """

    def __init__(self, layers, d: int, x_off: int, out_offs, work_size: int) -> None:
        nl = len(layers)
        k = layers[-1][0].shape[0]
        head_i = np.zeros(_I_LAYERS + _LF * nl, np.int64)
        head_i[[_I_D, _I_K, _I_NL, _I_X, _I_O]] = d, k, nl, x_off, out_offs[-1]
        fparts = [np.zeros(1 + 2 * d)]
        fparts[0][_F_LO : _F_LO + d] = -np.inf
        fparts[0][_F_LO + d :] = np.inf
        iparts = [head_i]
        f_len, i_len = fparts[0].size, head_i.size
        prev_out = x_off
        for li, (W, b, act, in_off) in enumerate(layers):
            W = np.asarray(W, np.float64)
            n_out = W.shape[0]
            nz = [np.flatnonzero(W[i]) for i in range(n_out)]
            K = max(1, max(len(z) for z in nz))
            idx = np.zeros((n_out, K), np.int64)
            val = np.zeros((n_out, K))
            for i, z in enumerate(nz):
                idx[i, : len(z)] = z
                val[i, : len(z)] = W[i, z]
            h = _I_LAYERS + _LF * li
            head_i[h : h + _LF] = (
                prev_out if in_off is None else in_off,
                n_out,
                out_offs[li],
                K,
                i_len,
                f_len,
                f_len + val.size,
                act,
            )
            iparts.append(idx.ravel())
            fparts += [val.ravel(), np.asarray(b, np.float64).ravel()]
            i_len += idx.size
            f_len += val.size + n_out
            prev_out = out_offs[li]
        self.d, self.k = d, k
        self.fpar = np.ascontiguousarray(np.concatenate(fparts))
        self.ipar = np.ascontiguousarray(np.concatenate(iparts))
        self.work = np.zeros(work_size)
        self.out = self.work[out_offs[-1] : out_offs[-1] + k]

    def set_clip(self, lo: NDArray[np.float64] | None, hi: NDArray[np.float64] | None) -> None:
        """Clip inputs to ``[lo, hi]`` inside the kernels (``None``: no clipping)."""
        d = self.d
        if lo is None or hi is None:
            self.ipar[_I_CLIP] = 0
            return
        self.fpar[_F_LO : _F_LO + d] = lo
        self.fpar[_F_LO + d : _F_LO + 2 * d] = hi
        self.ipar[_I_CLIP] = 1

    def set_head(self, sincos: bool, psi_center: float) -> None:
        """Head finish of :func:`x_psi`: atan2 of two outputs or ``wrap(o0 + psi_center)``."""
        self.ipar[_I_SINCOS] = int(bool(sincos))
        self.fpar[_F_PSI] = float(psi_center)

    def raw(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Raw output of one input ``x (d,)`` (a view of the work buffer)."""
        net_output(x, self.fpar, self.ipar, self.work)
        return self.out


class PackedEnsemble:
    """The members of an ensemble packed end to end for the ``ens_*`` kernels.

    Args:
        nets: The members' :class:`PackedNet` (same input size and head; their clipping and
            head settings are copied as they are now).
        cal: Calibration ``(a, b)`` of the standard deviation ``sqrt((a s)^2 + b^2)`` [-, rad].

    Attributes:
        fpar, ipar, work: The members' arrays concatenated (copies: the members keep theirs).
        eo: ``(M + 1, 3)`` int64, where member ``m`` starts in ``fpar``, ``ipar``, ``work``.
        cal: ``(2,)`` float64 ``[a, b]`` (change it in place to recalibrate).
        xbuf: ``(d,)`` feature buffer of the pose kernels.
    """

    def __init__(self, nets, cal=(1.0, 0.0)) -> None:
        if not nets or len({n.d for n in nets}) != 1:
            raise InvalidInputError(
                f"Expected ensemble members of one input size, got {[n.d for n in nets]}"
            )
        eo = np.zeros((len(nets) + 1, 3), np.int64)
        for m, n in enumerate(nets):
            eo[m + 1] = eo[m] + (n.fpar.size, n.ipar.size, n.work.size)
        self.eo = eo
        self.fpar = np.ascontiguousarray(np.concatenate([n.fpar for n in nets]))
        self.ipar = np.ascontiguousarray(np.concatenate([n.ipar for n in nets]))
        self.work = np.zeros(int(eo[-1, 2]))
        self.cal = np.asarray(cal, dtype=np.float64).reshape(2).copy()
        self.xbuf = np.zeros(nets[0].d)
        self.n_members = len(nets)


# ---------------------------------------------------------------------- residual models
# A residual model (``SwivelModel.base_``, a comfort prior) adds the prior's psi of the same
# input to the networks' psi. One kernel call each, so that the 1 kHz loop pays one dispatch:
# ``bw`` the prior's parameters (ComfortPrior.as_array), ``bp (3,)``, ``bR (3, 3)`` its work.
_L1, _L2 = REFERENCE_LENGTHS


@kernel
def res_x_psi(x, fpar, ipar, work, bw, bp, bR) -> float:
    """Psi [rad] of one input ``x (d,)`` of a residual model: network + prior, wrapped."""
    return wrap(x_psi(x, fpar, ipar, work) + _feature_psi(x, _L1, _L2, bw, bp, bR))


@kernel
def res_ens_x_psi(x, fpar, ipar, work, eo, bw, bp, bR) -> float:
    """Psi [rad] of one input of a residual ensemble: members' circular mean + prior."""
    return wrap(ens_x_psi(x, fpar, ipar, work, eo) + _feature_psi(x, _L1, _L2, bw, bp, bR))


@kernel
def res_ens_x_psi_std(x, fpar, ipar, work, eo, cal, bw, bp, bR):
    """``(psi, std)`` [rad] of one input of a residual ensemble (the std is the members')."""
    psi, sd = ens_x_psi_std(x, fpar, ipar, work, eo, cal)
    return wrap(psi + _feature_psi(x, _L1, _L2, bw, bp, bR)), sd


@kernel
def res_mapped_pose_psi(p, R, pre, fpar, ipar, work, bw, scratch) -> float:
    """:func:`mapped_pose_psi` of a residual network; NaN if the pose is not finite.

    Arguments packed for the control loop (each array argument costs about 0.1 us of
    dispatch): ``pre`` ``(PRE_SIZE + 2,)`` is :func:`mapped_pose_psi`'s, then the length scale
    and the mirror flag (1.0: a left arm); ``scratch`` ``(d + 12,)`` holds the features ``x``
    then the prior's work arrays (3 and 3 x 3).
    """
    scale, mirror = pre[PRE_SIZE], pre[PRE_SIZE + 1] != 0.0
    x, bp, bR = _res_scratch(scratch)
    if not mapped_pose_features(p, R, pre, scale, mirror, x):
        return math.nan
    psi = res_x_psi(x, fpar, ipar, work, bw, bp, bR)
    return -psi if mirror else psi


@kernel
def res_ens_mapped_pose_psi_std(p, R, pre, fpar, ipar, work, eo, cal, bw, scratch):
    """``(psi, std)`` of the mapped pose for a residual ensemble; psi NaN if not finite
    (``pre`` and ``scratch`` as in :func:`res_mapped_pose_psi`).
    """
    scale, mirror = pre[PRE_SIZE], pre[PRE_SIZE + 1] != 0.0
    x, bp, bR = _res_scratch(scratch)
    if not mapped_pose_features(p, R, pre, scale, mirror, x):
        return math.nan, math.nan
    psi, sd = res_ens_x_psi_std(x, fpar, ipar, work, eo, cal, bw, bp, bR)
    return (-psi if mirror else psi), sd


@kernel
def _res_scratch(scratch):
    """``(x (d,), bp (3,), bR (3, 3))``: views into a residual pose path's scratch array."""
    d = scratch.shape[0] - 12
    return scratch[:d], scratch[d : d + 3], scratch[d + 3 :].reshape(3, 3)
