"""The feature pyramid over DLA-34: detectron2's ``FPN`` with the RetinaNet/FCOS P6-P7 block.

tridet's ``build_fcos_dla_fpn_backbone_p67`` wraps the DLA (``bottom_up``) in detectron2's
``FPN`` with ``in_features = [level3, level4, level5]``, 256 output channels, the configured
norm (FrozenBN for the KITTI DLA-34 model) and ``LastLevelP6P7(256, 256, "p5")``. Keys:
``fpn_lateral{3,4,5}`` (1x1), ``fpn_output{3,4,5}`` (3x3), ``top_block.p6``/``top_block.p7``
(3x3 stride 2 with bias) and ``bottom_up.*``. Outputs ``p3`` .. ``p7`` at strides 8 .. 128.
The official backbone reports a size divisibility of 128 (32, times 4 for P6 and P7).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from motslam.nets.dd3d.dla import DLA
from motslam.nets.dd3d.layers import ConvNorm


def _xavier_fill(conv: nn.Conv2d) -> None:
    """detectron2's ``c2_xavier_fill``: Kaiming-uniform with a=1, zero bias."""
    nn.init.kaiming_uniform_(conv.weight, a=1)
    if conv.bias is not None:
        nn.init.zeros_(conv.bias)


class LastLevelP6P7(nn.Module):
    """P6 = conv(P5) and P7 = conv(relu(P6)), both 3x3 stride 2 (input is P5: 256 channels)."""

    def __init__(self, in_channels: int, out_channels: int) -> None:
        super().__init__()
        self.p6 = nn.Conv2d(in_channels, out_channels, 3, 2, 1)
        self.p7 = nn.Conv2d(out_channels, out_channels, 3, 2, 1)
        for conv in (self.p6, self.p7):
            _xavier_fill(conv)

    def forward(self, p5: torch.Tensor) -> list[torch.Tensor]:
        """``[p6, p7]`` from ``p5``."""
        p6 = self.p6(p5)
        return [p6, self.p7(F.relu(p6))]


class FPN(nn.Module):
    """Top-down pyramid with lateral connections (sum fusion), plus P6 and P7."""

    def __init__(
        self,
        bottom_up: DLA,
        in_features: tuple[str, ...] = ("level3", "level4", "level5"),
        out_channels: int = 256,
        norm: str = "FrozenBN",
    ) -> None:
        super().__init__()
        self.bottom_up = bottom_up
        self.in_features = tuple(in_features)
        strides = [bottom_up.output_stride(f) for f in self.in_features]
        for a, b in zip(strides, strides[1:], strict=False):
            if b != 2 * a:
                raise ValueError(f"in_features: strides {strides} are not log2-contiguous")
        self._stages = [int(math.log2(s)) for s in strides]
        for feature, stage in zip(self.in_features, self._stages, strict=True):
            lateral = ConvNorm(bottom_up.output_channels(feature), out_channels, 1, norm=norm)
            output = ConvNorm(out_channels, out_channels, 3, padding=1, norm=norm)
            _xavier_fill(lateral)
            _xavier_fill(output)
            self.add_module(f"fpn_lateral{stage}", lateral)
            self.add_module(f"fpn_output{stage}", output)
        self.top_block = LastLevelP6P7(out_channels, out_channels)
        last = self._stages[-1]
        #: Output names, finest first: p3, p4, p5, p6, p7.
        self.out_features: tuple[str, ...] = tuple(f"p{s}" for s in self._stages) + (
            f"p{last + 1}",
            f"p{last + 2}",
        )
        #: Output strides, finest first: 8, 16, 32, 64, 128.
        self.strides: tuple[int, ...] = tuple(2 ** int(f[1:]) for f in self.out_features)
        self.out_channels = out_channels
        #: The official value: the coarsest input stride (32) times 4.
        self.size_divisibility = strides[-1] * 4

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        """``x`` (B, 3, H, W), H and W multiples of 32 -> ``[p3, p4, p5, p6, p7]``."""
        features = self.bottom_up(x)
        stages = self._stages[::-1]
        names = self.in_features[::-1]
        prev = self.get_submodule(f"fpn_lateral{stages[0]}")(features[names[0]])
        results = [self.get_submodule(f"fpn_output{stages[0]}")(prev)]
        for name, stage in zip(names[1:], stages[1:], strict=True):
            top_down = F.interpolate(prev, scale_factor=2.0, mode="nearest")
            prev = self.get_submodule(f"fpn_lateral{stage}")(features[name]) + top_down
            results.insert(0, self.get_submodule(f"fpn_output{stage}")(prev))
        results.extend(self.top_block(results[-1]))
        return results
