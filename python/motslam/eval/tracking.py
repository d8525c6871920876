"""CLEAR MOT metrics of object tracks (MOTA, MOTP, ID switches, FP, FN) with motmetrics.

What is followed: the KITTI tracking benchmark's preprocessing as TrackEval's ``Kitti2DBox``
implements it (the devkit ``evaluate_tracking.py`` rules), then standard CLEAR MOT accumulation
by ``motmetrics.MOTAccumulator``. For one evaluated class, in every frame:

1. Ground truth of the class and of its *distractor* class (``Van`` for ``Car``,
   ``Person_sitting`` for ``Pedestrian``) are collected; hypotheses of the class only.
2. Hypotheses and those ground-truth boxes are matched by the Hungarian algorithm on IoU
   (pairs below the threshold cannot match). A hypothesis matched to a distractor, or to a
   ground-truth box with occlusion > 2 or truncation > 0 (KITTI tracking truncation is the
   integer 0/1/2), is removed: it counts neither as a true nor a false positive.
3. Unmatched hypotheses whose 2D box is at most 25 px high, or lies more than 50 % (of its own
   area) inside a ``DontCare`` region, are removed.
4. Distractor, occluded and truncated ground truth is removed; the rest must be tracked.

The remaining boxes go to ``MOTAccumulator.update`` with distances ``1 - IoU``, NaN where the IoU
is below the threshold, so matching keeps previous correspondences as CLEAR MOT defines. In
``"3d"`` mode the IoU is the rotated 3D IoU of :func:`motslam.eval.iou.iou_3d`; steps 3 and 4 use
the 2D boxes as in 2D mode (a hypothesis without a 2D box is never removed by step 3).

MOTP is reported as the mean IoU of the matched pairs (``motp_iou``, 1 for perfect boxes, the
convention of the paper's 0.8362 and of the KITTI devkit); ``motp_distance`` is motmetrics' own
value, the mean ``1 - IoU``. MOTA is ``1 - (FN + FP + IDSW) / GT``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import motmetrics as mm
import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.optimize import linear_sum_assignment

from motslam.eval.iou import ioa_2d, iou_2d, iou_3d

if TYPE_CHECKING:
    from motslam.data import TrackingLabels

#: Ground-truth classes whose matches are neither counted nor penalised (KITTI devkit).
DISTRACTORS: dict[str, tuple[str, ...]] = {"Car": ("Van",), "Pedestrian": ("Person_sitting",)}
#: Default IoU threshold of a true positive per mode (docs/design.md section 5).
DEFAULT_IOU: dict[str, float] = {"2d": 0.5, "3d": 0.25}
#: KITTI tracking devkit filters.
MAX_OCCLUSION = 2
MAX_TRUNCATION = 0
MIN_HEIGHT_PX = 25.0
DONTCARE_IOA = 0.5

_METRICS = [
    "num_frames",
    "num_objects",
    "num_predictions",
    "num_matches",
    "num_detections",
    "num_false_positives",
    "num_misses",
    "num_switches",
    "num_fragmentations",
    "num_unique_objects",
    "mostly_tracked",
    "partially_tracked",
    "mostly_lost",
    "mota",
    "motp",
    "precision",
    "recall",
    "idf1",
]


def _check_mode(mode: str, iou_threshold: float | None) -> float:
    if mode not in DEFAULT_IOU:
        raise ValueError(f"mode must be '2d' or '3d', got {mode!r}")
    thr = DEFAULT_IOU[mode] if iou_threshold is None else float(iou_threshold)
    if not 0.0 < thr <= 1.0:
        raise ValueError(f"iou_threshold must lie in (0, 1], got {iou_threshold}")
    return thr


def _similarity(gt: TrackingLabels, hyp: TrackingLabels, mode: str) -> npt.NDArray[np.float64]:
    if mode == "2d":
        return iou_2d(gt.bbox, hyp.bbox)
    return iou_3d(gt.boxes3d, hyp.boxes3d)


def _accumulate(
    gt: TrackingLabels, hyp: TrackingLabels, class_name: str, mode: str, thr: float
) -> tuple[mm.MOTAccumulator, dict[str, int]]:
    acc = mm.MOTAccumulator(auto_id=False)
    distractors = DISTRACTORS.get(class_name, ())
    gt_frames = np.asarray(gt.frame, dtype=np.int64)
    hyp_frames = np.asarray(hyp.frame, dtype=np.int64)
    gt_keep_class = np.isin(gt.type, (class_name, *distractors))
    gt_dontcare = gt.type == "DontCare"
    hyp_class = hyp.type == class_name
    counts = {"ignored_hypotheses": 0, "ignored_gt": 0}
    for f in np.union1d(gt_frames, hyp_frames):
        g = gt.select((gt_frames == f) & gt_keep_class)
        dc = gt.bbox[(gt_frames == f) & gt_dontcare]
        h = hyp.select((hyp_frames == f) & hyp_class)
        for name, lab in (("gt", g), ("hyp", h)):
            if len(np.unique(lab.track_id)) != len(lab):
                raise ValueError(
                    f"{name}: track ids must be unique within a frame; frame {int(f)} repeats "
                    f"one among {sorted(lab.track_id.tolist())}"
                )
        sim = _similarity(g, h, mode)
        g_ignored = (
            (g.type != class_name)
            | (np.asarray(g.occluded) > MAX_OCCLUSION)
            | (np.asarray(g.truncated) > MAX_TRUNCATION)
        )
        remove = np.zeros(len(h), dtype=bool)
        matched = np.zeros(len(h), dtype=bool)
        if len(g) and len(h):
            score = np.where(sim >= thr, sim, 0.0)
            rows, cols = linear_sum_assignment(-score)
            ok = score[rows, cols] > 0
            rows, cols = rows[ok], cols[ok]
            matched[cols] = True
            remove[cols[g_ignored[rows]]] = True
        heights = h.bbox[:, 3] - h.bbox[:, 1]
        too_small = heights <= MIN_HEIGHT_PX  # False for NaN boxes
        in_dontcare = (
            np.any(ioa_2d(h.bbox, dc) > DONTCARE_IOA, axis=1) if len(dc) else np.zeros(len(h), bool)
        )
        remove |= ~matched & (too_small | in_dontcare)
        counts["ignored_hypotheses"] += int(remove.sum())
        counts["ignored_gt"] += int(g_ignored.sum())
        keep_g = ~g_ignored
        keep_h = ~remove
        d = 1.0 - sim[np.ix_(keep_g, keep_h)]
        d[sim[np.ix_(keep_g, keep_h)] < thr] = np.nan
        acc.update(
            np.asarray(g.track_id)[keep_g].tolist(),
            np.asarray(h.track_id)[keep_h].tolist(),
            d,
            frameid=int(f),
        )
    return acc, counts


def _row_to_dict(row: pd.Series, counts: Mapping[str, int]) -> dict[str, Any]:
    def num(key: str) -> float:
        v = float(row[key])
        return v

    out: dict[str, Any] = {
        "mota": num("mota"),
        "motp_iou": 1.0 - num("motp") if num("num_detections") > 0 else float("nan"),
        "motp_distance": num("motp"),
        "id_switches": int(row["num_switches"]),
        "fp": int(row["num_false_positives"]),
        "fn": int(row["num_misses"]),
        "tp": int(row["num_detections"]),
        "num_gt": int(row["num_objects"]),
        "num_hypotheses": int(row["num_predictions"]),
        "fragmentations": int(row["num_fragmentations"]),
        "num_gt_tracks": int(row["num_unique_objects"]),
        "mostly_tracked": int(row["mostly_tracked"]),
        "partially_tracked": int(row["partially_tracked"]),
        "mostly_lost": int(row["mostly_lost"]),
        "precision": num("precision"),
        "recall": num("recall"),
        "idf1": num("idf1"),
        "num_frames": int(row["num_frames"]),
    }
    out.update({k: int(v) for k, v in counts.items()})
    return out


def clear_mot_sequences(
    sequences: Mapping[str, tuple[TrackingLabels, TrackingLabels]],
    mode: str = "2d",
    iou_threshold: float | None = None,
    class_name: str = "Car",
) -> dict[str, Any]:
    """CLEAR MOT per sequence and over all sequences together.

    Args:
        sequences: sequence name -> ``(gt, hyp)`` labels (KITTI tracking, camera frame).
        mode: ``"2d"`` (image boxes) or ``"3d"`` (rotated 3D boxes).
        iou_threshold: IoU of a true positive; default 0.5 in 2D, 0.25 in 3D.
        class_name: the KITTI class evaluated (``Car``, ``Pedestrian``, ``Cyclist``, ...).

    Returns:
        ``{"sequences": {name: metrics}, "overall": metrics, "mode", "iou_threshold",
        "class"}``; each metrics dict as :func:`clear_mot` returns it. The overall figures are
        motmetrics' sums over the sequences (MOTP weighted by matches).
    """
    thr = _check_mode(mode, iou_threshold)
    if not sequences:
        raise ValueError("sequences must name at least one (gt, hyp) pair")
    names = list(sequences)
    accs = []
    all_counts = []
    for name in names:
        gt, hyp = sequences[name]
        acc, counts = _accumulate(gt, hyp, class_name, mode, thr)
        accs.append(acc)
        all_counts.append(counts)
    mh = mm.metrics.create()
    summary = mh.compute_many(accs, metrics=_METRICS, names=names, generate_overall=True)
    total = {k: sum(c[k] for c in all_counts) for k in all_counts[0]}
    per_seq = {
        name: _row_to_dict(summary.loc[name], counts)
        for name, counts in zip(names, all_counts, strict=True)
    }
    overall = _row_to_dict(summary.loc["OVERALL"], total)
    # motmetrics weights each sequence's MOTP by its matches, but a sequence without any
    # match has MOTP NaN and turns the weighted sum into NaN: sum the distances ourselves
    tp = sum(m["tp"] for m in per_seq.values())
    if tp > 0:
        dist = sum(m["motp_distance"] * m["tp"] for m in per_seq.values() if m["tp"] > 0)
        overall["motp_distance"] = dist / tp
        overall["motp_iou"] = 1.0 - dist / tp
    return {
        "class": class_name,
        "mode": mode,
        "iou_threshold": thr,
        "motp_convention": "mean IoU of matched pairs (motp_iou); motp_distance = 1 - motp_iou",
        "sequences": per_seq,
        "overall": overall,
    }


def clear_mot(
    gt: TrackingLabels,
    hyp: TrackingLabels,
    mode: str = "2d",
    iou_threshold: float | None = None,
    class_name: str = "Car",
) -> dict[str, Any]:
    """CLEAR MOT metrics of one sequence's tracks against its ground truth.

    Args:
        gt: ground-truth KITTI tracking labels (with ``DontCare`` rows).
        hyp: tracker output as KITTI tracking labels; ``track_id`` identifies a track.
        mode: ``"2d"`` (image boxes) or ``"3d"`` (rotated 3D boxes).
        iou_threshold: IoU of a true positive; default 0.5 in 2D, 0.25 in 3D.
        class_name: the KITTI class evaluated.

    Returns:
        ``mota``, ``motp_iou`` (mean IoU of matches), ``motp_distance`` (mean 1 - IoU),
        ``id_switches``, ``fp``, ``fn``, ``tp``, ``num_gt``, ``num_hypotheses``,
        ``fragmentations``, track counts (``num_gt_tracks``, ``mostly_tracked``,
        ``partially_tracked``, ``mostly_lost``), ``precision``, ``recall``, ``idf1``,
        ``num_frames``, ``ignored_hypotheses`` and ``ignored_gt`` (removed by the KITTI rules),
        plus ``class``, ``mode`` and ``iou_threshold``.
    """
    res = clear_mot_sequences({"seq": (gt, hyp)}, mode, iou_threshold, class_name)
    out = dict(res["sequences"]["seq"])
    out.update({"class": class_name, "mode": mode, "iou_threshold": res["iou_threshold"]})
    return out
