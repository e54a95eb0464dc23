"""NumPy inference paths of the trained networks: no torch, no autograd, no per-call allocation.

Each network is compiled once (after training or loading) into float64 arrays:

* DCNN: Eq. 1 is affine in the input x and each convolution + BatchNorm (eval mode) is affine in
  its input, so the network is ``relu(A2 relu(A1 x + c1) + c2)`` followed by the linear head, with
  ``A1`` of shape ``(90, 6)`` and ``A2`` of shape ``(144, 90)`` obtained by evaluating the layers
  (BN folded) on basis vectors. One sample costs three small matrix-vector products into
  preallocated buffers.
* FFNN / CFNN: the input standardisation is folded into the first layer.
* LSTM: the gate equations of ``torch.nn.LSTM`` over the window, in NumPy.

``predict_one(x)`` takes a float64 array of shape ``(d,)`` (trusted) and returns the raw network
output in a preallocated buffer; ``predict_batch(X)`` takes ``(n, d)`` (or windows for the LSTM).
The DCNN and FFNN / CFNN single-sample path is one Numba kernel call on the network packed by
:class:`humanlike.learning._kernels.PackedNet` (attribute ``single``), which
:class:`~humanlike.learning.SwivelModel` also uses for its pose -> psi kernels; the batch path and
the LSTM stay NumPy.
"""

from __future__ import annotations

import numpy as np
import torch
from numpy.typing import NDArray

from humanlike.exceptions import InvalidInputError
from humanlike.learning._kernels import ACT_LINEAR, ACT_RELU, ACT_TANH, PackedNet

__all__ = ["DCNNFast", "FFNNFast", "LSTMFast", "compile_fast"]


def _affine_of(fn, n_in: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Matrix A and offset c of an affine map given as a torch function of ``(k, n_in)``."""
    with torch.no_grad():
        basis = torch.cat(
            [torch.zeros(1, n_in, dtype=torch.float64), torch.eye(n_in, dtype=torch.float64)]
        )
        out = fn(basis).reshape(n_in + 1, -1).numpy()
    c = out[0].copy()
    A = (out[1:] - c).T.copy()
    return np.ascontiguousarray(A), c


class DCNNFast:
    """BN-folded affine form of the DCNN (see the module docstring)."""

    def __init__(self, module, x_mean, x_std) -> None:
        m = module
        d = x_mean.shape[0]
        dm = {k: v.detach().to(torch.float64) for k, v in m.state_dict().items()}
        mean = torch.as_tensor(x_mean, dtype=torch.float64)
        std = torch.as_tensor(x_std, dtype=torch.float64)

        def bn(h, p):
            w, b = dm[p + ".weight"], dm[p + ".bias"]
            rm, rv = dm[p + ".running_mean"], dm[p + ".running_var"]
            eps = m.bn1.eps
            return (h - rm[None, :, None, None]) / torch.sqrt(rv + eps)[None, :, None, None] * w[
                None, :, None, None
            ] + b[None, :, None, None]

        def layer1(x):
            xh = torch.stack([x, x - mean, (x - mean) / std], dim=-1)[:, None]
            xh = torch.nn.functional.pad(xh, (0, 1, 0, 1))  # 'same' for the 2x2 kernel
            h = torch.nn.functional.conv2d(xh, dm["conv1.weight"], dm["conv1.bias"])
            return bn(h, "bn1")

        c1_ch = dm["conv1.weight"].shape[0]

        def layer2(h):
            h = h.reshape(-1, c1_ch, d, 3)
            h = torch.nn.functional.pad(h, (0, 1, 0, 1))
            h = torch.nn.functional.conv2d(h, dm["conv2.weight"], dm["conv2.bias"])
            return bn(h, "bn2")

        self.A1, self.c1 = _affine_of(layer1, d)
        self.A2, self.c2 = _affine_of(layer2, self.A1.shape[0])
        self.W3 = np.ascontiguousarray(dm["fc.weight"].numpy())
        self.b3 = dm["fc.bias"].numpy().copy()
        # single-sample path: one kernel call; work = [x (d) | h1 (n1) | h2 (n2) | o (k)]
        n1, n2 = self.A1.shape[0], self.A2.shape[0]
        self.single = PackedNet(
            [
                (self.A1, self.c1, ACT_RELU, None),
                (self.A2, self.c2, ACT_RELU, None),
                (self.W3, self.b3, ACT_LINEAR, None),
            ],
            d,
            x_off=0,
            out_offs=[d, d + n1, d + n1 + n2],
            work_size=d + n1 + n2 + self.W3.shape[0],
        )
        self.lo: NDArray[np.float64] | None = None
        self.hi: NDArray[np.float64] | None = None

    def set_clip(self, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> None:
        """Clip single-sample inputs to ``[lo, hi]`` inside :meth:`predict_one`."""
        self.lo, self.hi = np.asarray(lo, float).copy(), np.asarray(hi, float).copy()
        self.single.set_clip(self.lo, self.hi)

    def predict_one(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Raw output for one input ``(d,)`` (a view of an internal buffer)."""
        return self.single.raw(x)

    def predict_batch(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """Raw outputs ``(n, k)`` for inputs ``(n, d)``."""
        h = np.maximum(X @ self.A1.T + self.c1, 0.0)
        h = np.maximum(h @ self.A2.T + self.c2, 0.0)
        return h @ self.W3.T + self.b3


class FFNNFast:
    """FFNN / CFNN with the input standardisation folded into the weights."""

    def __init__(self, module, x_mean, x_std) -> None:
        sd = {k: v.detach().to(torch.float64).numpy() for k, v in module.state_dict().items()}
        W1 = sd["hidden.weight"] / x_std[None, :]
        self.W1 = np.ascontiguousarray(W1)
        self.b1 = sd["hidden.bias"] - W1 @ x_mean
        self.W2 = np.ascontiguousarray(sd["out.weight"])
        self.b2 = sd["out.bias"].copy()
        self.Wd: NDArray[np.float64] | None = None
        if "direct.weight" in sd:
            Wd = sd["direct.weight"] / x_std[None, :]
            self.Wd = np.ascontiguousarray(Wd)
            self.b2 = self.b2 - Wd @ x_mean
        # single-sample path: work = [h (H) | x (d) | o (k)]; the direct term is a second block of
        # the output layer's matrix acting on x, which follows h in the work buffer
        H, d, k = self.W1.shape[0], self.W1.shape[1], self.W2.shape[0]
        W_out = self.W2 if self.Wd is None else np.hstack([self.W2, self.Wd])
        self.single = PackedNet(
            [(self.W1, self.b1, ACT_TANH, None), (W_out, self.b2, ACT_LINEAR, 0)],
            d,
            x_off=H,
            out_offs=[0, H + d],
            work_size=H + d + k,
        )

    def set_clip(self, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> None:
        """Clip single-sample inputs to ``[lo, hi]`` inside :meth:`predict_one`."""
        self.single.set_clip(np.asarray(lo, float), np.asarray(hi, float))

    def predict_one(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Raw output for one input ``(d,)`` (a view of an internal buffer)."""
        return self.single.raw(x)

    def predict_batch(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """Raw outputs ``(n, k)`` for inputs ``(n, d)``."""
        o = np.tanh(X @ self.W1.T + self.b1) @ self.W2.T + self.b2
        if self.Wd is not None:
            o = o + X @ self.Wd.T
        return o


def _sigmoid(x, out):
    np.negative(x, out=out)
    np.exp(out, out=out)
    np.add(out, 1.0, out=out)
    np.reciprocal(out, out=out)
    return out


class LSTMFast:
    """``torch.nn.LSTM`` (one layer) + linear head over a window, in NumPy.

    ``predict_one`` pushes the sample into a ring buffer of the last ``window`` standardised
    inputs (the first sample fills the whole window) and runs the window; ``reset()`` clears it.
    """

    def __init__(self, module, x_mean, x_std, window: int) -> None:
        sd = {k: v.detach().to(torch.float64).numpy() for k, v in module.state_dict().items()}
        self.Wih = np.ascontiguousarray(sd["lstm.weight_ih_l0"])
        self.Whh = np.ascontiguousarray(sd["lstm.weight_hh_l0"])
        self.b = sd["lstm.bias_ih_l0"] + sd["lstm.bias_hh_l0"]
        self.Wo = np.ascontiguousarray(sd["out.weight"])
        self.bo = sd["out.bias"].copy()
        self.mean = np.asarray(x_mean, float)
        self.std = np.asarray(x_std, float)
        self.window = int(window)
        self.H = self.Whh.shape[1]
        self._buf = np.zeros((self.window, self.mean.shape[0]))
        self._filled = 0
        self._g = np.empty(4 * self.H)
        self._g2 = np.empty(4 * self.H)
        self._h = np.zeros(self.H)
        self._c = np.zeros(self.H)
        self._tmp = np.empty(self.H)
        self._o = np.empty(self.Wo.shape[0])

    def reset(self) -> None:
        """Forget the history of past inputs."""
        self._filled = 0

    def predict_one(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Push one raw input ``(d,)`` and return the raw output for the current window."""
        buf = self._buf
        z = (x - self.mean) / self.std
        if self._filled == 0:
            buf[:] = z
        else:
            buf[:-1] = buf[1:]
            buf[-1] = z
        self._filled = min(self._filled + 1, self.window)
        H = self.H
        h, c, g, g2, tmp = self._h, self._c, self._g, self._g2, self._tmp
        h[:] = 0.0
        c[:] = 0.0
        for t in range(self.window):
            np.dot(self.Wih, buf[t], out=g)
            np.dot(self.Whh, h, out=g2)
            np.add(g, g2, out=g)
            np.add(g, self.b, out=g)
            i_, f_, gg, o_ = g[:H], g[H : 2 * H], g[2 * H : 3 * H], g[3 * H :]
            _sigmoid(i_, i_)
            _sigmoid(f_, f_)
            np.tanh(gg, out=gg)
            _sigmoid(o_, o_)
            np.multiply(f_, c, out=c)
            np.multiply(i_, gg, out=tmp)
            np.add(c, tmp, out=c)
            np.tanh(c, out=tmp)
            np.multiply(o_, tmp, out=h)
        np.dot(self.Wo, h, out=self._o)
        np.add(self._o, self.bo, out=self._o)
        return self._o

    def predict_batch(self, Z: NDArray[np.float64]) -> NDArray[np.float64]:
        """Raw outputs ``(n, k)`` for standardised windows ``(n, window, d)``."""
        n = Z.shape[0]
        H = self.H
        h = np.zeros((n, H))
        c = np.zeros((n, H))
        for t in range(Z.shape[1]):
            g = Z[:, t] @ self.Wih.T + h @ self.Whh.T + self.b
            i_ = 1 / (1 + np.exp(-g[:, :H]))
            f_ = 1 / (1 + np.exp(-g[:, H : 2 * H]))
            gg = np.tanh(g[:, 2 * H : 3 * H])
            o_ = 1 / (1 + np.exp(-g[:, 3 * H :]))
            c = f_ * c + i_ * gg
            h = o_ * np.tanh(c)
        return h @ self.Wo.T + self.bo


def compile_fast(kind: str, module, x_mean, x_std, window: int = 1):
    """Build the NumPy inference object of a trained module (in eval mode)."""
    module.eval()
    if kind == "dcnn":
        return DCNNFast(module, x_mean, x_std)
    if kind in ("ffnn", "cfnn"):
        return FFNNFast(module, x_mean, x_std)
    if kind == "lstm":
        return LSTMFast(module, x_mean, x_std, window)
    raise InvalidInputError(f"Expected a model kind of dcnn, ffnn, cfnn or lstm, got {kind!r}")
