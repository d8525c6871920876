"""What every front-end is: the frames of a loader with the inputs of the networks added.

A front-end works over any :class:`~motslam.loaders.Loader` (our sequence folder, a KITTI raw
drive, KITTI tracking, a folder of images, a video): the loader gives the images, timestamps,
camera and ground truth; the front-end gives each frame's depth and detections. The same
classes serve every source, so there is no per-layout adapter.

Subclasses return their detections raw (:class:`~motslam.frontends.repair.RawDetections`);
:meth:`Frontend.frame` passes them through the lenient layer
(:func:`~motslam.frontends.repair.repair_detections`) and reports what it repaired and dropped.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Iterator
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from motslam.data import Sequence
from motslam.frame import Detections, FrameInput
from motslam.frontends.repair import RawDetections, RepairReport, repair_detections

if TYPE_CHECKING:
    from motslam._core import PinholeCamera
    from motslam.data import TrackingLabels
    from motslam.loaders.base import FrameTruth, Loader


def as_loader(source: Loader | Sequence | str | os.PathLike[str]) -> Loader:
    """A loader of ``source``: a loader as it is; a :class:`Sequence` or a path opened as a
    recording (:func:`motslam.loaders.open_loader`, images only)."""
    from motslam.loaders.base import Loader
    from motslam.loaders.sequence import SequenceLoader

    if isinstance(source, Loader):
        return source
    if isinstance(source, Sequence):
        return SequenceLoader(source.root, sequence=source)
    from motslam.loaders.detect import load_source

    return load_source(source)


class Frontend(ABC):
    """Indexable, iterable per-frame inputs of a recording.

    Args:
        source: the frames: a :class:`~motslam.loaders.Loader`, a :class:`Sequence` or the
            path of a sequence folder.

    ``front[i]`` (negative indices as a list) is the frame's :class:`FrameInput`, repaired by
    the lenient layer; :meth:`frame` also says what was repaired and dropped. ``camera``,
    ``times``, ``name`` and the ground truth are the source's.
    """

    def __init__(self, source: Loader | Sequence | str | os.PathLike[str]) -> None:
        self.source = as_loader(source)
        self._n = len(self.source)
        #: Drops made once when the front-end was built (e.g. unreadable lines of a file).
        self.load_report = RepairReport()

    @property
    def sequence(self) -> Sequence | None:
        """The source's :class:`Sequence` when it is a sequence folder, else None."""
        return getattr(self.source, "sequence", None)

    @property
    def camera(self) -> PinholeCamera:
        """The source's camera."""
        return self.source.camera

    @property
    def times(self) -> npt.NDArray[np.float64]:
        """The source's timestamps."""
        return self.source.times

    @property
    def name(self) -> str:
        """The source's name."""
        return self.source.name

    @property
    def gt_poses(self) -> npt.NDArray[np.float64] | None:
        """The source's ground-truth ``T_wc`` (N, 4, 4), or None."""
        return self.source.gt_poses

    @property
    def gt_labels(self) -> TrackingLabels | None:
        """The source's ground-truth objects, or None."""
        return self.source.gt_labels

    def truth(self, i: int) -> FrameTruth:
        """The source's ground truth of frame ``i``."""
        return self.source.truth(i)

    @abstractmethod
    def depth(self, i: int) -> npt.NDArray[np.float32] | None:
        """The depth frame ``i`` gives the system, or None."""

    @abstractmethod
    def raw_detections(self, i: int) -> RawDetections:
        """Frame ``i``'s detections as the front-end made them, before the lenient layer."""

    def detections(self, i: int) -> Detections:
        """The detections frame ``i`` gives the system (repaired; see :meth:`frame`)."""
        camera = self.camera
        return repair_detections(self.raw_detections(i), camera.width, camera.height)[0]

    def __len__(self) -> int:
        return self._n

    def __iter__(self) -> Iterator[FrameInput]:
        for i in range(self._n):
            yield self[i]

    def _check_index(self, i: int) -> int:
        if not isinstance(i, (int, np.integer)):
            raise TypeError(f"frame index: expected an int, got {type(i).__name__}")
        i = int(i)
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError(f"frame {i} out of range 0..{self._n - 1}")
        return i

    def frame(self, i: int) -> tuple[FrameInput, RepairReport]:
        """Frame ``i`` and what the lenient layer repaired and dropped in it.

        Raises ``ValueError`` (naming the file where there is one) when the frame cannot be
        made at all, e.g. an unreadable image; ``motslam run`` then skips the frame.
        """
        i = self._check_index(i)
        camera = self.camera
        image = self.source.image(i)
        depth = self.depth(i)
        report = RepairReport()
        if depth is not None and depth.shape != (camera.height, camera.width):
            report.dropped["depth_wrong_size"] += 1
            depth = None
        detections, det_report = repair_detections(
            self.raw_detections(i), camera.width, camera.height
        )
        report.add(det_report)
        frame = FrameInput(
            image=image,
            depth=depth,
            detections=detections,
            timestamp=float(self.times[i]),
        )
        return frame, report

    def __getitem__(self, i: int) -> FrameInput:
        return self.frame(i)[0]

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.source!r})"
