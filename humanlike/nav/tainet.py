"""TaiNet: the depth-image CNN of seeds/002 (Tai, Li and Liu 2017) and its model file.

Exactly the paper's network (its "Network configuration" section and Figure 2):

======================  =====================================  ==============
stage                   layer                                  output
======================  =====================================  ==============
input                   depth map, 1 channel                   1 x 120 x 160
1                       conv 5x5, 32 kernels, pad 2; ReLU;     32 x 60 x 80
                        max-pool 2x2 stride 2
2                       conv 5x5, 32 kernels, pad 2; ReLU;     32 x 30 x 40
                        max-pool 2x2 stride 2
3                       conv 5x5, 64 kernels, pad 2; ReLU;     64 x 15 x 20
                        max-pool 2x2 stride 2
head                    fully connected 19200 -> 5             5 scores
decision                softmax                                5 confidences
======================  =====================================  ==============

"64 feature maps of size 20 x 15" (width x height) need the "same" padding of 2 on each 5x5
convolution and pools without padding; the flattened map has the paper's 19,200 entries
(``g_i in R^19200``). 173,733 parameters. The classes are those of
:mod:`~humanlike.nav.operator` (0 full right ... 4 full left).

**Input.** A depth image [m], shape ``(120, 160)``, 0 for missing pixels, scaled by
:data:`DEPTH_SCALE` (4 m, the far end of the range) so that valid pixels lie in ``(0.2, 1]`` and
missing ones at 0. :func:`prepare` checks and scales it (wrong size or NaN:
:class:`~humanlike.nav.exceptions.DepthImageError`); :meth:`TaiNet.confidences` applies the
same check to the scaled tensor it is given.

**Model file** (:func:`save_tainet` / :func:`load_tainet`): safetensors with the weights and, in
its metadata, the format tag, the temperature and a JSON ``meta`` object (training facts, the
library version). A corrupt file, another format or a tensor of the wrong shape raises
:class:`~humanlike.nav.exceptions.NavModelFileError`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from humanlike._io import atomic_path, check_regular_file
from humanlike.nav.camera import check_depth_image
from humanlike.nav.exceptions import DepthImageError, NavModelFileError

__all__ = ["TaiNet", "DEPTH_SCALE", "INPUT_SHAPE", "prepare", "save_tainet", "load_tainet"]

DEPTH_SCALE = 4.0  # [m]
_SCALED_UNIT = f"[depth / {DEPTH_SCALE:g} m]"  # the unit of prepare's output, in messages
INPUT_SHAPE = (120, 160)  # (height, width) [px]
_FORMAT = "humanlike.nav.tainet/1"


class TaiNet(nn.Module):
    """The paper's network (module docstring); ``forward`` returns the 5 class scores (logits).

    Attributes:
        temperature: Softmax temperature fitted on validation data (1.0: the paper's softmax);
            a buffer, saved with the weights.
    """

    temperature: torch.Tensor

    def __init__(self) -> None:
        super().__init__()
        self.features = nn.Sequential(
            nn.Conv2d(1, 32, 5, padding=2),
            nn.ReLU(),
            nn.MaxPool2d(2, 2),
            nn.Conv2d(32, 32, 5, padding=2),
            nn.ReLU(),
            nn.MaxPool2d(2, 2),
            nn.Conv2d(32, 64, 5, padding=2),
            nn.ReLU(),
            nn.MaxPool2d(2, 2),
        )
        self.fc = nn.Linear(64 * 15 * 20, 5)
        self.register_buffer("temperature", torch.ones(()))

    def feature_maps(self, x: torch.Tensor) -> torch.Tensor:
        """The last stage's maps, shape ``(n, 64, 15, 20)``, for input ``(n, 1, 120, 160)``."""
        return self.features(x)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Class scores, shape ``(n, 5)``, for scaled depth images ``(n, 1, 120, 160)``.

        Unchecked: training calls it on its own frame batches, :class:`TaiNetPolicy
        <humanlike.nav.decision.TaiNetPolicy>` on :func:`prepare`'s output; :meth:`confidences`
        checks its input.
        """
        return self.fc(torch.flatten(self.features(x), 1))

    def confidences(self, x: torch.Tensor, calibrated: bool = True) -> torch.Tensor:
        """Softmax confidences ``c``, shape ``(n, 5)`` (divided by the temperature if
        ``calibrated``).

        Args:
            x: Scaled depth images (:func:`prepare`'s output, depth [m] / :data:`DEPTH_SCALE`),
                shape ``(n, 1, 120, 160)`` or ``(n, 120, 160)``.
            calibrated: Divide the scores by :attr:`temperature`.

        Raises:
            DepthImageError: Not a tensor; or, with :func:`prepare`'s check (its messages in
                the scaled unit ``[depth / 4 m]``), the wrong shape, NaN/inf or negative entries.
        """
        if not isinstance(x, torch.Tensor):
            raise DepthImageError(
                f"Expected a torch.Tensor of scaled depth images (prepare's output), got "
                f"{type(x).__name__}"
            )
        # prepare's own check, on a view of the tensor (a copy only off the CPU or float32)
        a = x.detach().to("cpu", torch.float32).numpy()
        check_depth_image(a, INPUT_SHAPE, batch=True, unit=_SCALED_UNIT)
        z = self.forward(x.reshape(-1, 1, *INPUT_SHAPE))
        if calibrated:
            z = z / self.temperature
        return torch.softmax(z, dim=1)


def prepare(depth: object, batch: bool = False) -> torch.Tensor:
    """Checked, scaled network input from depth image(s) [m].

    Args:
        depth: Shape ``(120, 160)``, or with ``batch`` ``(n, 120, 160)`` / ``(n, 1, 120, 160)``.
        batch: Accept a batch.

    Returns:
        float32 tensor, shape ``(n, 1, 120, 160)`` (``n = 1`` without ``batch``).

    Raises:
        DepthImageError: Wrong shape, non-numeric, or NaN/inf.
    """
    a = check_depth_image(depth, INPUT_SHAPE, batch=batch)
    a = a.reshape(-1, 1, *INPUT_SHAPE)
    return torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32) / np.float32(DEPTH_SCALE))


def save_tainet(net: TaiNet, path: str | Path, meta: dict[str, Any] | None = None) -> Path:
    """Save weights, temperature and ``meta`` (JSON-ready) atomically; return the path."""
    from safetensors.torch import save_file

    from humanlike._version import __version__

    p = Path(path)
    info = {"format": _FORMAT, "meta": json.dumps({"version": __version__, **(meta or {})})}
    state = {k: v.detach().contiguous() for k, v in net.state_dict().items()}
    with atomic_path(p) as tmp:
        save_file(state, str(tmp), info)
    return p


def load_tainet(path: str | Path) -> tuple[TaiNet, dict[str, Any]]:
    """Load a model saved by :func:`save_tainet`; returns ``(net in eval mode, meta)``.

    Raises:
        NavModelFileError: Missing, not a regular file, corrupt, another format, a tensor of
            the wrong name, shape or dtype or with NaN/inf, or a temperature that is not > 0.
    """
    from safetensors import safe_open

    p = Path(path)
    check_regular_file(p, "TaiNet model file", NavModelFileError)
    try:
        with safe_open(str(p), framework="pt") as f:
            info = f.metadata() or {}
            tensors = {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118 - safe_open API
    except Exception as exc:
        raise NavModelFileError(
            f"cannot read TaiNet model file {p}: {exc}; expected a safetensors file written by "
            "humanlike.nav.tainet.save_tainet"
        ) from None
    if info.get("format") != _FORMAT:
        raise NavModelFileError(f"{p}: expected format {_FORMAT!r}, got {info.get('format')!r}")
    net = TaiNet()
    want = net.state_dict()
    if set(tensors) != set(want):
        raise NavModelFileError(f"{p}: expected tensors {sorted(want)}, got {sorted(tensors)}")
    for k, v in want.items():
        t = tensors[k]
        if t.shape != v.shape or t.dtype != v.dtype:
            raise NavModelFileError(
                f"{p}: expected {k} of shape {tuple(v.shape)} {v.dtype}, got "
                f"{tuple(t.shape)} {t.dtype}"
            )
        if not bool(torch.isfinite(t).all()):
            raise NavModelFileError(f"{p}: expected finite values in {k}, got NaN/inf")
    if not float(tensors["temperature"]) > 0.0:
        raise NavModelFileError(
            f"{p}: expected a temperature > 0, got {float(tensors['temperature'])}"
        )
    net.load_state_dict(tensors)
    try:
        meta = json.loads(info.get("meta", "{}"))
    except ValueError:
        meta = None
    if not isinstance(meta, dict):
        raise NavModelFileError(f"{p}: expected the stored meta as a JSON object")
    return net.eval(), meta


def n_parameters(net: nn.Module) -> int:
    """Number of trainable parameters."""
    return int(sum(p.numel() for p in net.parameters() if p.requires_grad))


def as_numpy(x: torch.Tensor) -> NDArray[np.float64]:
    """A detached float64 NumPy copy."""
    return x.detach().cpu().double().numpy()
