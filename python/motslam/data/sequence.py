"""A motslam sequence folder (docs/design.md section 4): one layout for synthetic and real data.

::

    image_02/NNNNNN.png   RGB frames                              required
    calib.txt             KITTI calib (P2 at least)               required
    times.txt             seconds per frame                       optional (index * 0.1 s)
    poses.txt             T_w_cam per frame, KITTI odometry       optional
    label_02.txt          KITTI tracking labels                   optional
    depth/NNNNNN.png      KITTI depth PNG                         optional
    instances/NNNNNN.png  KITTI-MOTS instance PNG                 optional
    detections/...        precomputed network outputs             optional
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from motslam.data._text import PathLike
from motslam.data.calib import Calib, read_calib
from motslam.data.depth import read_depth_png
from motslam.data.images import image_size, read_image
from motslam.data.instances import read_instance_png
from motslam.data.poses import read_kitti_poses
from motslam.data.times import read_times
from motslam.data.tracking_labels import TrackingLabels, read_tracking_labels

if TYPE_CHECKING:
    from motslam._core import PinholeCamera

#: Frame period used when a sequence has no ``times.txt``, seconds.
DEFAULT_FRAME_PERIOD = 0.1


class Sequence:
    """Lazy access to a sequence folder; files are read on first use and cached.

    Frames are the ``image_02/*.png`` files in name order; frame ``i`` is the ``i``-th
    of them, and its depth and instance files carry the same name.

    Raises ``ValueError`` when ``root`` is not a folder or lacks ``image_02/`` (with at least
    one PNG) or ``calib.txt``. ``times``, ``poses`` and ``labels`` raise ``ValueError`` when
    their file disagrees with the number of frames (labels: a frame index out of range).
    """

    def __init__(self, root: PathLike) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise ValueError(f"root: expected a sequence folder, got {os.fspath(self.root)}")
        image_dir = self.root / "image_02"
        if not image_dir.is_dir():
            raise ValueError(f"{os.fspath(self.root)}: not a sequence folder (no image_02/)")
        if not (self.root / "calib.txt").is_file():
            raise ValueError(f"{os.fspath(self.root)}: not a sequence folder (no calib.txt)")
        self._names = sorted(p.name for p in image_dir.glob("*.png"))
        if not self._names:
            raise ValueError(f"{os.fspath(image_dir)}: no PNG frames")

    def __len__(self) -> int:
        return len(self._names)

    def __repr__(self) -> str:
        return f"Sequence({os.fspath(self.root)!r}, {len(self)} frames)"

    def frame_name(self, i: int) -> str:
        """File name (``NNNNNN.png``) of frame ``i``."""
        if not 0 <= i < len(self):
            raise IndexError(f"frame {i} out of range 0..{len(self) - 1}")
        return self._names[i]

    @functools.cached_property
    def calib(self) -> Calib:
        """The calibration of ``calib.txt``."""
        return read_calib(self.root / "calib.txt")

    @property
    def K(self) -> npt.NDArray[np.float64]:
        """(3, 3) intrinsics of camera 2."""
        return self.calib.K

    @property
    def camera(self) -> PinholeCamera:
        """``motslam.PinholeCamera`` of camera 2 (intrinsics of ``P2``, the frames' size)."""
        from motslam._core import PinholeCamera

        K = self.K
        width, height = self.image_size
        return PinholeCamera(K[0, 0], K[1, 1], K[0, 2], K[1, 2], width, height)

    @functools.cached_property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the frames (from the first image)."""
        return image_size(self.root / "image_02" / self._names[0])

    @functools.cached_property
    def times(self) -> npt.NDArray[np.float64]:
        """(N,) seconds: ``times.txt``, or frame index * 0.1 s when absent."""
        path = self.root / "times.txt"
        if not path.is_file():
            return np.arange(len(self), dtype=np.float64) * DEFAULT_FRAME_PERIOD
        times = read_times(path)
        if times.shape[0] != len(self):
            raise ValueError(f"{path}: {times.shape[0]} timestamps for {len(self)} frames")
        return times

    @functools.cached_property
    def poses(self) -> npt.NDArray[np.float64] | None:
        """(N, 4, 4) ground-truth ``T_w_cam`` of ``poses.txt``, or None."""
        path = self.root / "poses.txt"
        if not path.is_file():
            return None
        poses = read_kitti_poses(path)
        if poses.shape[0] != len(self):
            raise ValueError(f"{path}: {poses.shape[0]} poses for {len(self)} frames")
        return poses

    @functools.cached_property
    def labels(self) -> TrackingLabels | None:
        """Ground-truth objects of ``label_02.txt``, or None."""
        path = self.root / "label_02.txt"
        if not path.is_file():
            return None
        labels = read_tracking_labels(path)
        if len(labels) and (labels.frame.min() < 0 or labels.frame.max() >= len(self)):
            raise ValueError(
                f"{path}: frame indices {labels.frame.min()}..{labels.frame.max()} "
                f"outside 0..{len(self) - 1}"
            )
        return labels

    @property
    def detections_dir(self) -> Path | None:
        """The ``detections/`` folder, or None."""
        path = self.root / "detections"
        return path if path.is_dir() else None

    def image(self, i: int) -> npt.NDArray[np.uint8]:
        """Frame ``i`` as (H, W, 3) (or (H, W)) uint8."""
        return read_image(self.root / "image_02" / self.frame_name(i))

    def depth(self, i: int) -> npt.NDArray[np.float32] | None:
        """Depth of frame ``i`` (H, W) float32 metres (0 = none), or None when absent."""
        path = self.root / "depth" / self.frame_name(i)
        return read_depth_png(path) if path.is_file() else None

    def instances(self, i: int) -> npt.NDArray[np.uint16] | None:
        """KITTI-MOTS instance map of frame ``i`` (H, W) uint16, or None when absent."""
        path = self.root / "instances" / self.frame_name(i)
        return read_instance_png(path) if path.is_file() else None
