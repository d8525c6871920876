"""DD3D (Park et al., ICCV 2021) with the DLA-34 backbone: the network and its detector face.

:class:`DD3D` is the official ``DD3D`` meta-architecture (TRI-ML/dd3d,
``tridet/modeling/dd3d/core.py``) for the KITTI DLA-34 configuration: its state dict has the
official keys (``backbone.*``, ``fcos2d_head.*``, ``fcos3d_head.*``, ``pixel_mean``,
``pixel_std``), so the official checkpoint loads with ``strict=True``. :meth:`DD3D.detect` runs
the official inference (BGR input normalised with the ImageNet mean/std, zero padding to a
multiple of 128, FCOS candidates, 3D decoding, per-class NMS) on one RGB image.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
import torch
import torch.nn.functional as F
from torch import nn

from motslam.nets.checkpoint import load_checkpoint
from motslam.nets.dd3d import config
from motslam.nets.dd3d.decode import RawDetections, canonical_sizes_tensor, decode_detections
from motslam.nets.dd3d.detections import Detections3D
from motslam.nets.dd3d.dla import DLA
from motslam.nets.dd3d.fpn import FPN
from motslam.nets.dd3d.heads import FCOS2DHead, FCOS2DOutputs, FCOS3DHead, FCOS3DOutputs
from motslam.nets.dd3d.layers import FrozenBatchNorm2d

#: motslam class id of each DD3D class index (Car, Pedestrian, Cyclist, Van, Truck).
DD3D_TO_MOTSLAM_LABEL: tuple[int, ...] = (1, 2, 3, 4, 5)

#: Default minimum 3D score of a reported detection.
DEFAULT_SCORE_THRESHOLD = 0.3


class DD3D(nn.Module):
    """DD3D DLA-34 monocular 3D detector (KITTI classes), CPU by default, eval mode.

    Args:
        weights: checkpoint file of the official KITTI DLA-34 model (a detectron2 ``.pth``
            with the state dict under ``"model"``, or a bare state dict); loaded strictly.
        random_init: start from random weights (tests and benchmarks only); without it a
            missing ``weights`` is an error, never a silent random start. The random start is
            the official initialisation, after which the statistics of every norm are set
            from one pass over a fixed noise image, so that random outputs are spread rather
            than saturated (the identity norms of a fresh model let activations grow to
            hundreds).
        device: torch device of the network.
        score_threshold: minimum 3D score (2D score times 3D confidence) reported.
        input_scale: the image is resized by this factor before the network (K follows);
            1.0 is the native resolution. The official KITTI test resolution has a 384-pixel
            short side (``input_scale = 384 / 375`` for KITTI frames); smaller is faster.
        nms_threshold: IoU of the per-class 2D NMS (official KITTI value 0.75).
        pre_nms_threshold: minimum ``sigmoid(cls) * sigmoid(ctr)`` of a candidate (0.05).
        pre_nms_topk: most candidates per FPN level (1000).
        post_nms_topk: most detections per image after NMS (100).
        channels_last: run the convolutions in channels-last memory format.
    """

    pixel_mean: torch.Tensor
    pixel_std: torch.Tensor
    canonical_sizes: torch.Tensor

    def __init__(
        self,
        weights: str | Path | None = None,
        *,
        random_init: bool = False,
        device: str | torch.device = "cpu",
        score_threshold: float = DEFAULT_SCORE_THRESHOLD,
        input_scale: float = 1.0,
        nms_threshold: float = config.NMS_THRESH,
        pre_nms_threshold: float = config.PRE_NMS_THRESH,
        pre_nms_topk: int = config.PRE_NMS_TOPK,
        post_nms_topk: int = config.POST_NMS_TOPK,
        channels_last: bool = False,
    ) -> None:
        super().__init__()
        if weights is None and not random_init:
            raise ValueError(
                "DD3D: a checkpoint is needed: pass weights=<path to the official DD3D KITTI "
                "DLA-34 .pth>, or random_init=True for tests and benchmarks"
            )
        if not input_scale > 0:
            raise ValueError(f"input_scale: expected a positive factor, got {input_scale}")
        if not 0.0 <= score_threshold <= 1.0:
            raise ValueError(f"score_threshold: expected a value in [0, 1], got {score_threshold}")
        self.score_threshold = float(score_threshold)
        self.input_scale = float(input_scale)
        self.nms_threshold = float(nms_threshold)
        self.pre_nms_threshold = float(pre_nms_threshold)
        self.pre_nms_topk = int(pre_nms_topk)
        self.post_nms_topk = int(post_nms_topk)
        self.channels_last = bool(channels_last)
        num_classes = len(config.DD3D_CLASSES)

        self.backbone = FPN(DLA(norm=config.BACKBONE_NORM), norm=config.FPN_NORM)
        strides = self.backbone.strides
        self.fcos2d_head = FCOS2DHead(num_classes, strides)
        self.fcos3d_head = FCOS3DHead(num_classes, strides)
        self.register_buffer("pixel_mean", torch.tensor(config.PIXEL_MEAN_BGR).view(-1, 1, 1))
        self.register_buffer("pixel_std", torch.tensor(config.PIXEL_STD_BGR).view(-1, 1, 1))
        # Not part of the official state dict: a constant of the configuration.
        self.register_buffer("canonical_sizes", canonical_sizes_tensor(), persistent=False)

        if weights is not None:
            load_checkpoint(self, weights)
        self.eval()
        if weights is None:
            self._calibrate_random_norms()
        self.to(device)
        if self.channels_last:
            self.to(memory_format=torch.channels_last)

    @torch.no_grad()
    def _calibrate_random_norms(self) -> None:
        """Set each norm's running mean/variance to its input statistics on a noise image."""

        def set_statistics(module: nn.Module, inputs: tuple[torch.Tensor, ...]) -> None:
            x = inputs[0]
            mean, var = module.running_mean, module.running_var
            assert isinstance(mean, torch.Tensor) and isinstance(var, torch.Tensor)
            mean.copy_(x.mean(dim=(0, 2, 3)))
            var.copy_(x.var(dim=(0, 2, 3), unbiased=False))

        norms = [m for m in self.modules() if isinstance(m, FrozenBatchNorm2d | nn.BatchNorm2d)]
        hooks = [m.register_forward_pre_hook(set_statistics) for m in norms]
        try:
            noise = torch.randn(1, 3, 128, 384, generator=torch.Generator().manual_seed(0))
            self(noise)
        finally:
            for hook in hooks:
                hook.remove()

    @property
    def device(self) -> torch.device:
        """The device of the network."""
        return self.pixel_mean.device

    @property
    def strides(self) -> tuple[int, ...]:
        """Strides of the FPN levels P3..P7."""
        return self.backbone.strides

    @property
    def size_divisibility(self) -> int:
        """Input sides are zero-padded to a multiple of this (128, as the official backbone)."""
        return self.backbone.size_divisibility

    def forward(self, images: torch.Tensor) -> tuple[FCOS2DOutputs, FCOS3DOutputs]:
        """Head outputs of normalised BGR images (B, 3, H, W), H and W multiples of 32."""
        features = self.backbone(images)
        return self.fcos2d_head(features), self.fcos3d_head(features)

    def preprocess(
        self, image: npt.NDArray[np.uint8], K: npt.ArrayLike
    ) -> tuple[torch.Tensor, torch.Tensor, tuple[int, int]]:
        """The network input of an RGB image: ``(tensor (1, 3, Hp, Wp), K of the resized
        image (3, 3) float64, (resized height, resized width))``."""
        image = np.asarray(image)
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            raise ValueError(
                f"image: expected a uint8 (H, W, 3) RGB array, got {image.dtype} {image.shape}"
            )
        K_arr = np.asarray(K, dtype=np.float64)
        if K_arr.shape != (3, 3) or not np.all(np.isfinite(K_arr)):
            raise ValueError(f"K: expected a finite (3, 3) intrinsics matrix, got {K_arr.shape}")
        height, width = image.shape[:2]
        bgr = np.ascontiguousarray(image[:, :, ::-1])
        x = torch.from_numpy(bgr).to(self.device).permute(2, 0, 1).float()[None]
        new_h, new_w = height, width
        if self.input_scale != 1.0:
            new_h = max(1, round(height * self.input_scale))
            new_w = max(1, round(width * self.input_scale))
            x = F.interpolate(
                x,
                size=(new_h, new_w),
                mode="bilinear",
                align_corners=False,
                antialias=self.input_scale < 1.0,
            )
        x = (x - self.pixel_mean) / self.pixel_std
        div = self.size_divisibility
        pad_h, pad_w = (-new_h) % div, (-new_w) % div
        if pad_h or pad_w:
            x = F.pad(x, (0, pad_w, 0, pad_h), value=0.0)
        if self.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        S = np.diag([new_w / width, new_h / height, 1.0])
        K_net = torch.from_numpy(S @ K_arr)
        return x, K_net, (new_h, new_w)

    def detect(self, image: npt.NDArray[np.uint8], K: npt.ArrayLike) -> Detections3D:
        """3D detections of one RGB uint8 image (H, W, 3) with intrinsics ``K`` (3, 3)."""
        with torch.inference_mode():
            x, K_net, (new_h, new_w) = self.preprocess(image, K)
            out2d, out3d = self(x)
            raw = decode_detections(
                out2d,
                out3d,
                self.strides,
                K_net.to(self.device),
                self.canonical_sizes,
                pre_nms_thresh=self.pre_nms_threshold,
                pre_nms_topk=self.pre_nms_topk,
                nms_thresh=self.nms_threshold,
                post_nms_topk=self.post_nms_topk,
            )
            return self._finish(raw, image.shape[0], image.shape[1], new_h, new_w)

    def _finish(
        self, raw: RawDetections, height: int, width: int, new_h: int, new_w: int
    ) -> Detections3D:
        """Back to the image's pixels (clip, drop empty boxes), then the score threshold."""
        scale = torch.tensor(
            [width / new_w, height / new_h, width / new_w, height / new_h],
            dtype=raw.boxes2d.dtype,
            device=raw.boxes2d.device,
        )
        boxes2d = raw.boxes2d * scale
        boxes2d[:, 0::2] = boxes2d[:, 0::2].clamp(0, width)
        boxes2d[:, 1::2] = boxes2d[:, 1::2].clamp(0, height)
        keep = (boxes2d[:, 2] > boxes2d[:, 0]) & (boxes2d[:, 3] > boxes2d[:, 1])
        keep &= raw.scores3d >= self.score_threshold
        labels = torch.tensor(DD3D_TO_MOTSLAM_LABEL, dtype=torch.int64, device=raw.labels.device)
        return Detections3D(
            boxes3d=raw.boxes3d[keep].double().cpu().numpy(),
            boxes2d=boxes2d[keep].double().cpu().numpy(),
            scores=raw.scores3d[keep].double().cpu().numpy(),
            labels=labels[raw.labels[keep]].cpu().numpy(),
        )
