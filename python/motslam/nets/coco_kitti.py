"""COCO classes of Mask R-CNN and how they become the KITTI classes motslam tracks.

Two COCO class orders exist:

* torchvision: 91 outputs indexed by the COCO *category id* (0 = background; ids 12, 26, 29,
  30, 45, 66, 68, 69, 71 and 83 are unused), see :data:`COCO_CATEGORY_IDS`;
* detectron2: 80 *contiguous* classes in category-id order, then the background at index 80
  (``cls_score`` has 81 rows, ``bbox_pred`` 80 * 4, the mask predictor 80).

Mapping to KITTI (:data:`COCO_TO_KITTI`): car -> Car, truck -> Truck, bus -> Truck (KITTI has no
bus class; a bus's size and motion are a truck's, and KITTI's ``Van`` means vans and minibuses,
which COCO already calls car or truck), person -> Pedestrian, and a person riding a bicycle or
motorcycle -> Cyclist (:func:`coco_to_kitti`, a rule by box overlap). Every other COCO class is
dropped, bicycles and motorcycles without a rider included.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from motslam.frontends.boxes import box_overlaps, greedy_pairs
from motslam.labels import CLASS_IDS

#: COCO category ids of the 80 classes, in detectron2's contiguous order (index j -> id).
COCO_CATEGORY_IDS: tuple[int, ...] = (
    *range(1, 12),
    *range(13, 26),
    27,
    28,
    *range(31, 45),
    *range(46, 66),
    67,
    70,
    *range(72, 83),
    *range(84, 91),
)
#: Number of torchvision outputs (background + the largest category id).
NUM_TORCHVISION_CLASSES = 91

COCO_PERSON = 1
COCO_BICYCLE = 2
COCO_CAR = 3
COCO_MOTORCYCLE = 4
COCO_BUS = 6
COCO_TRUCK = 8

#: COCO category id -> KITTI class id, for the classes that map one to one.
COCO_TO_KITTI: dict[int, int] = {
    COCO_CAR: CLASS_IDS["Car"],
    COCO_TRUCK: CLASS_IDS["Truck"],
    COCO_BUS: CLASS_IDS["Truck"],
    COCO_PERSON: CLASS_IDS["Pedestrian"],
}
#: COCO category ids of two-wheelers whose rider becomes a Cyclist.
COCO_TWO_WHEELERS: tuple[int, ...] = (COCO_BICYCLE, COCO_MOTORCYCLE)

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


def _overlap_of_smaller(a: FloatArray, b: FloatArray) -> FloatArray:
    """(N, M) intersection area over the smaller of the two box areas."""
    inter, area_a, area_b = box_overlaps(a, b)
    smaller = np.minimum(area_a[:, None], area_b[None, :])
    return np.where(smaller > 0, inter / np.where(smaller > 0, smaller, 1.0), 0.0)


def match_riders(
    person_boxes: npt.ArrayLike, bike_boxes: npt.ArrayLike, min_overlap: float = 0.3
) -> list[tuple[int, int]]:
    """Pairs ``(person, two-wheeler)`` of riders and their bicycles/motorcycles.

    A person rides a two-wheeler when the boxes' intersection covers at least ``min_overlap``
    of the smaller box and the person's box centre is above the two-wheeler's (a rider sits
    on it; someone standing behind a parked bike is not above it). Pairs are taken greedily
    by decreasing overlap, one to one (ties: lower indices first).
    """
    p = np.asarray(person_boxes, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(bike_boxes, dtype=np.float64).reshape(-1, 4)
    if len(p) == 0 or len(b) == 0:
        return []
    overlap = _overlap_of_smaller(p, b)
    above = (p[:, None, 1] + p[:, None, 3]) < (b[None, :, 1] + b[None, :, 3])
    return greedy_pairs(overlap, above & (overlap >= min_overlap))


def coco_to_kitti(
    boxes: npt.ArrayLike,
    scores: npt.ArrayLike,
    coco_labels: npt.ArrayLike,
    masks: npt.ArrayLike,
    rider_overlap: float = 0.3,
) -> tuple[FloatArray, FloatArray, IntArray, BoolArray]:
    """COCO detections turned into KITTI ones: ``(boxes, scores, labels, masks)``.

    Args:
        boxes: (N, 4) ``x1 y1 x2 y2``.
        scores: (N,).
        coco_labels: (N,) COCO category ids (torchvision numbering).
        masks: (N, H, W) bool.
        rider_overlap: :func:`match_riders`'s ``min_overlap``.

    Returns rows in descending score order (stable). A Cyclist is a person matched to a
    two-wheeler: its box is the union of both boxes, its mask the union of both masks, its
    score the person's. Classes outside :data:`COCO_TO_KITTI` and unridden two-wheelers are
    dropped.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    n = len(boxes)
    scores = np.asarray(scores, dtype=np.float64).reshape(n)
    coco = np.asarray(coco_labels, dtype=np.int64).reshape(n)
    masks_b = np.asarray(masks, dtype=bool)
    if masks_b.ndim != 3 or masks_b.shape[0] != n:
        raise ValueError(f"masks: expected ({n}, H, W) bool, got shape {masks_b.shape}")
    out_boxes = boxes.copy()
    out_masks = masks_b.copy()
    labels = np.array([COCO_TO_KITTI.get(int(c), 0) for c in coco], dtype=np.int64).reshape(n)
    persons = np.flatnonzero(coco == COCO_PERSON)
    bikes = np.flatnonzero(np.isin(coco, COCO_TWO_WHEELERS))
    for i, j in match_riders(boxes[persons], boxes[bikes], rider_overlap):
        p, b = persons[i], bikes[j]
        labels[p] = CLASS_IDS["Cyclist"]
        out_boxes[p, :2] = np.minimum(boxes[p, :2], boxes[b, :2])
        out_boxes[p, 2:] = np.maximum(boxes[p, 2:], boxes[b, 2:])
        out_masks[p] |= masks_b[b]
    keep = np.flatnonzero(labels > 0)
    keep = keep[np.argsort(-scores[keep], kind="stable")]
    return out_boxes[keep], scores[keep], labels[keep], out_masks[keep]
