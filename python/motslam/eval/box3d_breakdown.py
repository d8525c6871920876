"""How good the 3D boxes of a run's 2D-matched rows are: the share passing the 3D IoU threshold,
by where the row's pose came from and by range, beside the raw 3D detection of the same row.

A row the 2D evaluation matches but whose 3D box misses counts twice in 3D MOTA (a miss and a
false positive), so this is the gap between a run's 2D and 3D MOTA. Each counted ground-truth
object of the class (as :mod:`motslam.eval.miss_breakdown` counts them: occluded at most level
2, not truncated) matched by a reported row (Hungarian on 2D IoU, pairs under the threshold
forbidden) adds one row here with:

- its pose source (``StepResult.objects[k].pose_source``: ``detection``, ``points``,
  ``optimized``, ...);
- its range: the ground truth's ground distance from the camera;
- whether the reported 3D box and the raw input detection's pass the 3D IoU threshold;
- their centres' errors along the viewing ray, where monocular boxes err most.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from motslam.eval.iou import iou_2d, iou_3d
from motslam.eval.miss_breakdown import counted_ground_truth, matched_pairs

if TYPE_CHECKING:
    from motslam.data import TrackingLabels

FloatArray = npt.NDArray[np.float64]

#: Upper edges (m) of the range buckets; the last bucket is open.
RANGE_EDGES = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0)


@dataclass
class ReportedBoxes:
    """The rows a run reported in one frame, in the camera frame of that frame.

    Attributes:
        boxes: (R, 4) x1 y1 x2 y2 of the rows.
        boxes3d: (R, 7) KITTI ``[x, y, z, h, w, l, ry]`` of the rows; a NaN row has no 3D box.
        raw3d: (R, 7) the same of each row's input detection in the frame (NaN: none).
        sources: (R,) each row's pose source.
    """

    boxes: FloatArray
    boxes3d: FloatArray
    raw3d: FloatArray
    sources: list[str]


@dataclass
class Box3dBreakdown:
    """Per 2D-matched row: pose source, range (m), pass flags and errors along the ray (m)."""

    sources: list[str] = field(default_factory=list)
    ranges: list[float] = field(default_factory=list)
    passed: list[bool] = field(default_factory=list)
    raw_passed: list[float] = field(default_factory=list)  # NaN: the row had no raw 3D box
    along: list[float] = field(default_factory=list)
    raw_along: list[float] = field(default_factory=list)

    def add(self, other: Box3dBreakdown) -> None:
        """Pool another run's rows into this one."""
        for name in ("sources", "ranges", "passed", "raw_passed", "along", "raw_along"):
            getattr(self, name).extend(getattr(other, name))

    def table(self) -> str:
        """Markdown tables by pose source and by range bucket: rows, the share of the reported
        and of the raw boxes passing, and the median absolute error along the ray of each."""
        src = np.asarray(self.sources, dtype=object)
        rng = np.asarray(self.ranges, dtype=np.float64)
        buckets = np.searchsorted(np.asarray(RANGE_EDGES), rng, side="right")
        names = range_buckets()
        head = (
            "| rows | 3D IoU pass, reported | raw detection | "
            "median abs. error along the ray, reported / raw (m) |"
        )
        lines = [f"| pose source {head}", "|---|---|---|---|---|"]
        for s in sorted(set(self.sources)):
            lines.append(self._line(s, src == s))
        lines.append(self._line("all", np.ones(len(self.sources), bool)))
        lines += ["", f"| range (m) {head}", "|---|---|---|---|---|"]
        for b, name in enumerate(names):
            if (buckets == b).any():
                lines.append(self._line(name, buckets == b))
        return "\n".join(lines)

    def _line(self, name: str, sel: npt.NDArray[np.bool_]) -> str:
        n = int(sel.sum())
        if n == 0:
            return f"| {name} | 0 | | | |"
        passed = float(np.mean(np.asarray(self.passed)[sel]))
        raw = np.asarray(self.raw_passed, dtype=np.float64)[sel]
        raw_text = f"{np.nanmean(raw):.3f}" if np.isfinite(raw).any() else "-"
        along = np.nanmedian(np.abs(np.asarray(self.along, dtype=np.float64)[sel]))
        raw_along = np.abs(np.asarray(self.raw_along, dtype=np.float64)[sel])
        raw_along_text = f"{np.nanmedian(raw_along):.2f}" if np.isfinite(raw_along).any() else "-"
        return f"| {name} | {n} | {passed:.3f} | {raw_text} | {along:.2f} / {raw_along_text} |"


def range_buckets() -> list[str]:
    """Names of the range buckets: ``0-10``, ..., ``>= 60``."""
    edges = (0.0, *RANGE_EDGES)
    out = [f"{lo:g}-{hi:g}" for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
    return [*out, f">= {RANGE_EDGES[-1]:g}"]


def box3d_breakdown(
    gt: TrackingLabels,
    reported: Mapping[int, ReportedBoxes],
    class_name: str = "Car",
    iou_2d_threshold: float = 0.5,
    iou_3d_threshold: float = 0.25,
    frames: Iterable[int] | None = None,
) -> Box3dBreakdown:
    """The rows of ``class_name`` in ``frames`` (default: every frame of ``reported``), as the
    module docstring says. ``reported`` holds that class's rows only."""
    out = Box3dBreakdown()
    for f in sorted(reported) if frames is None else frames:
        r = reported[f]
        g, counted = counted_ground_truth(gt, f, class_name)
        g3 = np.column_stack([g.location, g.dims, g.ry]).astype(np.float64)
        for k, j in matched_pairs(iou_2d(g.bbox, r.boxes), iou_2d_threshold):
            if not counted[k]:
                continue
            truth = g3[k]
            out.sources.append(r.sources[j])
            out.ranges.append(float(np.hypot(truth[0], truth[2])))
            out.passed.append(_passes(truth, r.boxes3d[j], iou_3d_threshold) is True)
            raw = _passes(truth, r.raw3d[j], iou_3d_threshold)
            out.raw_passed.append(float("nan") if raw is None else float(raw))
            out.along.append(_along_ray_error(truth, r.boxes3d[j]))
            out.raw_along.append(_along_ray_error(truth, r.raw3d[j]))
    return out


def _passes(truth: FloatArray, box: FloatArray, threshold: float) -> bool | None:
    if not np.all(np.isfinite(box)):
        return None
    return bool(iou_3d(truth[None], box[None])[0, 0] >= threshold)


def _along_ray_error(truth: FloatArray, box: FloatArray) -> float:
    """The error (m) of the box's geometric centre along the ray to the true centre."""
    if not np.all(np.isfinite(box)):
        return float("nan")
    t = truth[:3] - np.array([0.0, truth[3] / 2.0, 0.0])
    c = box[:3] - np.array([0.0, box[3] / 2.0, 0.0])
    return float((c - t) @ (t / np.linalg.norm(t)))
