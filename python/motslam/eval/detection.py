"""KITTI object-detection average precision (AP_2d, AP_bv, AP_3d) for Easy/Moderate/Hard.

Written here (no installed package computes it) to the rules of the KITTI object devkit
(``evaluate_object.cpp``), applied to KITTI tracking labels, every frame being one image:

* Difficulty: a ground-truth box counts for a level when its 2D box is more than
  ``MIN_HEIGHT`` = 40/25/25 px high, its occlusion is at most 0/1/2 and its truncation at most
  0.15/0.3/0.5 (Easy/Moderate/Hard). KITTI *tracking* labels store truncation as the integer
  0/1/2, so any truncated object fails every level. A box of the class that fails is ignored
  (a detection on it is neither a TP nor an FP); so is every box of the neighbouring class
  (``Van`` for ``Car``, ``Person_sitting`` for ``Pedestrian``). Detections lower than the
  level's minimum height (by their 2D box) are ignored too.
* Matching, per image and score threshold: every ground-truth box in turn takes the
  unassigned detection with the largest overlap above the IoU threshold (a non-ignored
  detection before an ignored one); unmatched valid ground truth is a FN, unmatched valid
  detections are FPs unless their 2D box lies more than the IoU threshold (intersection over
  the detection's area) inside a ``DontCare`` region (for every metric, as the C++ devkit does).
* Score thresholds: the scores of the true positives found by the devkit's first pass
  (each ground truth takes its highest-scoring overlapping detection), sampled at 41 recall
  positions 0, 1/40, ..., 1 by the devkit's ``getThresholds``; precision is made monotone
  (maximum to the right) and AP is the mean of the 40 values at recall 1/40 ... 1
  (``AP|R40``), in percent. ``sampling="exact"`` instead evaluates every distinct score and
  interpolates precision exactly at recall r = 1/40, ..., 1 (max precision at recall >= r).
  The two differ by up to about one recall position (2.5 AP): the devkit takes the threshold
  whose recall is *nearest* each position, even below it (so a detector whose recall tops
  out at 0.995 still scores the last position), and it under-reports AP when a class has
  fewer than 40 ground-truth boxes (it advances by at most one recall position per TP).

Overlaps: ``2d`` image-box IoU, ``bev`` rotated footprint IoU, ``3d`` rotated 3D IoU (see
:mod:`motslam.eval.iou`). A pair counts when its overlap is strictly above the threshold.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from motslam.eval.iou import ioa_2d, iou_2d, iou_3d, iou_bev

if TYPE_CHECKING:
    from motslam.data import TrackingLabels

DIFFICULTIES = ("easy", "moderate", "hard")
MIN_HEIGHT = (40.0, 25.0, 25.0)
MAX_OCCLUSION = (0, 1, 2)
MAX_TRUNCATION = (0.15, 0.3, 0.5)
#: Neighbouring classes of a class: their ground truth is ignored, not missed.
NEIGHBOURS: dict[str, tuple[str, ...]] = {"Car": ("Van",), "Pedestrian": ("Person_sitting",)}
N_SAMPLE_PTS = 41
METRICS = ("2d", "bev", "3d")
DEFAULT_IOU: dict[str, float] = {"2d": 0.5, "bev": 0.25, "3d": 0.25}

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass
class _Image:
    """One image's data for one class and difficulty."""

    overlaps: FloatArray  # (D, G) detection x ground truth
    ignored_gt: IntArray  # (G,) 0 must be found, 1 ignored (other classes are dropped before)
    ignored_det: IntArray  # (D,) 0 valid, 1 ignored (too small; other classes dropped)
    scores: FloatArray  # (D,)
    in_dontcare: npt.NDArray[np.bool_]  # (D,) 2D box inside a DontCare region


def _overlaps(gt: TrackingLabels, dets: TrackingLabels, metric: str) -> FloatArray:
    if metric == "2d":
        return iou_2d(dets.bbox, gt.bbox)
    if metric == "bev":
        return iou_bev(dets.boxes3d, gt.boxes3d)
    return iou_3d(dets.boxes3d, gt.boxes3d)


def _prepare(
    gt: TrackingLabels,
    dets: TrackingLabels,
    class_name: str,
    metric: str,
) -> list[tuple[FloatArray, TrackingLabels, TrackingLabels, FloatArray]]:
    """Per image: overlaps, relevant gt, relevant dets, DontCare boxes."""
    neighbours = NEIGHBOURS.get(class_name, ())
    gt_frames = np.asarray(gt.frame, dtype=np.int64)
    det_frames = np.asarray(dets.frame, dtype=np.int64)
    gt_rel = np.isin(gt.type, (class_name, *neighbours))
    gt_dc = gt.type == "DontCare"
    det_rel = dets.type == class_name
    out = []
    for f in np.union1d(gt_frames, det_frames):
        g = gt.select((gt_frames == f) & gt_rel)
        d = dets.select((det_frames == f) & det_rel)
        dc = np.asarray(gt.bbox[(gt_frames == f) & gt_dc], dtype=np.float64)
        out.append((_overlaps(g, d, metric), g, d, dc))
    return out


def _image_for_difficulty(
    overlaps: FloatArray,
    g: TrackingLabels,
    d: TrackingLabels,
    dc: FloatArray,
    class_name: str,
    level: int,
    thr: float,
) -> _Image:
    height_g = g.bbox[:, 3] - g.bbox[:, 1]
    fails = (
        (np.asarray(g.occluded) > MAX_OCCLUSION[level])
        | (np.asarray(g.truncated) > MAX_TRUNCATION[level])
        | (height_g <= MIN_HEIGHT[level])
    )
    same = g.type == class_name
    ignored_gt = np.where(same & ~fails, 0, 1).astype(np.int64)
    height_d = np.abs(d.bbox[:, 3] - d.bbox[:, 1])
    ignored_det = np.where(height_d < MIN_HEIGHT[level], 1, 0).astype(np.int64)
    if len(dc) and len(d):
        in_dc = np.any(ioa_2d(d.bbox, dc) > thr, axis=1)
    else:
        in_dc = np.zeros(len(d), dtype=bool)
    scores = np.asarray(d.score, dtype=np.float64)
    return _Image(overlaps, ignored_gt, ignored_det, scores, in_dc)


def _tp_scores(im: _Image, thr: float) -> list[float]:
    """The devkit's first pass: each ground truth takes its best-scoring detection."""
    assigned = np.zeros(len(im.scores), dtype=bool)
    out: list[float] = []
    for i in range(len(im.ignored_gt)):
        cand = (~assigned) & (im.overlaps[:, i] > thr)
        if not np.any(cand):
            continue
        j = int(np.flatnonzero(cand)[np.argmax(im.scores[cand])])
        assigned[j] = True
        if im.ignored_gt[i] == 0 and im.ignored_det[j] == 0:
            out.append(float(im.scores[j]))
    return out


def _stats_at(im: _Image, active: npt.NDArray[np.bool_], thr: float) -> tuple[int, int, int]:
    """The devkit's second pass at one threshold: (tp, fp, fn) of the active detections."""
    assigned = np.zeros(len(im.scores), dtype=bool)
    tp = fn = 0
    for i in range(len(im.ignored_gt)):
        cand = active & ~assigned & (im.overlaps[:, i] > thr)
        valid = cand & (im.ignored_det == 0)
        if np.any(valid):
            idx = np.flatnonzero(valid)
            j = int(idx[np.argmax(im.overlaps[idx, i])])
        elif np.any(cand):
            j = int(np.flatnonzero(cand)[0])
        else:
            if im.ignored_gt[i] == 0:
                fn += 1
            continue
        assigned[j] = True
        if im.ignored_gt[i] == 0 and im.ignored_det[j] == 0:
            tp += 1
    free = active & ~assigned & (im.ignored_det == 0)
    fp = int(np.sum(free & ~im.in_dontcare))
    return tp, fp, fn


def _accumulate(images: list[_Image], thresholds: FloatArray, thr: float) -> IntArray:
    """Summed (tp, fp, fn) at each score threshold; detections with score >= t are active."""
    pr = np.zeros((len(thresholds), 3), dtype=np.int64)
    for im in images:
        uniq = np.unique(im.scores)  # the image's distinct regimes, ascending
        regime = np.zeros((len(uniq) + 1, 3), dtype=np.int64)
        for k, s in enumerate(uniq):
            regime[k] = _stats_at(im, im.scores >= s, thr)
        regime[len(uniq)] = _stats_at(im, np.zeros(len(im.scores), bool), thr)
        # for threshold t the active set is {score >= t} = regime of the first uniq >= t
        pr += regime[np.searchsorted(uniq, thresholds, side="left")]
    return pr


def devkit_thresholds(scores: FloatArray, num_gt: int) -> FloatArray:
    """The devkit's ``getThresholds``: scores at (about) recall 0, 1/40, ..., 1.

    Entry ``k`` is the score whose recall (of the true positives' scores over ``num_gt``)
    lies nearest ``k / 40``, that recall being 1/40 added ``k`` times; AB3DMOT's tracking
    sweep (:mod:`motslam.eval.kitti_mot`) samples its score thresholds the same way.
    """
    v = np.sort(scores)[::-1]
    out: list[float] = []
    current = 0.0
    for i, s in enumerate(v):
        l_recall = (i + 1) / num_gt
        r_recall = (i + 2) / num_gt if i < len(v) - 1 else l_recall
        if (r_recall - current) < (current - l_recall) and i < len(v) - 1:
            continue
        out.append(float(s))
        current += 1.0 / (N_SAMPLE_PTS - 1.0)
    return np.asarray(out, dtype=np.float64)


def _ap_devkit(images: list[_Image], num_gt: int, thr: float) -> tuple[float, FloatArray]:
    scores = np.asarray([s for im in images for s in _tp_scores(im, thr)], dtype=np.float64)
    thresholds = devkit_thresholds(scores, num_gt)
    precision = np.zeros(N_SAMPLE_PTS)
    if len(thresholds):
        pr = _accumulate(images, thresholds, thr)
        tp, fp = pr[:, 0].astype(np.float64), pr[:, 1].astype(np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            prec = np.where(tp + fp > 0, tp / (tp + fp), 0.0)
        n = min(len(prec), N_SAMPLE_PTS)
        precision[:n] = prec[:n]
        precision = np.maximum.accumulate(precision[::-1])[::-1]
    return float(precision[1:].sum() / (N_SAMPLE_PTS - 1) * 100.0), precision


def _ap_exact(images: list[_Image], num_gt: int, thr: float) -> tuple[float, FloatArray]:
    all_scores = np.unique(np.concatenate([im.scores[im.ignored_det >= 0] for im in images]))
    precision = np.zeros(N_SAMPLE_PTS)
    if len(all_scores):
        pr = _accumulate(images, all_scores, thr).astype(np.float64)
        tp, fp = pr[:, 0], pr[:, 1]
        recall = tp / num_gt
        with np.errstate(invalid="ignore", divide="ignore"):
            prec = np.where(tp + fp > 0, tp / (tp + fp), 0.0)
        for k in range(N_SAMPLE_PTS):
            reach = recall >= k / (N_SAMPLE_PTS - 1) - 1e-12
            precision[k] = prec[reach].max() if np.any(reach) else 0.0
    return float(precision[1:].sum() / (N_SAMPLE_PTS - 1) * 100.0), precision


def _as_list(x: TrackingLabels | Sequence[TrackingLabels]) -> list[TrackingLabels]:
    if isinstance(x, (list, tuple)):
        return list(x)
    return [x]  # type: ignore[list-item]


def kitti_ap(
    gt: TrackingLabels | Sequence[TrackingLabels],
    dets: TrackingLabels | Sequence[TrackingLabels],
    class_name: str,
    metric: str = "bev",
    iou_threshold: float | None = None,
    sampling: str = "devkit",
) -> dict[str, Any]:
    """KITTI AP|R40 of detections (or tracks with scores) for Easy, Moderate and Hard.

    Args:
        gt: ground-truth labels of one sequence, or a list of sequences; each frame of each
            sequence is one image. ``DontCare`` rows mark regions.
        dets: detections with ``score`` (same number of sequences as ``gt``); ``bbox`` is
            needed for difficulty and DontCare tests, ``boxes3d`` for ``bev``/``3d``.
        class_name: the KITTI class evaluated (``Car``, ``Pedestrian``, ``Cyclist``).
        metric: ``"2d"``, ``"bev"`` or ``"3d"``.
        iou_threshold: minimum overlap (strictly above counts); default 0.25 for ``bev``/``3d``
            (the paper's setting) and 0.5 for ``2d``.
        sampling: ``"devkit"`` (the devkit's score sampling) or ``"exact"`` (see the module).

    Returns:
        ``{"easy", "moderate", "hard"}`` AP in percent, ``num_gt`` per level (boxes that must be
        found), ``precision`` per level (41 interpolated values at recall 0, 1/40, ..., 1), and
        ``class``, ``metric``, ``iou_threshold``, ``sampling``. A level without ground truth
        has AP NaN.
    """
    if metric not in METRICS:
        raise ValueError(f"metric must be one of {METRICS}, got {metric!r}")
    if sampling not in ("devkit", "exact"):
        raise ValueError(f"sampling must be 'devkit' or 'exact', got {sampling!r}")
    thr = DEFAULT_IOU[metric] if iou_threshold is None else float(iou_threshold)
    if not 0.0 < thr < 1.0:
        raise ValueError(f"iou_threshold must lie in (0, 1), got {iou_threshold}")
    gts, dts = _as_list(gt), _as_list(dets)
    if len(gts) != len(dts):
        raise ValueError(f"gt and dets must list as many sequences: {len(gts)} != {len(dts)}")
    for d in dts:
        if len(d) and not np.all(np.isfinite(np.asarray(d.score, dtype=np.float64))):
            raise ValueError("dets must carry a finite score on every row")
    prepared = [
        p for g, d in zip(gts, dts, strict=True) for p in _prepare(g, d, class_name, metric)
    ]
    result: dict[str, Any] = {
        "class": class_name,
        "metric": metric,
        "iou_threshold": thr,
        "sampling": sampling,
        "num_gt": {},
        "precision": {},
    }
    for level, name in enumerate(DIFFICULTIES):
        images = [
            _image_for_difficulty(o, g, d, dc, class_name, level, thr) for o, g, d, dc in prepared
        ]
        num_gt = int(sum(int(np.sum(im.ignored_gt == 0)) for im in images))
        result["num_gt"][name] = num_gt
        if num_gt == 0:
            result[name] = float("nan")
            result["precision"][name] = [float("nan")] * N_SAMPLE_PTS
            continue
        fn = _ap_devkit if sampling == "devkit" else _ap_exact
        ap, precision = fn(images, num_gt, thr)
        result[name] = ap
        result["precision"][name] = precision.tolist()
    return result
