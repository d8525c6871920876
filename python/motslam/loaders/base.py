"""What every loader is: frames of one recording as :class:`~motslam.frame.FrameInput`, with
the camera, timestamps and, where the recording has them, ground-truth poses and objects."""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from motslam._core import PinholeCamera
from motslam.data import (
    Calib,
    TrackingLabels,
    image_size,
    read_image,
    read_kitti_poses,
    write_calib,
    write_kitti_poses,
    write_times,
    write_tracking_labels,
)
from motslam.frame import FrameInput

#: Frame period used when a recording has no timestamps, seconds (KITTI's 10 Hz).
DEFAULT_FRAME_PERIOD = 0.1
#: Image file suffixes a loader reads.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".ppm", ".pgm", ".tif", ".tiff")


@dataclass
class FrameTruth:
    """The ground truth of one frame.

    Attributes:
        T_wc: (4, 4) camera -> world (world = the first frame's camera), or None.
        labels: the frame's objects (KITTI tracking rows, 3D boxes in this camera's frame), or
            None when the recording has no object labels.
    """

    T_wc: npt.NDArray[np.float64] | None
    labels: TrackingLabels | None


def read_frame_poses(path: Path, frames: int) -> npt.NDArray[np.float64]:
    """Ground-truth poses of a KITTI odometry poses file, one per frame; ``ValueError`` naming
    the file when their count is not the recording's."""
    poses = read_kitti_poses(path)
    if poses.shape[0] != frames:
        raise ValueError(f"{os.fspath(path)}: {poses.shape[0]} poses for {frames} frames")
    return poses


def image_files(folder: Path) -> list[Path]:
    """The image files of ``folder`` in name order; ``ValueError`` naming it when none."""
    if not folder.is_dir():
        raise ValueError(f"{os.fspath(folder)}: expected a folder of images")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise ValueError(
            f"{os.fspath(folder)}: no image files ({', '.join(IMAGE_SUFFIXES)}) in the folder"
        )
    return files


class Loader(ABC):
    """Indexable, iterable frames of one recording.

    ``loader[i]`` is a :class:`FrameInput` with the image and timestamp (no depth, no
    detections: those come from a front-end); negative indices count from the end.
    ``camera``, ``times`` and the ground truth (``gt_poses``, ``gt_labels``, ``truth(i)``) are
    the same for every loader.
    """

    #: A short name of the recording, for titles and logs.
    name: str = ""

    @abstractmethod
    def __len__(self) -> int: ...

    @abstractmethod
    def image(self, i: int) -> npt.NDArray[np.uint8]:
        """Frame ``i`` as (H, W, 3) or (H, W) uint8."""

    @property
    @abstractmethod
    def camera(self) -> PinholeCamera:
        """The (rectified, undistorted) camera of the frames."""

    @property
    @abstractmethod
    def times(self) -> npt.NDArray[np.float64]:
        """(N,) timestamps, seconds."""

    @property
    def gt_poses(self) -> npt.NDArray[np.float64] | None:
        """(N, 4, 4) ground-truth ``T_wc`` (world = first frame's camera), or None."""
        return None

    @property
    def gt_labels(self) -> TrackingLabels | None:
        """Ground-truth objects (frame = frame index, boxes in this camera's frame), or None."""
        return None

    def depth(self, i: int) -> npt.NDArray[np.float32] | None:
        """Ground-truth depth of frame ``i`` (H, W) metres, or None."""
        return None

    def instances(self, i: int) -> npt.NDArray[np.uint16] | None:
        """Ground-truth KITTI-MOTS instance map of frame ``i`` (H, W), or None."""
        return None

    @property
    def calib(self) -> Calib | None:
        """The KITTI calibration of the recording (``P0..P3``), or None when it has none; the
        precomputed front-end moves camera-0 boxes into the camera with it."""
        return None

    def _index(self, i: int) -> int:
        if not isinstance(i, (int, np.integer)):
            raise TypeError(f"frame index: expected an int, got {type(i).__name__}")
        n = len(self)
        j = int(i) + n if i < 0 else int(i)
        if not 0 <= j < n:
            raise IndexError(f"frame {i} out of range 0..{n - 1}")
        return j

    def __getitem__(self, i: int) -> FrameInput:
        """Frame ``i`` with its image and timestamp only (a front-end adds the rest)."""
        j = self._index(i)
        return FrameInput(image=self.image(j), timestamp=float(self.times[j]))

    def frame_file(self, i: int) -> str | None:
        """The file frame ``i`` is read from, for messages (None when there is no file)."""
        return None

    def __iter__(self) -> Iterator[FrameInput]:
        for i in range(len(self)):
            yield self[i]

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, {len(self)} frames)"

    def truth(self, i: int) -> FrameTruth:
        """The ground truth of frame ``i`` (``T_wc`` and labels, each None when absent)."""
        j = self._index(i)
        poses, labels = self.gt_poses, self.gt_labels
        return FrameTruth(
            T_wc=None if poses is None else np.array(poses[j]),
            labels=None if labels is None else labels.for_frame(j),
        )

    def write_ground_truth(
        self, out_dir: str | os.PathLike[str], start: int = 0, end: int | None = None
    ) -> Path | None:
        """Write the ground truth of frames ``[start, end)`` as a sequence folder without
        images (``calib.txt``, ``times.txt``, ``poses.txt``, ``label_02.txt`` with the frame
        indices unchanged), which :func:`motslam.eval.evaluate_results` reads.

        Returns the folder, or None (nothing written) when there is no ground truth.
        """
        poses, labels = self.gt_poses, self.gt_labels
        if poses is None and labels is None:
            return None
        end = len(self) if end is None else end
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        P2 = np.zeros((3, 4))
        P2[:, :3] = self.camera.K()
        write_calib(out / "calib.txt", Calib(P2=P2))
        write_times(out / "times.txt", self.times[start:end])
        if poses is not None:
            write_kitti_poses(out / "poses.txt", poses[start:end])
        if labels is not None:
            keep = (labels.frame >= start) & (labels.frame < end)
            write_tracking_labels(out / "label_02.txt", labels.select(keep))
        return out


class ImageFileLoader(Loader):
    """A loader whose frames are image files on disk, ``self._files`` in frame order (KITTI
    raw and tracking drives, plain folders of images)."""

    _files: list[Path]

    def __len__(self) -> int:
        return len(self._files)

    def image(self, i: int) -> npt.NDArray[np.uint8]:
        return read_image(self._files[self._index(i)])

    def frame_file(self, i: int) -> str | None:
        return os.fspath(self._files[self._index(i)])

    def _image_size(self) -> tuple[int, int]:
        """``(width, height)`` of the first frame."""
        return image_size(self._files[0])


def camera_from_K(K: npt.ArrayLike, width: int, height: int) -> PinholeCamera:
    """A :class:`PinholeCamera` of a (3, 3) intrinsics matrix and an image size."""
    k = np.asarray(K, dtype=np.float64)
    return PinholeCamera(
        float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]), int(width), int(height)
    )
