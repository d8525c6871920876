"""A plain folder of images with given intrinsics (any camera, no calibration file)."""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence as SequenceOf
from pathlib import Path

import numpy as np
import numpy.typing as npt

from motslam._core import PinholeCamera
from motslam.data import read_times
from motslam.loaders.base import (
    DEFAULT_FRAME_PERIOD,
    ImageFileLoader,
    image_files,
    read_frame_poses,
)


def parse_intrinsics(text: str) -> tuple[float, float, float, float]:
    """``"fx,fy,cx,cy"`` (commas or spaces) as four floats; ``ValueError`` naming the form."""
    parts = text.replace(",", " ").split()
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 4 or not all(np.isfinite(values)) or values[0] <= 0 or values[1] <= 0:
        raise ValueError(
            f"intrinsics: expected 'fx,fy,cx,cy' (four numbers, fx and fy > 0), got {text!r}"
        )
    return (values[0], values[1], values[2], values[3])


class ImageFolderLoader(ImageFileLoader):
    """The images of one folder in name order, seen by a pinhole camera of given intrinsics.

    Args:
        folder: the images (PNG, JPEG, ...; all of one size, already undistorted).
        intrinsics: ``(fx, fy, cx, cy)`` in pixels, or the text ``"fx,fy,cx,cy"``.
        fps: frame rate for the timestamps when ``times`` is not given.
        times: a file with one timestamp (s) per image, optional.
        poses: a KITTI-format file of ground-truth ``T_wc`` per image, optional.
    """

    def __init__(
        self,
        folder: str | os.PathLike[str],
        intrinsics: SequenceOf[float] | str,
        fps: float = 1.0 / DEFAULT_FRAME_PERIOD,
        times: str | os.PathLike[str] | None = None,
        poses: str | os.PathLike[str] | None = None,
    ) -> None:
        self.root = Path(folder)
        self.name = self.root.name
        self._files = image_files(self.root)
        if isinstance(intrinsics, str):
            self.intrinsics = parse_intrinsics(intrinsics)
        else:
            values = [float(v) for v in intrinsics]
            if len(values) != 4:
                raise ValueError(f"intrinsics: expected (fx, fy, cx, cy), got {intrinsics!r}")
            self.intrinsics = (values[0], values[1], values[2], values[3])
        if not fps > 0:
            raise ValueError(f"fps: expected a positive frame rate, got {fps}")
        self.fps = float(fps)
        self._times_path = None if times is None else Path(times)
        self._poses_path = None if poses is None else Path(poses)

    @property
    def files(self) -> list[Path]:
        """The image files, in frame order."""
        return list(self._files)

    @functools.cached_property
    def camera(self) -> PinholeCamera:  # type: ignore[override]
        width, height = self._image_size()
        fx, fy, cx, cy = self.intrinsics
        return PinholeCamera(fx, fy, cx, cy, width, height)

    @functools.cached_property
    def times(self) -> npt.NDArray[np.float64]:  # type: ignore[override]
        if self._times_path is None:
            return np.arange(len(self), dtype=np.float64) / self.fps
        times = read_times(self._times_path)
        if times.shape[0] != len(self):
            raise ValueError(
                f"{os.fspath(self._times_path)}: {times.shape[0]} timestamps for {len(self)} images"
            )
        return times

    @functools.cached_property
    def gt_poses(self) -> npt.NDArray[np.float64] | None:  # type: ignore[override]
        if self._poses_path is None:
            return None
        return read_frame_poses(self._poses_path, len(self))
