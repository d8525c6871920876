"""The FCOS 2D head and the FCOS3D head of DD3D, with the official module names.

``fcos2d_head`` (tridet ``FCOS2DHead``, version v2): ``cls_tower`` and ``box2d_tower``, four
3x3 convolutions each with one norm per FPN level (``cls_tower.<i>.weight``,
``cls_tower.<i>.norm.<level>.*``), then ``cls_logits`` (C), ``box2d_reg`` (4, l t r b) and
``centerness`` (1), all 3x3 with bias, and ``scales_box2d_reg.<level>.scale`` (init = stride).
The 2D regression is ``relu(scale * conv)``.

``fcos3d_head`` (tridet ``FCOS3DHead``): ``box3d_tower`` likewise, shared predictors
``box3d_quat.0`` (4C), ``box3d_ctr.0`` (2C), ``box3d_depth.0`` (C, no bias), ``box3d_size.0``
(3C), ``box3d_conf.0`` (C); per-level ``scales_proj_ctr`` (init stride), ``scales_size`` (1),
``scales_conf`` (1), ``scales_depth`` (init 0.3 std) and ``offsets_depth`` (init mean), and the
buffers ``mean_depth_per_level``/``std_depth_per_level``. A C-class output of K components is
laid out channel = component * C + class.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from motslam.nets.dd3d import config
from motslam.nets.dd3d.layers import LevelNormConv2d, Offset, Scale


def _tower(channels: int, num_convs: int, num_levels: int, norm: str) -> nn.Sequential:
    convs = [LevelNormConv2d(channels, num_levels, norm) for _ in range(num_convs)]
    for conv in convs:
        nn.init.kaiming_normal_(conv.weight, mode="fan_out", nonlinearity="relu")
    return nn.Sequential(*convs)


def _run_tower(tower: nn.Sequential, x: torch.Tensor, level: int) -> torch.Tensor:
    for conv in tower:
        x = conv(x, level)
    return x


def _predictor(in_channels: int, out_channels: int, bias: bool = True) -> nn.Conv2d:
    conv = nn.Conv2d(in_channels, out_channels, 3, stride=1, padding=1, bias=bias)
    nn.init.kaiming_uniform_(conv.weight, a=1)
    if conv.bias is not None:
        nn.init.zeros_(conv.bias)
    return conv


@dataclass
class FCOS2DOutputs:
    """Per-level raw 2D head outputs, each (B, K, H_l, W_l).

    Attributes:
        logits: class logits, K = C.
        box2d_reg: l, t, r, b distances in input pixels (already scaled, >= 0), K = 4.
        centerness: centerness logits, K = 1.
    """

    logits: list[torch.Tensor]
    box2d_reg: list[torch.Tensor]
    centerness: list[torch.Tensor]


@dataclass
class FCOS3DOutputs:
    """Per-level 3D head outputs after the per-level scales, each (B, K, H_l, W_l).

    Attributes:
        quat: allocentric quaternions (w, x, y, z), unnormalised, K = 4C.
        proj_ctr: projected-centre offsets from the location in pixels, K = 2C.
        depth: raw depth (before the focal-length rescaling), K = C.
        size: size deltas fed to ``tanh``, K = 3C.
        conf: 3D confidence logits, K = C.
    """

    quat: list[torch.Tensor]
    proj_ctr: list[torch.Tensor]
    depth: list[torch.Tensor]
    size: list[torch.Tensor]
    conf: list[torch.Tensor]


class FCOS2DHead(nn.Module):
    """Classification, 2D box regression and centerness over the FPN levels."""

    def __init__(
        self,
        num_classes: int,
        strides: tuple[int, ...],
        channels: int = config.FPN_CHANNELS,
        num_convs: int = config.NUM_TOWER_CONVS,
        norm: str = config.FCOS2D_NORM,
    ) -> None:
        super().__init__()
        self.num_classes = num_classes
        self.strides = tuple(strides)
        levels = len(strides)
        self.cls_tower = _tower(channels, num_convs, levels, norm)
        self.box2d_tower = _tower(channels, num_convs, levels, norm)
        self.cls_logits = _predictor(channels, num_classes)
        self.box2d_reg = _predictor(channels, 4)
        self.centerness = _predictor(channels, 1)
        self.scales_box2d_reg = nn.ModuleList(
            [Scale(s * config.BOX2D_SCALE_INIT_FACTOR) for s in strides]
        )

    def forward(self, features: list[torch.Tensor]) -> FCOS2DOutputs:
        """Run the head on ``[p3, ..., p7]``."""
        out = FCOS2DOutputs([], [], [])
        for level, feature in enumerate(features):
            cls_out = _run_tower(self.cls_tower, feature, level)
            box_out = _run_tower(self.box2d_tower, feature, level)
            out.logits.append(self.cls_logits(cls_out))
            out.centerness.append(self.centerness(box_out))
            reg = self.scales_box2d_reg[level](self.box2d_reg(box_out))
            out.box2d_reg.append(torch.relu(reg))
        return out


class FCOS3DHead(nn.Module):
    """Quaternion, projected centre, depth, size and confidence over the FPN levels."""

    mean_depth_per_level: torch.Tensor
    std_depth_per_level: torch.Tensor

    def __init__(
        self,
        num_classes: int,
        strides: tuple[int, ...],
        channels: int = config.FPN_CHANNELS,
        num_convs: int = config.NUM_TOWER_CONVS,
        norm: str = config.FCOS3D_NORM,
        mean_depth_per_level: tuple[float, ...] = config.MEAN_DEPTH_PER_LEVEL,
        std_depth_per_level: tuple[float, ...] = config.STD_DEPTH_PER_LEVEL,
    ) -> None:
        super().__init__()
        levels = len(strides)
        if len(mean_depth_per_level) != levels or len(std_depth_per_level) != levels:
            raise ValueError("mean/std_depth_per_level: expected one value per FPN level")
        self.num_classes = num_classes
        self.strides = tuple(strides)
        self.register_buffer("mean_depth_per_level", torch.tensor(mean_depth_per_level))
        self.register_buffer("std_depth_per_level", torch.tensor(std_depth_per_level))
        self.box3d_tower = _tower(channels, num_convs, levels, norm)
        c = num_classes
        self.box3d_quat = nn.ModuleList([_predictor(channels, 4 * c)])
        self.box3d_ctr = nn.ModuleList([_predictor(channels, 2 * c)])
        self.box3d_depth = nn.ModuleList([_predictor(channels, c, bias=False)])
        self.box3d_size = nn.ModuleList([_predictor(channels, 3 * c)])
        self.box3d_conf = nn.ModuleList([_predictor(channels, c)])
        self.scales_proj_ctr = nn.ModuleList(
            [Scale(s * config.PROJ_CTR_SCALE_INIT_FACTOR) for s in strides]
        )
        self.scales_size = nn.ModuleList([Scale(1.0) for _ in strides])
        self.scales_conf = nn.ModuleList([Scale(1.0) for _ in strides])
        self.scales_depth = nn.ModuleList(
            [Scale(s * config.DEPTH_SCALE_INIT_FACTOR) for s in std_depth_per_level]
        )
        self.offsets_depth = nn.ModuleList([Offset(m) for m in mean_depth_per_level])

    def forward(self, features: list[torch.Tensor]) -> FCOS3DOutputs:
        """Run the head on ``[p3, ..., p7]``; the per-level scales are applied here."""
        out = FCOS3DOutputs([], [], [], [], [])
        for level, feature in enumerate(features):
            t = _run_tower(self.box3d_tower, feature, level)
            out.quat.append(self.box3d_quat[0](t))
            out.proj_ctr.append(self.scales_proj_ctr[level](self.box3d_ctr[0](t)))
            depth = self.scales_depth[level](self.box3d_depth[0](t))
            out.depth.append(self.offsets_depth[level](depth))
            out.size.append(self.scales_size[level](self.box3d_size[0](t)))
            out.conf.append(self.scales_conf[level](self.box3d_conf[0](t)))
        return out
