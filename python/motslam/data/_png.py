"""PNG reading and writing through Pillow, with errors that name the file."""

from __future__ import annotations

import os
import struct
import zlib
from pathlib import Path

import numpy as np
import numpy.typing as npt
from PIL import Image

from motslam.data._text import PathLike

#: What Pillow raises for a file that is not a readable image (not found, unknown format,
#: truncated data, a broken chunk, a size over its decompression-bomb limit, ...).
_DECODE_ERRORS = (
    OSError,
    SyntaxError,
    ValueError,
    EOFError,
    struct.error,
    zlib.error,
    Image.DecompressionBombError,
)


def load_image(path: PathLike, what: str = "image", header_only: bool = False) -> Image.Image:
    """Open an image file and decode all of it (or only its header) into memory.

    A missing file raises ``FileNotFoundError`` (and other ``OSError`` of the file system as
    they are); a file that is not a readable image raises ``ValueError`` naming the file.
    """
    try:
        with Image.open(path) as image:
            if header_only:
                image.size  # noqa: B018  (read by open)
                return image
            image.load()
            return image.copy()
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError):
        raise
    except _DECODE_ERRORS as error:
        raise ValueError(
            f"{os.fspath(path)}: not a readable {what} file ({type(error).__name__}: {error})"
        ) from None


def read_png16(path: PathLike, what: str) -> npt.NDArray[np.uint16]:
    """Read a single-channel 16-bit PNG as uint16 (values above 32767 included)."""
    image = load_image(path, f"{what} PNG")
    with image:
        mode = image.mode
        if mode not in ("I;16", "I;16B", "I;16L", "I"):
            raise ValueError(
                f"{os.fspath(path)}: expected a 16-bit single-channel PNG ({what}), "
                f"got mode {mode!r}"
            )
        array = np.array(image)
    if array.dtype != np.uint16:
        if array.min(initial=0) < 0 or array.max(initial=0) > 65535:
            raise ValueError(f"{os.fspath(path)}: values outside 0..65535 in a {what} PNG")
        array = array.astype(np.uint16)
    return array


def write_png16(path: PathLike, array: npt.NDArray[np.uint16]) -> None:
    """Write a 2D uint16 array as a 16-bit grayscale PNG."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    image = Image.fromarray(np.ascontiguousarray(array, dtype=np.uint16))
    if image.mode != "I;16":  # older Pillow versions pick another mode for uint16
        image = Image.frombytes("I;16", (array.shape[1], array.shape[0]), array.tobytes())
    image.save(target, format="PNG")
