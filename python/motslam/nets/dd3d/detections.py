"""The result type of :meth:`motslam.nets.dd3d.DD3D.detect`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from motslam.frame import Detections


@dataclass
class Detections3D:
    """Monocular 3D detections of one image, best score first.

    Attributes:
        boxes3d: (N, 7) float64 ``[x, y, z, h, w, l, ry]`` in the camera frame, KITTI
            convention (location = bottom centre, y down, ``ry`` about the camera y axis).
        boxes2d: (N, 4) float64 ``x1 y1 x2 y2`` in pixels of the given image: the FCOS 2D
            head's boxes (as the official model reports them), clipped to the image.
        scores: (N,) float64 in [0, 1]: the official 3D score, 2D score times 3D confidence.
        labels: (N,) int64 class ids of :mod:`motslam.labels` (Car 1, Pedestrian 2,
            Cyclist 3, Van 4, Truck 5).
    """

    boxes3d: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 7)))
    boxes2d: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 4)))
    scores: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0,)))
    labels: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros((0,), np.int64))

    def __len__(self) -> int:
        return int(self.scores.shape[0])

    def to_frame_detections(self) -> Detections:
        """The same rows as :class:`motslam.frame.Detections` (2D boxes, scores, labels and
        3D boxes; no masks)."""
        return Detections(
            boxes=self.boxes2d.copy(),
            scores=self.scores.copy(),
            labels=self.labels.astype(np.int32),
            boxes3d=self.boxes3d.copy(),
        )
