"""BTS (Lee et al., "From Big to Small: Multi-Scale Local Planar Guidance for Monocular Depth
Estimation"): the network (:class:`BtsModel`) and its inference face (:class:`BTS`)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import torch
from torch import nn

from motslam.nets.bts.decoder import BtsDecoder, DecoderOutputs
from motslam.nets.bts.encoder import DenseNet161Encoder
from motslam.nets.bts.transforms import (
    MIN_DEPTH,
    normalize_image,
    pad_image,
    padding_to_multiple,
    postprocess_depth,
    resize,
)
from motslam.nets.checkpoint import load_checkpoint

#: The official model's decoder width (``--bts_size``, 512 for every released checkpoint).
BTS_SIZE = 512


class BtsModel(nn.Module):
    """The official ``BtsModel`` with the DenseNet-161 encoder (``densenet161_bts``).

    State-dict keys are the official ones less DataParallel's ``module.``:
    ``encoder.base_model.*`` (torchvision DenseNet-161 features) and ``decoder.*``.
    """

    def __init__(self, max_depth: float = 80.0, focal_scaling: bool = True) -> None:
        super().__init__()
        self.encoder = DenseNet161Encoder()
        self.decoder = BtsDecoder(
            self.encoder.feat_out_channels,
            BTS_SIZE,
            max_depth=max_depth,
            focal_scaling=focal_scaling,
        )

    def forward(self, image: torch.Tensor, focal: torch.Tensor) -> DecoderOutputs:
        """``image`` (B,3,H,W) ImageNet-normalised, H and W multiples of 32; ``focal`` (B,)."""
        decoded: DecoderOutputs = self.decoder(self.encoder(image), focal)
        return decoded


def _xavier_decoder(module: nn.Module) -> None:
    """The official training start for the decoder: Xavier-uniform convolutions."""
    if isinstance(module, nn.Conv2d):
        nn.init.xavier_uniform_(module.weight)
        if module.bias is not None:
            nn.init.zeros_(module.bias)


class BTS:
    """Metric monocular depth with BTS DenseNet-161 (the official KITTI Eigen model by default).

    ``weights`` is the official checkpoint file (``bts_eigen_v2_pytorch_densenet161/model``, a
    ``{"model": state_dict, ...}`` saved from ``DataParallel``; a bare state dict works too).
    Without it a ``ValueError`` is raised unless ``random_init=True`` (tests, benchmarks), which
    draws reproducible random weights from ``seed``.

    ``max_depth`` must be the value the checkpoint was trained with (80 m for KITTI, 10 m for
    NYU); ``focal_scaling`` is the KITTI model's ``depth * focal / 715.0873`` (False for NYU).
    ``input_scale`` resizes the image before the network (speed for accuracy); the depth is
    resized back to the input size and the focal scaled by the same factor. ``channels_last``
    (default) runs the convolutions in NHWC memory layout, for the same result up to float
    rounding (its speed: docs/experiments.md, CPU time of the networks).
    """

    def __init__(
        self,
        weights: str | Path | None = None,
        *,
        random_init: bool = False,
        device: str | torch.device = "cpu",
        max_depth: float = 80.0,
        input_scale: float = 1.0,
        focal_scaling: bool = True,
        channels_last: bool = True,
        seed: int = 0,
    ) -> None:
        if weights is None and not random_init:
            raise ValueError(
                "weights: BTS needs a checkpoint file (the official "
                "bts_eigen_v2_pytorch_densenet161 'model' file); pass random_init=True only "
                "for tests and benchmarks"
            )
        if weights is not None and random_init:
            raise ValueError(
                "weights, random_init: give a checkpoint or random_init=True, not both"
            )
        if not (math.isfinite(max_depth) and max_depth > MIN_DEPTH):
            raise ValueError(
                f"max_depth: expected a finite depth in metres > {MIN_DEPTH}, got {max_depth}"
            )
        if not (math.isfinite(input_scale) and 0.0 < input_scale <= 4.0):
            raise ValueError(f"input_scale: expected a factor in (0, 4], got {input_scale}")
        self.device = torch.device(device)
        self.max_depth = float(max_depth)
        self.input_scale = float(input_scale)
        self.channels_last = channels_last
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.model = BtsModel(max_depth=self.max_depth, focal_scaling=focal_scaling)
            if random_init:
                self.model.decoder.apply(_xavier_decoder)
        if weights is not None:
            load_checkpoint(self.model, weights)
        self.model.eval().requires_grad_(False).to(self.device)
        if channels_last:
            self.model.to(memory_format=torch.channels_last)

    def to(self, device: str | torch.device) -> BTS:
        """Move the network to ``device`` (inputs follow it; :meth:`predict` returns on the CPU),
        as a torch module's ``.to`` does, so that front-ends move BTS with the other networks."""
        self.device = torch.device(device)
        self.model.to(self.device)
        return self

    def parameters(self) -> Iterator[torch.nn.Parameter]:
        """The network's parameters (torch's module interface)."""
        return self.model.parameters()

    def forward(self, image: torch.Tensor, focal: float) -> torch.Tensor:
        """Network depth (1,1,H,W) metres for a normalised (1,3,H,W) tensor, H, W multiples
        of 32 (no padding, resizing or clamping)."""
        x = image.to(self.device)
        if self.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        focal_t = torch.tensor([focal], dtype=torch.float32, device=self.device)
        with torch.inference_mode():
            return self.model(x, focal_t).depth

    def predict(self, image: np.ndarray, focal: float) -> np.ndarray:
        """uint8 (H,W,3) RGB image and its focal length in pixels (fx) -> float32 (H,W)
        depth in metres, ``1e-3 <= d <= max_depth``.

        The (optionally rescaled) image is padded to a multiple of 32 by edge replication (rows
        on top, columns split left/right), the network runs once, and the padding is cut off
        again; see :func:`motslam.nets.bts.transforms.postprocess_depth`.
        """
        try:
            net_focal = float(focal)
        except (TypeError, ValueError):
            net_focal = math.nan
        if not (math.isfinite(net_focal) and net_focal > 0):
            raise ValueError(f"focal: expected a positive focal length in pixels, got {focal!r}")
        x = normalize_image(image)
        height, width = image.shape[:2]
        if self.input_scale != 1.0:
            scaled = (
                max(1, round(height * self.input_scale)),
                max(1, round(width * self.input_scale)),
            )
            x = resize(x, scaled)
            net_focal *= scaled[1] / width
        padding = padding_to_multiple(x.shape[-2], x.shape[-1])
        depth = self.forward(pad_image(x, padding), net_focal)
        return postprocess_depth(depth, padding, (height, width), self.max_depth)
