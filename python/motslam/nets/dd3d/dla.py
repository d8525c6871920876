"""DLA-34 (Yu et al., "Deep Layer Aggregation", CVPR 2018), the DD3D bottom-up backbone.

Module names follow tridet's ``feature_extractor/dla.py`` (itself adapted from ucbdrive/dla),
so the official DD3D checkpoint's ``backbone.bottom_up.*`` keys load unchanged:
``base_layer``, ``level0`` .. ``level5``; each tree has ``tree1``, ``tree2``, ``root.conv`` and,
where a block changes the channel count, ``project``. Convolutions carry no bias (the norm has
one). DLA-34 uses ``levels = [1, 1, 1, 2, 2, 1]``, ``channels = [16, 32, 64, 128, 256, 512]``
and the two-convolution :class:`BasicBlock`; ``level<i>`` has stride ``2**i``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from motslam.nets.dd3d.layers import ConvNorm

#: DLA-34 tree depths per level and channels per level.
DLA34_LEVELS: tuple[int, ...] = (1, 1, 1, 2, 2, 1)
DLA34_CHANNELS: tuple[int, ...] = (16, 32, 64, 128, 256, 512)


class BasicBlock(nn.Module):
    """Two 3x3 convolutions with a residual: ``relu(conv2(relu(conv1(x))) + residual)``."""

    def __init__(self, in_channels: int, out_channels: int, stride: int = 1, norm: str = "BN"):
        super().__init__()
        self.conv1 = ConvNorm(in_channels, out_channels, 3, stride=stride, padding=1, norm=norm)
        self.conv2 = ConvNorm(out_channels, out_channels, 3, padding=1, norm=norm)

    def forward(self, x: torch.Tensor, residual: torch.Tensor | None = None) -> torch.Tensor:
        """``residual`` defaults to ``x`` (same shape as the output)."""
        if residual is None:
            residual = x
        out = F.relu(self.conv1(x))
        out = self.conv2(out)
        return F.relu(out + residual)


class Root(nn.Module):
    """The aggregation node: a 1x1 convolution over the concatenated children, then ReLU."""

    def __init__(self, in_channels: int, out_channels: int, norm: str = "BN") -> None:
        super().__init__()
        self.conv = ConvNorm(in_channels, out_channels, 1, norm=norm)

    def forward(self, *children: torch.Tensor) -> torch.Tensor:
        """Aggregate ``children`` (their channels sum to ``in_channels``)."""
        return F.relu(self.conv(torch.cat(children, dim=1)))


class Tree(nn.Module):
    """A hierarchical deep-aggregation tree of ``levels`` levels of :class:`BasicBlock`.

    ``level_root`` feeds the (downsampled) input of the tree to its root as an extra child;
    a depth-1 tree ends in a :class:`Root`, a deeper one passes its children down to ``tree2``.
    """

    def __init__(
        self,
        levels: int,
        in_channels: int,
        out_channels: int,
        stride: int = 1,
        *,
        level_root: bool = False,
        root_dim: int = 0,
        norm: str = "BN",
    ) -> None:
        super().__init__()
        if root_dim == 0:
            root_dim = 2 * out_channels
        if level_root:
            root_dim += in_channels
        self.tree1: nn.Module
        self.tree2: nn.Module
        if levels == 1:
            self.tree1 = BasicBlock(in_channels, out_channels, stride, norm=norm)
            self.tree2 = BasicBlock(out_channels, out_channels, 1, norm=norm)
            self.root: Root | None = Root(root_dim, out_channels, norm=norm)
        else:
            self.tree1 = Tree(levels - 1, in_channels, out_channels, stride, norm=norm)
            self.tree2 = Tree(
                levels - 1, out_channels, out_channels, root_dim=root_dim + out_channels, norm=norm
            )
            self.root = None
        self.levels = levels
        self.level_root = level_root
        self.downsample: nn.Module | None = nn.MaxPool2d(stride, stride) if stride > 1 else None
        # As in tridet: no projection when tree1 is itself a tree (it would be unused).
        self.project: ConvNorm | None = None
        if in_channels != out_channels and levels == 1:
            self.project = ConvNorm(in_channels, out_channels, 1, norm=norm)

    def forward(
        self,
        x: torch.Tensor,
        residual: torch.Tensor | None = None,
        children: list[torch.Tensor] | None = None,
    ) -> torch.Tensor:
        """Aggregate ``x``; ``residual`` is ignored (the tree projects its own), as upstream."""
        children = [] if children is None else children
        bottom = self.downsample(x) if self.downsample is not None else x
        residual = self.project(bottom) if self.project is not None else bottom
        if self.level_root:
            children.append(bottom)
        x1 = self.tree1(x, residual)
        if self.root is not None:
            x2 = self.tree2(x1)
            return self.root(x2, x1, *children)
        children.append(x1)
        return self.tree2(x1, children=children)


class DLA(nn.Module):
    """The DLA bottom-up network; :meth:`forward` returns the requested ``level<i>`` maps."""

    def __init__(
        self,
        levels: tuple[int, ...] = DLA34_LEVELS,
        channels: tuple[int, ...] = DLA34_CHANNELS,
        out_features: tuple[str, ...] = ("level3", "level4", "level5"),
        norm: str = "FrozenBN",
    ) -> None:
        super().__init__()
        if len(levels) != 6 or len(channels) != 6:
            raise ValueError("levels, channels: expected six entries each")
        self.channels = channels
        self.base_layer = ConvNorm(3, channels[0], 7, padding=3, norm=norm, relu=True)
        self.level0 = self._conv_level(channels[0], channels[0], levels[0], 1, norm)
        self.level1 = self._conv_level(channels[0], channels[1], levels[1], 2, norm)
        self.level2 = Tree(levels[2], channels[1], channels[2], 2, level_root=False, norm=norm)
        self.level3 = Tree(levels[3], channels[2], channels[3], 2, level_root=True, norm=norm)
        self.level4 = Tree(levels[4], channels[3], channels[4], 2, level_root=True, norm=norm)
        self.level5 = Tree(levels[5], channels[4], channels[5], 2, level_root=True, norm=norm)
        known = {f"level{i}" for i in range(6)}
        for name in out_features:
            if name not in known:
                raise ValueError(f"out_features: {name!r} is not one of {sorted(known)}")
        self.out_features = tuple(out_features)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):  # detectron2's c2_msra_fill
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
                if m.bias is not None:
                    nn.init.zeros_(m.bias)

    @staticmethod
    def _conv_level(
        in_channels: int, out_channels: int, convs: int, stride: int, norm: str
    ) -> nn.Sequential:
        layers = [
            ConvNorm(
                in_channels if i == 0 else out_channels,
                out_channels,
                3,
                stride=stride if i == 0 else 1,
                padding=1,
                norm=norm,
                relu=True,
            )
            for i in range(convs)
        ]
        return nn.Sequential(*layers)

    def output_channels(self, name: str) -> int:
        """Channels of feature ``level<i>``."""
        return self.channels[int(name.removeprefix("level"))]

    @staticmethod
    def output_stride(name: str) -> int:
        """Stride of feature ``level<i>``: ``2**i``."""
        return 2 ** int(name.removeprefix("level"))

    def forward(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        """``x`` (B, 3, H, W) normalised image -> ``{"level3": ..., ...}``."""
        if x.dim() != 4:
            raise ValueError(f"x: expected (B, 3, H, W), got shape {tuple(x.shape)}")
        outputs: dict[str, torch.Tensor] = {}
        x = self.base_layer(x)
        stages: list[nn.Module] = [
            self.level0,
            self.level1,
            self.level2,
            self.level3,
            self.level4,
            self.level5,
        ]
        for i, stage in enumerate(stages):
            x = stage(x)
            if f"level{i}" in self.out_features:
                outputs[f"level{i}"] = x
        return outputs
