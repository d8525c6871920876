"""The KITTI tracking benchmark layout (``training/image_02/SEQ``, ``label_02``, ``calib``,
``oxts``).

::

    ROOT/training/image_02/0000/000000.png     frames of sequence 0000
    ROOT/training/label_02/0000.txt             objects (training split only)
    ROOT/training/calib/0000.txt                calibration
    ROOT/training/oxts/0000.txt                 one oxts packet per frame (ground truth)

``ROOT`` may be the folder holding ``training/`` (``split`` picks ``training`` or
``testing``) or the split folder itself. Labels locate objects in rectified camera 0; the
loader moves them into camera 2 (:func:`motslam.data.labels_in_camera`) so that the camera's
``K`` projects them. Ground-truth poses come from the oxts (camera 2, world = frame 0).
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np
import numpy.typing as npt

from motslam._core import PinholeCamera
from motslam.data import (
    Calib,
    TrackingLabels,
    labels_in_camera,
    oxts_to_camera_poses,
    read_calib,
    read_oxts,
    read_tracking_labels,
)
from motslam.loaders.base import DEFAULT_FRAME_PERIOD, ImageFileLoader, camera_from_K, image_files


def split_folder(root: str | os.PathLike[str], split: str = "training") -> Path:
    """The split folder (holding ``image_02/``) of a KITTI tracking root."""
    base = Path(root)
    if (base / split / "image_02").is_dir():
        return base / split
    if (base / "image_02").is_dir():
        return base
    raise ValueError(
        f"root: expected a KITTI tracking folder with {split}/image_02/ or image_02/, "
        f"got {os.fspath(base)}"
    )


class KittiTrackingLoader(ImageFileLoader):
    """One sequence of a KITTI tracking split, camera 2, with labels and oxts ground truth.

    Args:
        root: the KITTI tracking folder (see the module docstring).
        seq: the sequence, ``3`` or ``"0003"``.
        split: ``training`` or ``testing`` when ``root`` holds both.

    Raises ``ValueError`` when the images or ``calib/<seq>.txt`` are missing, or when the oxts
    file has a different number of packets than there are images. Labels and oxts are
    optional (None when absent).
    """

    def __init__(
        self, root: str | os.PathLike[str], seq: int | str, split: str = "training"
    ) -> None:
        try:
            self.seq = f"{int(seq):04d}"
        except ValueError:
            raise ValueError(f"seq: expected a sequence number such as 0003, got {seq!r}") from None
        self.root = split_folder(root, split)
        self.name = f"kitti-tracking-{self.seq}"
        self._files = image_files(self.root / "image_02" / self.seq)
        self._calib_path = self.root / "calib" / f"{self.seq}.txt"
        if not self._calib_path.is_file():
            raise ValueError(f"{os.fspath(self._calib_path)}: calibration not found")

    @functools.cached_property
    def calib(self) -> Calib:
        """``calib/<seq>.txt``."""
        return read_calib(self._calib_path)

    @functools.cached_property
    def camera(self) -> PinholeCamera:  # type: ignore[override]
        width, height = self._image_size()
        return camera_from_K(self.calib.K, width, height)

    @functools.cached_property
    def times(self) -> npt.NDArray[np.float64]:  # type: ignore[override]
        return np.arange(len(self), dtype=np.float64) * DEFAULT_FRAME_PERIOD

    @functools.cached_property
    def oxts(self) -> npt.NDArray[np.float64] | None:
        """(N, 30) packets of ``oxts/<seq>.txt``, or None."""
        path = self.root / "oxts" / f"{self.seq}.txt"
        if not path.is_file():
            return None
        packets = read_oxts(path)
        if packets.shape[0] != len(self):
            raise ValueError(
                f"{os.fspath(path)}: {packets.shape[0]} oxts packets for {len(self)} image frames"
            )
        return packets

    @functools.cached_property
    def gt_poses(self) -> npt.NDArray[np.float64] | None:  # type: ignore[override]
        if self.oxts is None:
            return None
        return oxts_to_camera_poses(self.oxts, self.calib, camera=2)

    @functools.cached_property
    def gt_labels(self) -> TrackingLabels | None:  # type: ignore[override]
        path = self.root / "label_02" / f"{self.seq}.txt"
        if not path.is_file():
            return None
        labels = read_tracking_labels(path)
        if len(labels) and labels.frame.max() >= len(self):
            raise ValueError(
                f"{os.fspath(path)}: a label of frame {labels.frame.max()}, the sequence has "
                f"{len(self)} frames"
            )
        return labels_in_camera(labels, self.calib, camera=2)
