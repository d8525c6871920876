"""RGB / grayscale images as PNG (``image_02/NNNNNN.png``)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import numpy.typing as npt
from PIL import Image

from motslam.data._png import load_image
from motslam.data._text import PathLike


def read_image(path: PathLike) -> npt.NDArray[np.uint8]:
    """Read an 8-bit image: (H, W, 3) uint8 RGB, or (H, W) uint8 for grayscale files.

    Palette and alpha images are converted to RGB (alpha dropped); grayscale with alpha to
    grayscale. 16-bit files raise ``ValueError`` naming the file (use the depth or instance
    readers for those).
    """
    with load_image(path) as image:
        mode = image.mode
        converted: Image.Image
        if mode in ("L", "RGB"):
            converted = image
        elif mode in ("1", "LA"):
            converted = image.convert("L")
        elif mode in ("P", "PA", "RGBA", "RGBX", "CMYK", "YCbCr"):
            converted = image.convert("RGB")
        else:
            raise ValueError(f"{os.fspath(path)}: expected an 8-bit image, got mode {mode!r}")
        array = np.array(converted, dtype=np.uint8)
    return array


def image_size(path: PathLike) -> tuple[int, int]:
    """``(width, height)`` of an image file, read from its header."""
    with load_image(path, header_only=True) as image:
        return int(image.size[0]), int(image.size[1])


def write_image(path: PathLike, image: npt.ArrayLike) -> None:
    """Write (H, W, 3) or (H, W) uint8 as PNG (whatever the file suffix)."""
    array = np.asarray(image)
    if array.dtype != np.uint8:
        raise ValueError(f"image: expected dtype uint8, got {array.dtype}")
    if not (array.ndim == 2 or (array.ndim == 3 and array.shape[2] == 3)):
        raise ValueError(f"image: expected shape (H, W, 3) or (H, W), got {array.shape}")
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.ascontiguousarray(array)).save(target, format="PNG")
