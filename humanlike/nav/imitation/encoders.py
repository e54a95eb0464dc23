"""Image encoders of the policies: ResNet-18 (the paper's) and a small CNN, behind one interface.

Both map an image batch ``(N, C, H, W)`` to features ``(N, out_features)``:

* :class:`ResNet18Encoder`: the ResNet-18 of He et al. (2016), "Deep residual learning for image
  recognition", Table 1, written here from that description (torchvision is not installed and no
  pre-trained weights can be downloaded on this machine, so it is always trained from scratch):
  a 7x7/2 convolution with 64 maps, batch norm, ReLU, a 3x3/2 max-pool, then four stages of two
  basic blocks (two 3x3 convolutions with batch norm, the identity or a 1x1/2 projection as the
  shortcut) with 64, 128, 256, 512 maps, the first block of stages 2-4 halving the resolution,
  and a global average pool: 512 features. The first convolution takes ``C`` channels (1 for a
  depth image) instead of 3; otherwise the layers are those of the paper (11.2 M parameters with
  ``C = 1``).
* :class:`SmallCNNEncoder`: our fast alternative (not from the paper) for CPU runs: four strided
  convolutions (5x5/2 with 16 maps, then 3x3/2 with 32, 64, 64 maps), ReLU after each, and an
  adaptive average pool to a 2 x 4 grid, which keeps where (left, centre, right) the obstacles
  are: 64 * 2 * 4 = 512 features, the ResNet's width, so the heads do not change.

:func:`build_encoder` picks one by name (``"resnet18"`` or ``"small"``).
"""

from __future__ import annotations

import torch
from torch import nn

from humanlike.exceptions import InvalidInputError

__all__ = ["Encoder", "ResNet18Encoder", "SmallCNNEncoder", "build_encoder", "ENCODERS"]

ENCODERS = ("resnet18", "small")


class Encoder(nn.Module):
    """An image encoder: ``forward(x (N, C, H, W)) -> (N, out_features)``."""

    out_features: int = 512


class _BasicBlock(nn.Module):
    """Two 3x3 convolutions with batch norm and a shortcut (He et al. 2016, Fig. 2)."""

    def __init__(self, cin: int, cout: int, stride: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.shortcut: nn.Module = nn.Identity()
        if stride != 1 or cin != cout:  # option B of the paper: a 1x1 projection
            self.shortcut = nn.Sequential(
                nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout)
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Features ``(N, 512)`` of the images ``x`` ``(N, C, H, W)``."""
        y = torch.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return torch.relu(y + self.shortcut(x))


class ResNet18Encoder(Encoder):
    """ResNet-18 without its classifier: ``(N, C, H, W) -> (N, 512)``, trained from scratch.

    Args:
        in_channels: Channels of the input image (1 for depth).
    """

    def __init__(self, in_channels: int = 1) -> None:
        super().__init__()
        self.stem = nn.Sequential(
            nn.Conv2d(in_channels, 64, 7, 2, 3, bias=False),
            nn.BatchNorm2d(64),
            nn.ReLU(inplace=True),
            nn.MaxPool2d(3, 2, 1),
        )
        stages = []
        cin = 64
        for i, cout in enumerate((64, 128, 256, 512)):
            stride = 1 if i == 0 else 2
            stages.append(nn.Sequential(_BasicBlock(cin, cout, stride), _BasicBlock(cout, cout, 1)))
            cin = cout
        self.stages = nn.Sequential(*stages)
        self.pool = nn.AdaptiveAvgPool2d(1)
        self.out_features = 512
        for m in self.modules():  # He initialisation, as in the paper
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Features ``(N, 512)`` of the images ``x`` ``(N, C, H, W)``."""
        return self.pool(self.stages(self.stem(x))).flatten(1)


class SmallCNNEncoder(Encoder):
    """Four strided convolutions and a 2 x 4 average pool: ``(N, C, H, W) -> (N, 512)``.

    Args:
        in_channels: Channels of the input image (1 for depth).
    """

    def __init__(self, in_channels: int = 1) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(in_channels, 16, 5, 2, 2),
            nn.ReLU(inplace=True),
            nn.Conv2d(16, 32, 3, 2, 1),
            nn.ReLU(inplace=True),
            nn.Conv2d(32, 64, 3, 2, 1),
            nn.ReLU(inplace=True),
            nn.Conv2d(64, 64, 3, 2, 1),
            nn.ReLU(inplace=True),
            nn.AdaptiveAvgPool2d((2, 4)),
        )
        self.out_features = 64 * 2 * 4

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Features ``(N, 512)`` of the images ``x`` ``(N, C, H, W)``."""
        return self.net(x).flatten(1)


def build_encoder(name: str, in_channels: int = 1) -> Encoder:
    """The encoder called ``name`` (one of :data:`ENCODERS`).

    Raises:
        InvalidInputError: ``name`` is not one of :data:`ENCODERS`.
    """
    if name == "resnet18":
        return ResNet18Encoder(in_channels)
    if name == "small":
        return SmallCNNEncoder(in_channels)
    raise InvalidInputError(f"expected an encoder in {list(ENCODERS)}, got {name!r}")
