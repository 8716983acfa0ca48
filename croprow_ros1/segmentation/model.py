"""A compact U-Net for crop-row line segmentation (PyTorch; training and the torch backend only).

RGB in, one logit channel out. ``stem_stride`` = 2 makes the first convolution strided, so the
network sees the image at ``input_size`` but computes (and predicts) at half that resolution:
crop rows are long, smooth structures, and this halves the cost of the expensive top level.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class UNetConfig:
    """Architecture and input contract of a segmentation model."""

    base_width: int = 16     # channels of the top level; level i has base*2^i (capped at 8*base)
    depth: int = 4           # number of down-sampling steps after the stem
    input_size: int = 256    # square network input [px]
    stem_stride: int = 2     # 1: full-resolution output; 2: output at input_size / 2
    stem_kernel: int = 4     # strided stem kernel: 4 keeps output pixel centres on the input's
                             # (a 3x3 stride-2 stem shifts the output grid by half an input pixel)
    norm: str = "image"      # input normalisation (preprocess.NORMS); checkpoints without it: "fixed"

    def __post_init__(self):
        if (self.base_width < 2 or self.depth < 1 or self.stem_stride not in (1, 2)
                or self.stem_kernel not in (3, 4) or self.norm not in ("fixed", "image")):
            raise ValueError(f"invalid UNetConfig {self}")
        if self.input_size % (self.stem_stride * 2 ** self.depth):
            raise ValueError(f"input_size {self.input_size} must be divisible by "
                             f"{self.stem_stride * 2 ** self.depth}")

    @property
    def output_size(self) -> int:
        return self.input_size // self.stem_stride

    def to_dict(self) -> dict:
        return asdict(self)


def _block(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
        nn.Conv2d(cout, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
    )


class UNet(nn.Module):
    """U-Net (Ronneberger et al.) with configurable width, depth and an optional strided stem."""

    def __init__(self, config: UNetConfig | None = None):
        super().__init__()
        self.config = cfg = config or UNetConfig()
        widths = [min(cfg.base_width * 2 ** i, cfg.base_width * 8) for i in range(cfg.depth + 1)]
        if cfg.stem_stride == 2:
            self.stem = nn.Sequential(
                nn.Conv2d(3, widths[0], cfg.stem_kernel, stride=2, padding=1, bias=False),
                nn.BatchNorm2d(widths[0]), nn.ReLU(inplace=True), _block(widths[0], widths[0]))
        else:
            self.stem = _block(3, widths[0])
        self.down = nn.ModuleList(_block(widths[i], widths[i + 1]) for i in range(cfg.depth))
        self.up = nn.ModuleList(_block(widths[i + 1] + widths[i], widths[i])
                                for i in reversed(range(cfg.depth)))
        self.pool = nn.MaxPool2d(2)
        self.upsample = nn.Upsample(scale_factor=2, mode="bilinear", align_corners=False)
        self.head = nn.Conv2d(widths[0], 1, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        skips = [self.stem(x)]
        for block in self.down:
            skips.append(block(self.pool(skips[-1])))
        y = skips.pop()
        for block in self.up:
            y = block(torch.cat([self.upsample(y), skips.pop()], dim=1))
        return self.head(y)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
