"""Score filtering and 2D/3D merging of network detections (docs/design.md section 1, point 1).

The paper: detections scoring below 0.9 are dropped, and a Mask R-CNN detection (2D box +
mask) and a DD3D detection (3D box) whose 2D boxes overlap with IoU > 0.8 are one object.
The 3D detection's 2D box is the box of its projected corners
(:func:`motslam._core.project_box3d`: near-plane clipped, clipped to the image).

Rules (:func:`merge_detections`):

1. 2D detections scoring below ``score_threshold`` are dropped, 3D detections scoring below
   ``score_threshold_3d`` (default: the same 0.9) too.
2. Pairs with ``IoU > iou_threshold`` (strictly) are matched one to one, either
   ``"hungarian"`` (the assignment maximising the summed IoU over the eligible pairs) or
   ``"greedy"`` (highest IoU first; ties to the lower 2D then 3D index).
3. The output has one row per kept 2D detection, in descending score order (stable): its box,
   score, label and mask, and the 3D box of its match or a NaN row.
   With ``keep_unmatched_3d=True``, the unmatched 3D detections follow (projected 2D box,
   their own score and label, an empty mask); by default they are dropped, as an object
   without a mask cannot label its keypoints.

Without a 2D detector the output is the kept 3D detections with their projected boxes and no
masks (``masks`` empty).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

from motslam._core import PinholeCamera, project_box3d
from motslam.frame import Detections
from motslam.frontends.boxes import box_iou, greedy_pairs
from motslam.frontends.repair import RawDetections

FloatArray = npt.NDArray[np.float64]

MERGE_METHODS = ("hungarian", "greedy")


class InstanceDetections2D(Protocol):
    """What a 2D instance detector gives (:class:`motslam.nets.maskrcnn.InstanceDetections`)."""

    boxes: npt.NDArray[np.float64]
    scores: npt.NDArray[np.float64]
    labels: npt.NDArray[np.int64]
    masks: npt.NDArray[np.bool_]


class Detections3DLike(Protocol):
    """What a monocular 3D detector gives (:class:`motslam.nets.dd3d.Detections3D`)."""

    boxes3d: npt.NDArray[np.float64]
    scores: npt.NDArray[np.float64]
    labels: npt.NDArray[np.int64]


@dataclass(frozen=True)
class MergeConfig:
    """Parameters of :func:`merge_detections` (module docstring)."""

    score_threshold: float = 0.9
    score_threshold_3d: float | None = None
    iou_threshold: float = 0.8
    method: str = "hungarian"
    keep_unmatched_3d: bool = False

    def __post_init__(self) -> None:
        if not 0.0 <= self.score_threshold <= 1.0:
            raise ValueError(
                f"score_threshold: expected a number in [0, 1], got {self.score_threshold}"
            )
        if self.score_threshold_3d is not None and not 0.0 <= self.score_threshold_3d <= 1.0:
            raise ValueError(
                f"score_threshold_3d: expected a number in [0, 1] or None, "
                f"got {self.score_threshold_3d}"
            )
        if not 0.0 <= self.iou_threshold < 1.0:
            raise ValueError(
                f"iou_threshold: expected a number in [0, 1), got {self.iou_threshold}"
            )
        if self.method not in MERGE_METHODS:
            raise ValueError(f"method: expected one of {MERGE_METHODS}, got {self.method!r}")

    @property
    def threshold_3d(self) -> float:
        """The score threshold applied to 3D detections."""
        return self.score_threshold if self.score_threshold_3d is None else self.score_threshold_3d


def match_by_iou(
    iou: npt.ArrayLike, threshold: float, method: str = "hungarian"
) -> list[tuple[int, int]]:
    """One-to-one pairs ``(row, col)`` of an IoU matrix with ``iou > threshold``.

    ``"hungarian"`` maximises the summed IoU of the eligible pairs; ``"greedy"`` takes the
    highest IoU first (ties: lower row, then lower column). Pairs are sorted by row.
    """
    m = np.asarray(iou, dtype=np.float64)
    if m.ndim != 2:
        raise ValueError(f"iou: expected an (N, M) matrix, got shape {m.shape}")
    if m.size == 0:
        return []
    eligible = m > threshold
    if method == "hungarian":
        rows, cols = linear_sum_assignment(np.where(eligible, m, 0.0), maximize=True)
        pairs = [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if eligible[r, c]]
    elif method == "greedy":
        pairs = greedy_pairs(m, eligible)
    else:
        raise ValueError(f"method: expected one of {MERGE_METHODS}, got {method!r}")
    return sorted(pairs)


def projected_boxes(boxes3d: npt.ArrayLike, camera: PinholeCamera) -> FloatArray:
    """(N, 4) 2D boxes of projected 3D boxes (N, 7); NaN rows for invisible or NaN boxes."""
    b = np.asarray(boxes3d, dtype=np.float64).reshape(-1, 7)
    out = np.full((len(b), 4), np.nan)
    finite = np.all(np.isfinite(b), axis=1)
    if finite.any():
        out[finite] = np.asarray(project_box3d(np.ascontiguousarray(b[finite]), camera))
    return out


def merge_detections(
    instances: InstanceDetections2D | None,
    detections3d: Detections3DLike | None,
    camera: PinholeCamera,
    config: MergeConfig | None = None,
) -> Detections:
    """The merged :class:`~motslam.frame.Detections` of one frame (module docstring), checked
    strictly (a network output that breaks a rule raises ``ValueError``; the neural front-end
    repairs :func:`merge_raw_detections` instead).

    Args:
        instances: 2D instance detections (boxes, scores, labels, masks (N, H, W)), or None.
        detections3d: 3D detections (boxes3d (M, 7), scores, labels), or None.
        camera: the frame's camera (projection of the 3D boxes, image size).
        config: thresholds and matching method.
    """
    raw = merge_raw_detections(instances, detections3d, camera, config)
    masks = np.zeros((0, 0, 0), dtype=bool)
    if raw.masks is not None:
        h, w = int(camera.height), int(camera.width)
        masks = np.zeros((len(raw.masks), h, w), dtype=bool)
        for k, m in enumerate(raw.masks):
            if m is not None:
                masks[k] = m
    return Detections(
        boxes=np.asarray(raw.boxes),
        scores=np.asarray(raw.scores),
        labels=np.asarray(raw.labels),
        masks=masks,
        boxes3d=np.asarray(raw.boxes3d),
    )


def merge_raw_detections(
    instances: InstanceDetections2D | None,
    detections3d: Detections3DLike | None,
    camera: PinholeCamera,
    config: MergeConfig | None = None,
) -> RawDetections:
    """:func:`merge_detections` before any check: rows as the networks gave them, for the
    lenient layer (:func:`motslam.frontends.repair.repair_detections`). Rows without a mask
    (unmatched 3D detections) have ``None`` masks."""
    cfg = config if config is not None else MergeConfig()
    w, h = int(camera.width), int(camera.height)

    if detections3d is not None:
        b3 = np.asarray(detections3d.boxes3d, dtype=np.float64).reshape(-1, 7)
        s3 = np.asarray(detections3d.scores, dtype=np.float64).reshape(len(b3))
        l3 = np.asarray(detections3d.labels, dtype=np.int64).reshape(len(b3))
        keep3 = np.flatnonzero(s3 >= cfg.threshold_3d)
        b3, s3, l3 = b3[keep3], s3[keep3], l3[keep3]
    else:
        b3, s3, l3 = np.zeros((0, 7)), np.zeros(0), np.zeros(0, np.int64)
    p3 = projected_boxes(b3, camera)
    visible3 = np.flatnonzero(np.all(np.isfinite(p3), axis=1))

    if instances is None:
        order = visible3[np.argsort(-s3[visible3], kind="stable")]
        return RawDetections(
            boxes=p3[order].reshape(-1, 4),
            scores=s3[order],
            labels=l3[order].astype(np.int32),
            boxes3d=b3[order].reshape(-1, 7),
        )

    b2 = np.asarray(instances.boxes, dtype=np.float64).reshape(-1, 4)
    s2 = np.asarray(instances.scores, dtype=np.float64).reshape(len(b2))
    l2 = np.asarray(instances.labels, dtype=np.int64).reshape(len(b2))
    m2 = np.asarray(instances.masks, dtype=bool)
    if m2.shape != (len(b2), h, w):
        raise ValueError(
            f"instances.masks: expected ({len(b2)}, {h}, {w}) bool (the camera's size), "
            f"got {m2.shape}"
        )
    keep2 = np.flatnonzero(s2 >= cfg.score_threshold)
    keep2 = keep2[np.argsort(-s2[keep2], kind="stable")]
    b2, s2, l2, m2 = b2[keep2], s2[keep2], l2[keep2], m2[keep2]

    boxes3d = np.full((len(b2), 7), np.nan)
    matched3: set[int] = set()
    iou = box_iou(b2, p3[visible3])
    for a, j in match_by_iou(iou, cfg.iou_threshold, cfg.method):
        boxes3d[a] = b3[visible3[j]]
        matched3.add(int(visible3[j]))

    boxes, scores, labels = b2, s2, l2
    masks: list[npt.NDArray[np.bool_] | None] = list(m2)
    if cfg.keep_unmatched_3d:
        extra = [int(j) for j in visible3 if int(j) not in matched3]
        extra = sorted(extra, key=lambda j: -s3[j])
        boxes = np.concatenate([b2, p3[extra].reshape(-1, 4)])
        scores = np.concatenate([s2, s3[extra]])
        labels = np.concatenate([l2, l3[extra]])
        masks += [None] * len(extra)
        boxes3d = np.concatenate([boxes3d, b3[extra].reshape(-1, 7)])
    return RawDetections(
        boxes=boxes,
        scores=scores,
        labels=labels.astype(np.int32),
        masks=masks,
        boxes3d=boxes3d,
    )
