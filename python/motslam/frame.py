"""Per-frame inputs of the SLAM system (docs/design.md section 3, the ``step`` contract).

Both classes check their fields when they are made (:mod:`motslam.validation` has the rules)
and raise ``ValueError`` naming the field and the expected form. Array fields are stored as
numpy arrays without copies: numpy input is kept as it is, torch CPU tensors and other array
objects become numpy views of the same memory. Fields changed afterwards are checked again by
:func:`motslam.validation.validate_frame`, which ``System.step`` runs against the camera.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from motslam.validation import as_array, validate_detections, validate_frame


def _empty_masks() -> npt.NDArray[np.bool_]:
    return np.zeros((0, 0, 0), dtype=bool)


@dataclass
class Detections:
    """The network outputs of one frame, one row per detected object.

    Attributes:
        boxes: (N, 4) float, 2D boxes ``x1 y1 x2 y2`` in pixels.
        scores: (N,) float in [0, 1].
        labels: (N,) int class ids of :mod:`motslam.labels`.
        masks: (N, H, W) bool instance masks, or an (H, W) int instance map whose value
            ``k + 1`` marks detection ``k`` (0 = no detection), or empty when absent.
        boxes3d: (N, 7) float ``[x, y, z, h, w, l, ry]`` in the camera frame (KITTI
            convention, location = bottom centre); a NaN row where there is no 3D box.
    """

    boxes: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 4)))
    scores: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0,)))
    labels: npt.NDArray[np.int32] = field(default_factory=lambda: np.zeros((0,), np.int32))
    masks: npt.NDArray[np.generic] = field(default_factory=_empty_masks)
    boxes3d: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 7)))

    def __post_init__(self) -> None:
        self.boxes = as_array(self.boxes, "detections.boxes")
        self.scores = as_array(self.scores, "detections.scores")
        self.labels = as_array(self.labels, "detections.labels")
        self.masks = as_array(self.masks, "detections.masks")
        self.boxes3d = as_array(self.boxes3d, "detections.boxes3d")
        validate_detections(self)

    def __len__(self) -> int:
        return int(self.boxes.shape[0])


@dataclass
class FrameInput:
    """One frame for :meth:`motslam.System.step`.

    Attributes:
        image: (H, W, 3) or (H, W) uint8.
        depth: (H, W) float32 metres; 0, NaN or inf mean no depth. None when absent.
        detections: the frame's detections (empty when the front-end gives none).
        timestamp: seconds.

    Made with an image size of its own (the image's); :func:`motslam.validation.validate_frame`
    checks the size against a camera.
    """

    image: npt.NDArray[np.uint8]
    depth: npt.NDArray[np.float32] | None = None
    detections: Detections = field(default_factory=Detections)
    timestamp: float = 0.0

    def __post_init__(self) -> None:
        self.image = as_array(self.image, "image")
        if self.depth is not None:
            self.depth = as_array(self.depth, "depth")
        validate_frame(self)
