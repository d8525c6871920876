"""Where a run's missed ground truth comes from: the detector, the score filter, the class, an
unconfirmed track, or a reported box too far off.

Every ground-truth object of the class that the KITTI rules count (not a distractor, occluded
at most level 2, not truncated) and that no reported row matches in its frame (Hungarian on 2D
IoU, pairs under the threshold forbidden) is given the first cause that applies, walking the
pipeline from the detector on:

=====================  ========================================================================
``no detection``       no input detection of any score overlaps it at the IoU threshold
``score filter``       the best-scoring such detection is under the engine's score threshold
``class``              it passed the threshold with another class
``unconfirmed``        it reached a track that was not confirmed yet (``Config.report_tentative
                       _objects`` on shows these tracks; the reported rows are the confirmed)
``not reported``       no track took the detection (the engine dropped it)
``box``                a confirmed track reported it, but its box is off or another object took
                       the row in the matching
=====================  ========================================================================

The causes are counted per box-height bucket too, since detectors and box noise depend on it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

from motslam.eval.iou import iou_2d
from motslam.eval.tracking import MAX_OCCLUSION, MAX_TRUNCATION

if TYPE_CHECKING:
    from motslam.data import TrackingLabels

FloatArray = npt.NDArray[np.float64]

CAUSES = ("no detection", "score filter", "class", "unconfirmed", "not reported", "box")
#: Upper edges (px) of the box-height buckets; the last bucket is open.
HEIGHT_EDGES = (25.0, 40.0)


@dataclass
class FrameTrace:
    """What one frame fed the engine and what the engine made of it.

    Attributes:
        boxes, scores, labels: the input detections (D, 4) x1 y1 x2 y2, (D,), (D,) class ids.
        object_detection: per track the engine reported in the frame (tentative ones included),
            the input detection index it was matched to.
        object_confirmed: per such track, whether it was confirmed.
        reported: the (R, 4) boxes of the rows the run reported in the frame.
    """

    boxes: FloatArray
    scores: FloatArray
    labels: npt.NDArray[np.int64]
    object_detection: list[int] = field(default_factory=list)
    object_confirmed: list[bool] = field(default_factory=list)
    reported: FloatArray = field(default_factory=lambda: np.zeros((0, 4)))


@dataclass
class MissBreakdown:
    """Counted ground truth: ``matched`` + the misses per cause (and per height bucket)."""

    counted: int = 0
    matched: int = 0
    causes: Counter[str] = field(default_factory=Counter)
    by_height: Counter[tuple[str, str]] = field(default_factory=Counter)

    def add(self, other: MissBreakdown) -> None:
        """Pool another run's counts into this one."""
        self.counted += other.counted
        self.matched += other.matched
        self.causes.update(other.causes)
        self.by_height.update(other.by_height)

    def table(self) -> str:
        """A markdown table: cause, misses, share of the misses, then per height bucket."""
        buckets = height_buckets()
        misses = self.counted - self.matched
        lines = [
            f"| cause | misses | share | {' | '.join(buckets)} |",
            "|---|---|---|" + "---|" * len(buckets),
        ]
        for cause in CAUSES:
            n = self.causes[cause]
            share = n / misses if misses else 0.0
            per = " | ".join(str(self.by_height[(cause, b)]) for b in buckets)
            lines.append(f"| {cause} | {n} | {share:.1%} | {per} |")
        lines.append(f"| (matched of {self.counted} counted) | {self.matched} | | |")
        return "\n".join(lines)


def height_buckets() -> list[str]:
    """Names of the height buckets of :data:`HEIGHT_EDGES`."""
    lows = (0.0, *HEIGHT_EDGES)
    names = [f"{lo:g}-{hi:g} px" for lo, hi in zip(lows, HEIGHT_EDGES, strict=False)]
    return [*names, f">= {HEIGHT_EDGES[-1]:g} px"]


def _bucket(height: float) -> str:
    names = height_buckets()
    for edge, name in zip(HEIGHT_EDGES, names, strict=False):
        if height < edge:
            return name
    return names[-1]


def matched_pairs(iou: FloatArray, thr: float) -> list[tuple[int, int]]:
    """The (ground truth, row) pairs of the Hungarian matching on ``iou`` (G, R) with the
    pairs under ``thr`` forbidden."""
    if iou.size == 0:
        return []
    rows, cols = linear_sum_assignment(-np.where(iou >= thr, iou, 0.0))
    return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if iou[r, c] >= thr]


def counted_ground_truth(
    gt: TrackingLabels, frame: int, class_name: str
) -> tuple[TrackingLabels, npt.NDArray[np.bool_]]:
    """The ground truth of ``class_name`` in ``frame`` and which of it the KITTI rules count
    (occluded at most MAX_OCCLUSION, truncated at most MAX_TRUNCATION)."""
    g = gt.select((np.asarray(gt.frame) == frame) & (gt.type == class_name) & (gt.track_id >= 0))
    counted = (np.asarray(g.occluded) <= MAX_OCCLUSION) & (
        np.asarray(g.truncated) <= MAX_TRUNCATION
    )
    return g, counted


def _matched(iou: FloatArray, thr: float) -> npt.NDArray[np.bool_]:
    out = np.zeros(iou.shape[0], bool)
    for r, _ in matched_pairs(iou, thr):
        out[r] = True
    return out


def miss_breakdown(
    gt: TrackingLabels,
    traces: Mapping[int, FrameTrace],
    class_id: int,
    class_name: str = "Car",
    min_score: float = 0.9,
    iou_threshold: float = 0.5,
    frames: Iterable[int] | None = None,
) -> MissBreakdown:
    """Count the misses of ``class_name`` (KITTI class id ``class_id``) in ``frames``
    (default: every traced frame) by cause, as the module docstring says."""
    out = MissBreakdown()
    for f in sorted(traces) if frames is None else frames:
        t = traces[f]
        g, counted = counted_ground_truth(gt, f, class_name)
        matched = _matched(iou_2d(g.bbox, t.reported), iou_threshold)
        det_iou = iou_2d(g.bbox, t.boxes)
        for k in np.flatnonzero(counted):
            out.counted += 1
            if matched[k]:
                out.matched += 1
                continue
            cause = _cause(t, det_iou[k], class_id, min_score, iou_threshold)
            out.causes[cause] += 1
            out.by_height[(cause, _bucket(float(g.bbox[k, 3] - g.bbox[k, 1])))] += 1
    return out


def _cause(t: FrameTrace, iou: FloatArray, class_id: int, min_score: float, thr: float) -> str:
    over = np.flatnonzero(iou >= thr)
    if len(over) == 0:
        return "no detection"
    j = int(over[np.argmax(t.scores[over])])
    if t.scores[j] < min_score:
        return "score filter"
    if int(t.labels[j]) != class_id:
        return "class"
    tracked = [c for d, c in zip(t.object_detection, t.object_confirmed, strict=True) if d == j]
    if not tracked:
        return "not reported"
    return "box" if tracked[0] else "unconfirmed"
