"""The BTS decoder: up-convolutions, dense ASPP and local planar guidance (LPG) layers.

Module and attribute names follow the official PyTorch model (cleinc/bts, ``pytorch/bts.py``,
classes ``atrous_conv``, ``upconv``, ``reduction_1x1``, ``local_planar_guidance`` and ``bts``)
so that the official checkpoint's ``decoder.*`` keys load with ``strict=True``. The layer
sequence and arithmetic are the official ones; the code is written anew.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn

#: KITTI focal length (pixels) the official KITTI model's output is normalised to: its final
#: depth is multiplied by ``focal / KITTI_REFERENCE_FOCAL``.
KITTI_REFERENCE_FOCAL = 715.0873

#: Batch-norm settings of the official decoder (TensorFlow-like epsilon).
_BN_EPS = 1.1e-5
_BN_MOMENTUM = 0.01


def _bn(channels: int, eps: float = _BN_EPS) -> nn.BatchNorm2d:
    return nn.BatchNorm2d(channels, eps=eps, momentum=_BN_MOMENTUM, affine=True)


def _conv(in_channels: int, out_channels: int, kernel: int, dilation: int = 1) -> nn.Conv2d:
    padding = dilation * (kernel // 2)
    return nn.Conv2d(
        in_channels, out_channels, kernel, stride=1, padding=padding, dilation=dilation, bias=False
    )


class AtrousConv(nn.Module):
    """One dense-ASPP branch: [BN] -> ReLU -> 1x1 conv (2C) -> BN -> ReLU -> 3x3 dilated conv (C).

    Keys: ``atrous_conv.first_bn.*`` (absent for the first branch),
    ``atrous_conv.aconv_sequence.{1,2,4}.*`` (the 1x1 conv, its BN, the dilated conv).
    """

    def __init__(
        self, in_channels: int, out_channels: int, dilation: int, apply_bn_first: bool = True
    ) -> None:
        super().__init__()
        self.atrous_conv = nn.Sequential()
        if apply_bn_first:
            self.atrous_conv.add_module("first_bn", _bn(in_channels))
        self.atrous_conv.add_module(
            "aconv_sequence",
            nn.Sequential(
                nn.ReLU(),
                _conv(in_channels, out_channels * 2, 1),
                # The official inner BN keeps PyTorch's default epsilon (1e-5).
                _bn(out_channels * 2, eps=1e-5),
                nn.ReLU(),
                _conv(out_channels * 2, out_channels, 3, dilation=dilation),
            ),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B,Cin,H,W) -> (B,C,H,W)."""
        out: torch.Tensor = self.atrous_conv(x)
        return out


class UpConv(nn.Module):
    """Nearest-neighbour upsampling by ``ratio``, then a 3x3 conv and ELU (key ``conv.weight``)."""

    def __init__(self, in_channels: int, out_channels: int, ratio: int = 2) -> None:
        super().__init__()
        self.elu = nn.ELU()
        self.conv = _conv(in_channels, out_channels, 3)
        self.ratio = ratio

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B,Cin,H,W) -> (B,Cout,ratio*H,ratio*W)."""
        up = F.interpolate(x, scale_factor=float(self.ratio), mode="nearest")
        out: torch.Tensor = self.elu(self.conv(up))
        return out


class Reduction1x1(nn.Module):
    """The 1x1 reduction stack before each LPG layer (and the final 1x1 depth estimate).

    Channels halve from ``num_out_filters`` while they stay at least 8, each stage a bias-free
    1x1 conv with ELU named ``reduc.inter_<in>_<out>``; the last stage is ``reduc.plane_params``
    (3 outputs: polar angle, azimuth, distance) or, with ``is_final``, ``reduc.final`` (1 output
    through a sigmoid). Plane outputs become ``(n1, n2, n3, d)``: a unit normal with polar
    angle ``theta = pi/3 * sigmoid``, azimuth ``phi = 2 pi * sigmoid``, and
    ``d = max_depth * sigmoid``.
    """

    def __init__(
        self, num_in_filters: int, num_out_filters: int, max_depth: float, is_final: bool = False
    ) -> None:
        super().__init__()
        self.max_depth = max_depth
        self.is_final = is_final
        self.sigmoid = nn.Sigmoid()
        self.reduc = nn.Sequential()
        while num_out_filters >= 4:
            if num_out_filters < 8:
                if is_final:
                    self.reduc.add_module(
                        "final", nn.Sequential(_conv(num_in_filters, 1, 1), nn.Sigmoid())
                    )
                else:
                    self.reduc.add_module("plane_params", _conv(num_in_filters, 3, 1))
                break
            self.reduc.add_module(
                f"inter_{num_in_filters}_{num_out_filters}",
                nn.Sequential(_conv(num_in_filters, num_out_filters, 1), nn.ELU()),
            )
            num_in_filters = num_out_filters
            num_out_filters //= 2

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B,C,H,W) -> (B,4,H,W) plane ``(n1, n2, n3, d)``, or (B,1,H,W) in (0,1) if final."""
        net: torch.Tensor = self.reduc(x)
        if self.is_final:
            return net
        theta = self.sigmoid(net[:, 0]) * (math.pi / 3.0)
        phi = self.sigmoid(net[:, 1]) * (math.pi * 2.0)
        dist = self.sigmoid(net[:, 2]) * self.max_depth
        n1 = torch.sin(theta) * torch.cos(phi)
        n2 = torch.sin(theta) * torch.sin(phi)
        n3 = torch.cos(theta)
        return torch.stack([n1, n2, n3, dist], dim=1)


def local_planar_guidance(plane_eq: torch.Tensor, upratio: int) -> torch.Tensor:
    """Depth of each pixel of a ``upratio`` x ``upratio`` block from its block's local plane.

    ``plane_eq`` (B,4,H,W) holds ``(n1, n2, n3, d)`` per block. Within a block the pixel at
    column ``i`` and row ``j`` (0-based) has normalised offsets
    ``u = (i - (k-1)/2) / k`` and ``v = (j - (k-1)/2) / k`` with ``k = upratio``, and its depth
    is ``d / (n1 u + n2 v + n3)``. Returns (B, k*H, k*W).
    """
    k = int(upratio)
    expanded = plane_eq.repeat_interleave(k, dim=2).repeat_interleave(k, dim=3)
    n1, n2, n3, dist = expanded[:, 0], expanded[:, 1], expanded[:, 2], expanded[:, 3]
    height, width = expanded.shape[2], expanded.shape[3]
    cols = torch.arange(width, dtype=plane_eq.dtype, device=plane_eq.device)
    rows = torch.arange(height, dtype=plane_eq.dtype, device=plane_eq.device)
    u = (cols % k - (k - 1) * 0.5) / k
    v = (rows % k - (k - 1) * 0.5) / k
    return dist / (n1 * u.view(1, 1, width) + n2 * v.view(1, height, 1) + n3)


class LocalPlanarGuidance(nn.Module):
    """Module face of :func:`local_planar_guidance` (no parameters, no state-dict keys).

    The official layer also takes the focal length but does not use it; this one does not take
    it.
    """

    def __init__(self, upratio: int) -> None:
        super().__init__()
        self.upratio = int(upratio)

    def forward(self, plane_eq: torch.Tensor) -> torch.Tensor:
        """(B,4,H,W) plane ``(n1, n2, n3, d)`` -> (B, k*H, k*W) depth."""
        return local_planar_guidance(plane_eq, self.upratio)


class DecoderOutputs(NamedTuple):
    """What the BTS decoder returns, in the official order.

    The three LPG depths are divided by ``max_depth`` (so in units of ``max_depth``), all at
    full input resolution (B,1,H,W); ``reduc1x1`` is the final 1x1 estimate in (0,1); ``depth``
    is the metric depth (B,1,H,W) in metres.
    """

    depth_8x8_scaled: torch.Tensor
    depth_4x4_scaled: torch.Tensor
    depth_2x2_scaled: torch.Tensor
    reduc1x1: torch.Tensor
    depth: torch.Tensor


class BtsDecoder(nn.Module):
    """The official ``bts`` decoder (``num_features`` = ``bts_size`` = 512 for the checkpoint).

    ``focal_scaling`` applies the KITTI model's ``depth * focal / 715.0873`` (the official code
    does so when ``dataset == 'kitti'``; the NYU model does not).
    """

    def __init__(
        self,
        feat_out_channels: tuple[int, ...],
        num_features: int = 512,
        max_depth: float = 80.0,
        focal_scaling: bool = True,
    ) -> None:
        super().__init__()
        c = feat_out_channels
        nf = num_features
        self.max_depth = float(max_depth)
        self.focal_scaling = focal_scaling

        self.upconv5 = UpConv(c[4], nf)
        self.bn5 = _bn(nf)
        self.conv5 = nn.Sequential(_conv(nf + c[3], nf, 3), nn.ELU())
        self.upconv4 = UpConv(nf, nf // 2)
        self.bn4 = _bn(nf // 2)
        self.conv4 = nn.Sequential(_conv(nf // 2 + c[2], nf // 2, 3), nn.ELU())
        self.bn4_2 = _bn(nf // 2)

        self.daspp_3 = AtrousConv(nf // 2, nf // 4, 3, apply_bn_first=False)
        self.daspp_6 = AtrousConv(nf // 2 + nf // 4 + c[2], nf // 4, 6)
        self.daspp_12 = AtrousConv(nf + c[2], nf // 4, 12)
        self.daspp_18 = AtrousConv(nf + nf // 4 + c[2], nf // 4, 18)
        self.daspp_24 = AtrousConv(nf + nf // 2 + c[2], nf // 4, 24)
        self.daspp_conv = nn.Sequential(_conv(nf + nf // 2 + nf // 4, nf // 4, 3), nn.ELU())
        self.reduc8x8 = Reduction1x1(nf // 4, nf // 4, self.max_depth)
        self.lpg8x8 = LocalPlanarGuidance(8)

        self.upconv3 = UpConv(nf // 4, nf // 4)
        self.bn3 = _bn(nf // 4)
        self.conv3 = nn.Sequential(_conv(nf // 4 + c[1] + 1, nf // 4, 3), nn.ELU())
        self.reduc4x4 = Reduction1x1(nf // 4, nf // 8, self.max_depth)
        self.lpg4x4 = LocalPlanarGuidance(4)

        self.upconv2 = UpConv(nf // 4, nf // 8)
        self.bn2 = _bn(nf // 8)
        self.conv2 = nn.Sequential(_conv(nf // 8 + c[0] + 1, nf // 8, 3), nn.ELU())
        self.reduc2x2 = Reduction1x1(nf // 8, nf // 16, self.max_depth)
        self.lpg2x2 = LocalPlanarGuidance(2)

        self.upconv1 = UpConv(nf // 8, nf // 16)
        self.reduc1x1 = Reduction1x1(nf // 16, nf // 32, self.max_depth, is_final=True)
        self.conv1 = nn.Sequential(_conv(nf // 16 + 4, nf // 16, 3), nn.ELU())
        self.get_depth = nn.Sequential(_conv(nf // 16, 1, 3), nn.Sigmoid())

    def _plane_depth(
        self, reduc: Reduction1x1, lpg: LocalPlanarGuidance, x: torch.Tensor
    ) -> torch.Tensor:
        """Plane parameters from ``x``, normal re-normalised, LPG depth / max_depth (B,1,H,W)."""
        plane = reduc(x)
        normal = F.normalize(plane[:, :3], p=2.0, dim=1)
        plane_eq = torch.cat([normal, plane[:, 3:4]], dim=1)
        return lpg(plane_eq).unsqueeze(1) / self.max_depth

    def forward(self, features: list[torch.Tensor], focal: torch.Tensor) -> DecoderOutputs:
        """``features`` from :class:`DenseNet161Encoder` and ``focal`` (B,) in pixels."""
        skip0, skip1, skip2, skip3, dense = features
        upconv5 = self.bn5(self.upconv5(F.relu(dense)))  # H/16
        iconv5 = self.conv5(torch.cat([upconv5, skip3], dim=1))

        upconv4 = self.bn4(self.upconv4(iconv5))  # H/8
        concat4 = torch.cat([upconv4, skip2], dim=1)
        iconv4 = self.bn4_2(self.conv4(concat4))

        daspp_3 = self.daspp_3(iconv4)
        concat4_2 = torch.cat([concat4, daspp_3], dim=1)
        daspp_6 = self.daspp_6(concat4_2)
        concat4_3 = torch.cat([concat4_2, daspp_6], dim=1)
        daspp_12 = self.daspp_12(concat4_3)
        concat4_4 = torch.cat([concat4_3, daspp_12], dim=1)
        daspp_18 = self.daspp_18(concat4_4)
        concat4_5 = torch.cat([concat4_4, daspp_18], dim=1)
        daspp_24 = self.daspp_24(concat4_5)
        daspp_feat = self.daspp_conv(
            torch.cat([iconv4, daspp_3, daspp_6, daspp_12, daspp_18, daspp_24], dim=1)
        )

        depth_8x8 = self._plane_depth(self.reduc8x8, self.lpg8x8, daspp_feat)
        depth_8x8_ds = F.interpolate(depth_8x8, scale_factor=0.25, mode="nearest")
        upconv3 = self.bn3(self.upconv3(daspp_feat))  # H/4
        iconv3 = self.conv3(torch.cat([upconv3, skip1, depth_8x8_ds], dim=1))

        depth_4x4 = self._plane_depth(self.reduc4x4, self.lpg4x4, iconv3)
        depth_4x4_ds = F.interpolate(depth_4x4, scale_factor=0.5, mode="nearest")
        upconv2 = self.bn2(self.upconv2(iconv3))  # H/2
        iconv2 = self.conv2(torch.cat([upconv2, skip0, depth_4x4_ds], dim=1))

        depth_2x2 = self._plane_depth(self.reduc2x2, self.lpg2x2, iconv2)
        upconv1 = self.upconv1(iconv2)  # H
        reduc1x1 = self.reduc1x1(upconv1)
        iconv1 = self.conv1(torch.cat([upconv1, reduc1x1, depth_2x2, depth_4x4, depth_8x8], dim=1))
        depth = self.max_depth * self.get_depth(iconv1)
        if self.focal_scaling:
            depth = depth * focal.view(-1, 1, 1, 1).to(depth.dtype) / KITTI_REFERENCE_FOCAL
        return DecoderOutputs(depth_8x8, depth_4x4, depth_2x2, reduc1x1, depth)
