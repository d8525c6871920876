"""The lenient layer: a front-end's raw outputs made into a frame ``System.step`` accepts.

``System.step`` is strict (a bad field raises ``ValueError``). Real detectors and detection
files now and then give a box that leaves the image, a mask that spills out of its box, a NaN
row or a 3D box of zero size; one such row must not end a run. :func:`repair_detections`
repairs what the network itself would and drops what cannot be repaired, counting both:

* **repaired** (the row stays): a box is clipped to the image (``box_clipped``); a mask is
  cropped to its box (``mask_cropped``), as Mask R-CNN pastes every mask inside its box; a
  finite score outside [0, 1] is clipped (``score_clipped``).
* **dropped with its detection**: a box that is not finite (``box_not_finite``), that is
  empty or flipped (``box_empty``: ``x2 <= x1`` or ``y2 <= y1``), or that lies wholly
  outside the image (``box_outside_image``); a score that is not finite
  (``score_not_finite``); a class id motslam does not track (``label_unknown``).
* **dropped alone** (the detection goes on without it): a mask with no pixel at all
  (``mask_empty``) or none inside its box (``mask_outside_box``), or of another size than the
  image (``mask_wrong_size``); a 3D box that is partly non-finite (``box3d_not_finite``) or
  has a size ``h, w, l`` that is not positive (``box3d_non_positive_size``); a depth map of
  another size than the image (``depth_wrong_size``, :meth:`Frontend.frame`).
* **dropped when a file is read**: a line of a detection file that does not parse
  (``line_malformed``), an entry of a mask file without an RLE (``mask_entry_malformed``).

A mask given as ``None`` means "this detection has no mask" and is not a drop; an all-NaN 3D
row means "no 3D box" and is not a drop either. Cropping a mask to its box always satisfies
the strict mask-box check, so a repaired frame passes ``System.step``'s validation.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence as SequenceOf
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from motslam.frame import Detections
from motslam.labels import CLASS_NAMES

FloatArray = npt.NDArray[np.float64]

#: Reasons a detection is dropped whole.
DETECTION_DROPS = (
    "box_not_finite",
    "box_empty",
    "box_outside_image",
    "score_not_finite",
    "label_unknown",
)
#: Reasons a part of a detection (its mask or 3D box) is dropped.
PART_DROPS = (
    "mask_empty",
    "mask_outside_box",
    "mask_wrong_size",
    "box3d_not_finite",
    "box3d_non_positive_size",
)
#: Reasons a frame-level input is dropped (the frame goes on without it).
FRAME_DROPS = ("depth_wrong_size",)
#: Reasons a detection file's entry is dropped when it is read (it belongs to no frame).
FILE_DROPS = ("line_malformed", "mask_entry_malformed")
#: Every drop reason, in the order reports list them.
DROP_REASONS = DETECTION_DROPS + PART_DROPS + FRAME_DROPS + FILE_DROPS
#: Every repair.
REPAIRS = ("box_clipped", "mask_cropped", "score_clipped")

MaskList = SequenceOf[npt.NDArray[np.generic] | None]


@dataclass
class RawDetections:
    """A front-end's detections of one frame before the lenient layer (nothing checked).

    Attributes:
        boxes: (N, 4) ``x1 y1 x2 y2`` pixels.
        scores: (N,) confidences.
        labels: (N,) class ids of :mod:`motslam.labels`.
        masks: None when the source gives no masks (the engine then labels keypoints by
            box), else one entry per detection: an (H, W) mask or None (no mask), or an
            (N, H, W) array.
        boxes3d: (N, 7) ``[x, y, z, h, w, l, ry]`` (camera frame, NaN row = none), or None.
    """

    boxes: npt.ArrayLike
    scores: npt.ArrayLike
    labels: npt.ArrayLike
    masks: MaskList | npt.NDArray[np.generic] | None = None
    boxes3d: npt.ArrayLike | None = None


@dataclass
class RepairReport:
    """What the lenient layer did to one frame (or, summed, to a run)."""

    dropped: Counter[str] = field(default_factory=Counter)
    repaired: Counter[str] = field(default_factory=Counter)

    def add(self, other: RepairReport) -> None:
        """Add ``other``'s counts to these."""
        self.dropped.update(other.dropped)
        self.repaired.update(other.repaired)

    def as_dict(self) -> dict[str, dict[str, int]]:
        """``{"dropped": {reason: n}, "repaired": {repair: n}}``, every reason listed."""
        return {
            "dropped": {k: int(self.dropped.get(k, 0)) for k in DROP_REASONS},
            "repaired": {k: int(self.repaired.get(k, 0)) for k in REPAIRS},
        }

    @property
    def num_dropped(self) -> int:
        """All drops together."""
        return int(sum(self.dropped.values()))


_VALID_LABELS = np.array(sorted(CLASS_NAMES), dtype=np.int64)


def _pixel_box(box: FloatArray, width: int, height: int) -> tuple[int, int, int, int]:
    """Pixel rows/columns ``[u0, u1) x [v0, v1)`` a box covers (pixel edges), in the image."""
    u0, v0 = max(int(math.floor(box[0])), 0), max(int(math.floor(box[1])), 0)
    u1, v1 = min(int(math.ceil(box[2])), width), min(int(math.ceil(box[3])), height)
    return u0, v0, u1, v1


def crop_to_box(mask: npt.NDArray[np.bool_], box: FloatArray) -> npt.NDArray[np.bool_]:
    """``mask`` without its pixels outside ``box`` (x1 y1 x2 y2, pixel edges)."""
    h, w = mask.shape
    u0, v0, u1, v1 = _pixel_box(box, w, h)
    out = np.zeros_like(mask)
    out[v0:v1, u0:u1] = mask[v0:v1, u0:u1]
    return out


def _rows(value: npt.ArrayLike | None, n: int, cols: int, name: str) -> FloatArray:
    if value is None:
        return np.full((n, cols), np.nan)
    arr = np.asarray(value, dtype=np.float64)
    if arr.size == 0 and n == 0:
        return np.zeros((0, cols))
    if arr.shape != (n, cols):
        raise ValueError(f"{name}: expected shape ({n}, {cols}), got {arr.shape}")
    return arr


def _mask_list(
    masks: MaskList | npt.NDArray[np.generic] | None, n: int
) -> list[npt.NDArray[np.generic] | None] | None:
    if masks is None:
        return None
    if isinstance(masks, np.ndarray):
        if masks.ndim != 3 or masks.shape[0] != n:
            raise ValueError(f"masks: expected an (N={n}, H, W) array, got {masks.shape}")
        return list(masks)
    out = list(masks)
    if len(out) != n:
        raise ValueError(f"masks: expected one entry per detection ({n}), got {len(out)}")
    return out


def repair_detections(
    raw: RawDetections, width: int, height: int
) -> tuple[Detections, RepairReport]:
    """The valid :class:`~motslam.frame.Detections` of ``raw`` and what was repaired and
    dropped (module docstring), for an image of ``width`` x ``height`` pixels.

    Rows keep their order; a frame without anything to repair comes out unchanged. Raises
    ``ValueError`` only for a malformed container (arrays whose row counts disagree), which
    the caller treats as a rejected frame.
    """
    report = RepairReport()
    boxes = np.asarray(raw.boxes, dtype=np.float64).reshape(-1, 4)
    n = boxes.shape[0]
    scores = np.asarray(raw.scores, dtype=np.float64).reshape(-1)
    labels_in = np.asarray(raw.labels).reshape(-1)
    if scores.shape[0] != n or labels_in.shape[0] != n:
        raise ValueError(
            f"detections: expected {n} scores and labels (one per box), got "
            f"{scores.shape[0]} and {labels_in.shape[0]}"
        )
    boxes3d = _rows(raw.boxes3d, n, 7, "boxes3d")
    masks = _mask_list(raw.masks, n)

    keep = np.ones(n, dtype=bool)
    finite = np.all(np.isfinite(boxes), axis=1)
    report.dropped["box_not_finite"] += int(np.sum(~finite))
    keep &= finite
    clipped = boxes.copy()
    clipped[:, [0, 2]] = np.clip(boxes[:, [0, 2]], 0.0, float(width))
    clipped[:, [1, 3]] = np.clip(boxes[:, [1, 3]], 0.0, float(height))
    with np.errstate(invalid="ignore"):
        empty = (boxes[:, 2] <= boxes[:, 0]) | (boxes[:, 3] <= boxes[:, 1])
        outside = (clipped[:, 2] <= clipped[:, 0]) | (clipped[:, 3] <= clipped[:, 1])
    report.dropped["box_empty"] += int(np.sum(keep & empty))
    keep &= ~empty
    report.dropped["box_outside_image"] += int(np.sum(keep & outside))
    keep &= ~outside
    moved = keep & np.any(clipped != boxes, axis=1)
    report.repaired["box_clipped"] += int(np.sum(moved))

    score_ok = np.isfinite(scores)
    report.dropped["score_not_finite"] += int(np.sum(keep & ~score_ok))
    keep &= score_ok
    integral = np.issubdtype(labels_in.dtype, np.integer) or (
        np.issubdtype(labels_in.dtype, np.floating)
        and bool(np.all(np.isfinite(labels_in)))
        and bool(np.all(labels_in == np.round(labels_in)))
    )
    labels = labels_in.astype(np.int64) if integral else np.full(n, -1, np.int64)
    known = np.isin(labels, _VALID_LABELS)
    report.dropped["label_unknown"] += int(np.sum(keep & ~known))
    keep &= known
    out_scores = scores
    with np.errstate(invalid="ignore"):
        off = keep & ((scores < 0.0) | (scores > 1.0))
    if off.any():
        report.repaired["score_clipped"] += int(np.sum(off))
        out_scores = np.clip(scores, 0.0, 1.0)

    rows = np.flatnonzero(keep)
    out3d = boxes3d[rows].copy() if len(rows) else np.zeros((0, 7))
    for k in range(len(rows)):
        b = out3d[k]
        nan = np.isnan(b)
        if nan.all():
            continue  # no 3D box
        if not np.all(np.isfinite(b)):
            report.dropped["box3d_not_finite"] += 1
            out3d[k] = np.nan
        elif not np.all(b[3:6] > 0):
            report.dropped["box3d_non_positive_size"] += 1
            out3d[k] = np.nan

    out_masks: npt.NDArray[np.bool_] = np.zeros((0, 0, 0), dtype=bool)
    if masks is not None:
        out_masks = np.zeros((len(rows), height, width), dtype=bool)
        for k, r in enumerate(rows):
            m = masks[r]
            if m is None:
                continue
            m = np.asarray(m)
            if m.shape != (height, width):
                report.dropped["mask_wrong_size"] += 1
                continue
            m = m.astype(bool, copy=False)
            total = int(np.count_nonzero(m))
            if total == 0:
                report.dropped["mask_empty"] += 1
                continue
            u0, v0, u1, v1 = _pixel_box(clipped[r], width, height)
            inside = int(np.count_nonzero(m[v0:v1, u0:u1]))
            if inside == 0:
                report.dropped["mask_outside_box"] += 1
                continue
            if inside < total:
                report.repaired["mask_cropped"] += 1
            out_masks[k, v0:v1, u0:u1] = m[v0:v1, u0:u1]

    detections = Detections(
        boxes=clipped[rows],
        scores=out_scores[rows],
        labels=labels[rows].astype(np.int32),
        masks=out_masks,
        boxes3d=out3d,
    )
    return detections, report


def raw_from_detections(detections: Detections) -> RawDetections:
    """The :class:`RawDetections` of valid detections (a mask-less row stays mask-less)."""
    masks: list[npt.NDArray[np.generic] | None] | None = None
    if detections.masks.size:
        m = detections.masks
        if m.ndim == 2:  # an instance map: k + 1 marks detection k
            masks = [np.asarray(m == k + 1) for k in range(len(detections))]
        else:
            masks = [mk if mk.any() else None for mk in m]
    return RawDetections(
        detections.boxes, detections.scores, detections.labels, masks, detections.boxes3d
    )
