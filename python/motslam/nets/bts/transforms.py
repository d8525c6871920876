"""Pure pre- and post-processing around the BTS network: ImageNet normalisation, padding to
a multiple of 32, and turning the padded network depth back into a clean metric depth map."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

#: ImageNet statistics the official data loader normalises with (RGB, on values in [0, 1]).
IMAGENET_MEAN: tuple[float, float, float] = (0.485, 0.456, 0.406)
IMAGENET_STD: tuple[float, float, float] = (0.229, 0.224, 0.225)

#: The encoder's output stride: network inputs must be multiples of it in both directions.
STRIDE = 32

#: Smallest depth returned (the official evaluation clamps predictions to 1e-3 m as well).
MIN_DEPTH = 1e-3


def normalize_image(image: np.ndarray) -> torch.Tensor:
    """uint8 (H,W,3) RGB -> float32 (1,3,H,W): ``(image / 255 - mean) / std`` per channel."""
    if not (isinstance(image, np.ndarray) and image.ndim == 3 and image.shape[2] == 3):
        shape = getattr(image, "shape", None)
        raise ValueError(f"image: expected a uint8 (H,W,3) RGB array, got shape {shape}")
    if image.dtype != np.uint8:
        raise ValueError(f"image: expected a uint8 (H,W,3) RGB array, got dtype {image.dtype}")
    x = torch.from_numpy(np.ascontiguousarray(image)).permute(2, 0, 1).float().div_(255.0)
    mean = torch.tensor(IMAGENET_MEAN).view(3, 1, 1)
    std = torch.tensor(IMAGENET_STD).view(3, 1, 1)
    return ((x - mean) / std).unsqueeze(0)


@dataclass(frozen=True)
class Padding:
    """Rows and columns added on each side of an image (all >= 0)."""

    top: int
    bottom: int
    left: int
    right: int


def padding_to_multiple(height: int, width: int, multiple: int = STRIDE) -> Padding:
    """The padding that brings (height, width) up to multiples of ``multiple``.

    All extra rows go on top and the extra columns are split evenly (the left side gets the
    smaller half), mirroring the official KITTI benchmark crop, which keeps the bottom rows and
    centres the columns (``top = H - 352``, ``left = (W - 1216) // 2``).
    """
    if height < 1 or width < 1 or multiple < 1:
        raise ValueError(
            f"height, width, multiple: expected positive integers, got "
            f"{height}, {width}, {multiple}"
        )
    extra_rows = -height % multiple
    extra_cols = -width % multiple
    left = extra_cols // 2
    return Padding(top=extra_rows, bottom=0, left=left, right=extra_cols - left)


def pad_image(x: torch.Tensor, padding: Padding) -> torch.Tensor:
    """Pad a (B,C,H,W) tensor by edge replication."""
    if padding == Padding(0, 0, 0, 0):
        return x
    return F.pad(x, (padding.left, padding.right, padding.top, padding.bottom), mode="replicate")


def resize(x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """Bilinear (half-pixel centres) resize of (B,C,H,W) to ``size`` = (height, width),
    anti-aliased when shrinking."""
    if tuple(x.shape[-2:]) == tuple(size):
        return x
    shrinking = size[0] < x.shape[-2] or size[1] < x.shape[-1]
    return F.interpolate(x, size=size, mode="bilinear", align_corners=False, antialias=shrinking)


def postprocess_depth(
    depth: torch.Tensor,
    padding: Padding,
    size: tuple[int, int],
    max_depth: float,
    min_depth: float = MIN_DEPTH,
) -> np.ndarray:
    """Network depth -> float32 (H,W) metres in ``[min_depth, max_depth]``.

    ``depth`` is the padded prediction, (Hp,Wp), (1,Hp,Wp) or (1,1,Hp,Wp). The padding is cut
    off, the rest resized bilinearly (half-pixel centres) to ``size`` = (height, width) when it
    differs, NaN set to ``min_depth``, +inf to ``max_depth``, and everything clamped to
    ``[min_depth, max_depth]`` as the official evaluation does.
    """
    if not 0.0 < min_depth <= max_depth:
        raise ValueError(
            f"min_depth, max_depth: expected 0 < min <= max, got {min_depth}, {max_depth}"
        )
    d = depth.detach().float()
    while d.dim() < 4:
        d = d.unsqueeze(0)
    if d.dim() != 4 or d.shape[0] != 1 or d.shape[1] != 1:
        raise ValueError(f"depth: expected (H,W), (1,H,W) or (1,1,H,W), got {tuple(depth.shape)}")
    h, w = d.shape[-2:]
    d = d[..., padding.top : h - padding.bottom, padding.left : w - padding.right]
    if d.shape[-2] < 1 or d.shape[-1] < 1:
        raise ValueError(f"padding: {padding} leaves nothing of a {h}x{w} depth map")
    d = resize(d, size)
    d = torch.nan_to_num(d, nan=min_depth, posinf=max_depth, neginf=min_depth)
    d = d.clamp(min=min_depth, max=max_depth)
    return np.ascontiguousarray(d[0, 0].cpu().numpy(), dtype=np.float32)
