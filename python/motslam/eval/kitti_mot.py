"""KITTI tracking evaluation counted as AB3DMOT's evaluator counts it, with its score sweep.

AB3DMOT's ``scripts/KITTI/evaluate.py`` extends the KITTI devkit's ``evaluate_tracking.py``
with 3D IoU and a sweep over track scores; its figures are the ones the 3D MOT field quotes.
This module computes the same figures (written here from the rules, checked against AB3DMOT's
own output on KITTI 0000-0010 in ``tests/python/test_eval_kitti_mot.py``). For one class, in
every frame:

1. Ground truth of the class and of its distractor class (``Van`` for ``Car``,
   ``Person_sitting`` for ``Pedestrian``, :data:`motslam.eval.tracking.DISTRACTORS`) is
   matched to the hypotheses of those types by the Hungarian algorithm on ``1 - IoU``, pairs
   with IoU under the threshold being forbidden: the assignment has the most pairs possible,
   and among those the largest summed IoU. There is no preference for last frame's pairs.
2. A ground-truth box is *ignored* when it is a distractor, occluded beyond level 2 or
   truncated at all (KITTI tracking's integer truncation > 0): matched it is an ignored true
   positive, unmatched an ignored miss; neither counts. There is no height rule on ground truth.
3. An unmatched hypothesis is dropped when it is of the distractor type, at most 25 px high
   (its 2D box, in 3D mode too) or more than half of its 2D box lies in one ``DontCare``
   region; every other unmatched hypothesis is a false positive.
4. FN = unmatched, not ignored ground truth; ``num_gt`` = ground truth not ignored;
   MOTA = 1 - (FN + FP + IDS) / num_gt; MOTP = mean IoU of *all* matched pairs, those on
   ignored ground truth included (so is ``tp``, as the reference prints it).
5. ID switches and fragmentations are counted per ground-truth object over its appearances,
   skipping ignored ones: a switch is a change of matched track between two consecutive
   appearances that are both matched and not ignored (an object missed in between does not
   switch); mostly tracked / lost take more than 80 % / less than 20 % of its counted frames.

How this differs from :func:`motslam.eval.tracking.clear_mot` (motmetrics' CLEAR MOT after
TrackEval's KITTI preprocessing): there the ignore step pairs by the largest summed IoU, which
can pair fewer and so drop other hypotheses; the remaining boxes are re-matched keeping last
frame's correspondences; an object re-found by another track after a gap is a switch; MOTP
leaves out the pairs on ignored ground truth; and only hypotheses of the evaluated class are
read (a ``Van`` hypothesis is neither matched nor dropped). On AB3DMOT's tracks of KITTI
0000-0010 the two agree on FP and FN and differ in the switches and MOTP
(docs/experiments.md).

The score sweep (:meth:`KittiMot.sweep`) is AB3DMOT's: a track's score is the mean of its
rows' scores over the sequence; the thresholds are the track scores of the all-tracks run's
matches taken at recall 1/40, 2/40, ... by the KITTI devkit's sampling
(:func:`motslam.eval.detection.devkit_thresholds`; that recall counts matches on ignored ground
truth, as the reference does); at each threshold ``t`` with sampled recall ``r`` the tracks
scoring at least ``t`` are evaluated, and sMOTA = clip(1 - (FN + FP + IDS - (1 - r) num_gt) /
(r num_gt), 0, 1). sAMOTA, AMOTA and AMOTP are the sums of sMOTA, MOTA and MOTP over the
thresholds divided by 40: recall positions a tracker never reaches count as 0. The best
threshold is the first with the highest MOTA above 0 (none: all tracks).

Boxes: ``"3d"`` uses :func:`motslam.eval.iou.iou_3d` (rows without a 3D box cannot match),
``"2d"`` :func:`motslam.eval.iou.iou_2d`. Frames are those where the ground truth or the
tracks have a row; rows with track id -1 (``DontCare`` regions aside) are skipped, as the
devkit skips them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

from motslam.eval.detection import N_SAMPLE_PTS, devkit_thresholds
from motslam.eval.iou import ioa_2d, iou_2d, iou_3d
from motslam.eval.tracking import (
    DEFAULT_IOU,
    DISTRACTORS,
    DONTCARE_IOA,
    MAX_OCCLUSION,
    MAX_TRUNCATION,
    MIN_HEIGHT_PX,
)

if TYPE_CHECKING:
    from motslam.data import TrackingLabels

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

#: Recall positions of the sweep (AB3DMOT: 41 sample points, the first at recall 0 dropped).
RECALL_POINTS = N_SAMPLE_PTS - 1
#: AB3DMOT's fixed operating point for Car (PointRCNN detections, scores summed over a
#: track's frames): tracks whose mean score is under it are dropped by its post-processing.
AB3DMOT_CAR_SCORE_CUT = 3.240738


@dataclass(frozen=True)
class _Frame:
    gt_ids: IntArray
    gt_ignored: BoolArray
    hyp_rows: IntArray  # rows of the sequence's hypotheses seen in this frame
    hyp_droppable: BoolArray  # distractor type, low, or in a DontCare region
    iou: FloatArray  # (n_gt, n_hyp)


@dataclass(frozen=True)
class _Sequence:
    frames: list[_Frame]
    track_id: IntArray  # per hypothesis row
    track_score: FloatArray  # per hypothesis row: its track's mean score (NaN if none)


def _check_unique(ids: IntArray, name: str, frame: int) -> None:
    if len(np.unique(ids)) != len(ids):
        raise ValueError(
            f"{name}: track ids must be unique within a frame; frame {frame} repeats one "
            f"among {sorted(ids.tolist())}"
        )


def _track_means(track_id: IntArray, score: FloatArray) -> FloatArray:
    """Each row's track mean score (the reference scores a track by it in every frame)."""
    if len(track_id) == 0:
        return np.zeros(0)
    ids, inverse = np.unique(track_id, return_inverse=True)
    sums = np.bincount(inverse, weights=score, minlength=len(ids))
    counts = np.bincount(inverse, minlength=len(ids))
    return np.asarray(sums / counts, dtype=np.float64)[inverse]


def _prepare(gt: TrackingLabels, hyp: TrackingLabels, class_name: str, mode: str) -> _Sequence:
    distractors = DISTRACTORS.get(class_name, ())
    types = (class_name, *distractors)
    # rows without a track id (-1) are no objects to the devkit, DontCare regions aside
    g_all = gt.select(np.isin(gt.type, types) & (gt.track_id >= 0))
    dc_all = gt.select(gt.type == "DontCare")
    h_all = hyp.select(np.isin(hyp.type, types) & (hyp.track_id >= 0))
    g_frames = np.asarray(g_all.frame, np.int64)
    dc_frames = np.asarray(dc_all.frame, np.int64)
    h_frames = np.asarray(h_all.frame, np.int64)
    h_has_3d = h_all.has_box3d
    frames = []
    for f in np.union1d(np.union1d(g_frames, dc_frames), h_frames):
        gi = np.flatnonzero(g_frames == f)
        hi = np.flatnonzero(h_frames == f)
        g = g_all.select(gi)
        h = h_all.select(hi)
        _check_unique(np.asarray(g.track_id), "gt", int(f))
        _check_unique(np.asarray(h.track_id), "hyp", int(f))
        if mode == "2d":
            iou = iou_2d(g.bbox, h.bbox)
        else:
            iou = iou_3d(g.boxes3d, h.boxes3d)
            iou[:, ~h_has_3d[hi]] = 0.0
        gt_ignored = (
            np.isin(g.type, distractors)
            | (np.asarray(g.occluded) > MAX_OCCLUSION)
            | (np.asarray(g.truncated) > MAX_TRUNCATION)
        )
        low = np.abs(h.bbox[:, 3] - h.bbox[:, 1]) <= MIN_HEIGHT_PX
        dc = dc_all.bbox[dc_frames == f]
        in_dc = (
            np.any(ioa_2d(h.bbox, dc) > DONTCARE_IOA, axis=1) if len(dc) else np.zeros(len(h), bool)
        )
        frames.append(
            _Frame(
                gt_ids=np.asarray(g.track_id, np.int64),
                gt_ignored=gt_ignored,
                hyp_rows=hi,
                hyp_droppable=np.isin(h.type, distractors) | low | in_dc,
                iou=iou,
            )
        )
    track_id = np.asarray(h_all.track_id, np.int64)
    return _Sequence(frames, track_id, _track_means(track_id, np.asarray(h_all.score, float)))


def _match(iou: FloatArray, thr: float) -> tuple[IntArray, IntArray]:
    """Most pairs with IoU >= thr, then the largest summed IoU (the reference's Munkres on
    ``1 - IoU`` with a prohibitive cost for the forbidden pairs)."""
    allowed = (1.0 - iou) <= (1.0 - thr)  # the reference's gate, to the last bit
    rows = np.flatnonzero(allowed.any(axis=1))
    cols = np.flatnonzero(allowed.any(axis=0))
    if len(rows) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    sub_ok = allowed[np.ix_(rows, cols)]
    # any cost above the largest possible summed cost of allowed pairs makes a forbidden pair
    # worth less than every allowed one, so the count of pairs comes first
    forbidden = float(min(sub_ok.shape) + 1)
    cost = np.where(sub_ok, 1.0 - iou[np.ix_(rows, cols)], forbidden)
    r, c = linear_sum_assignment(cost)
    keep = sub_ok[r, c]
    return rows[r[keep]], cols[c[keep]]


def _trajectory_counts(appearances: list[tuple[int, bool]]) -> tuple[int, int, str | None]:
    """ID switches, fragmentations and MT/PT/ML (None: all ignored) of one ground-truth object
    from its ``(matched track id or -1, ignored)`` per appearance, as the devkit counts them."""
    ids = [a[0] for a in appearances]
    ign = [a[1] for a in appearances]
    if all(ign):
        return 0, 0, None
    if all(t == -1 for t in ids):
        return 0, 0, "ml"
    n = len(ids)
    switches = frags = 0
    last = ids[0]  # the devkit starts from the first appearance even when it is ignored
    tracked = 1 if ids[0] >= 0 else 0
    for f in range(1, n):
        if ign[f]:
            last = -1
            continue
        if last not in (-1, ids[f]) and ids[f] != -1 and ids[f - 1] != -1:
            switches += 1
        if f < n - 1 and ids[f - 1] != ids[f] and last != -1 and ids[f] != -1 and ids[f + 1] != -1:
            frags += 1
        if ids[f] != -1:
            tracked += 1
            last = ids[f]
    f = n - 1
    if n > 1 and ids[f - 1] != ids[f] and last != -1 and ids[f] != -1 and not ign[f]:
        frags += 1
    ratio = tracked / float(n - sum(ign))
    return switches, frags, "mt" if ratio > 0.8 else ("ml" if ratio < 0.2 else "pt")


_COUNTS = (
    "tp",
    "ignored_tp",
    "fp",
    "fn",
    "ignored_fn",
    "id_switches",
    "fragmentations",
    "num_gt",
    "num_hypotheses",
    "ignored_hypotheses",
    "num_gt_tracks",
    "mt",
    "pt",
    "ml",
    "num_frames",
)


_CURVE_KEYS = ("mota", "motp", "smota", "fp", "fn", "id_switches", "recall", "precision")


def _summary(c: Mapping[str, float], recall_point: float = 1.0) -> dict[str, Any]:
    """Rates of summed counts (``iou_sum`` beside them); sMOTA at the sampled recall."""
    out: dict[str, Any] = {k: int(c[k]) for k in _COUNTS if k not in ("mt", "pt", "ml")}
    n_gt, tp, fp, fn, ids = c["num_gt"], c["tp"], c["fp"], c["fn"], c["id_switches"]
    nan = float("nan")
    out["mota"] = 1.0 - (fn + fp + ids) / n_gt if n_gt else nan
    out["moda"] = 1.0 - (fn + fp) / n_gt if n_gt else nan
    out["smota"] = (
        min(
            1.0,
            max(0.0, 1.0 - (fn + fp + ids - (1.0 - recall_point) * n_gt) / (recall_point * n_gt)),
        )
        if n_gt
        else nan
    )
    out["motp"] = c["iou_sum"] / tp if tp else nan
    out["precision"] = tp / (tp + fp) if tp + fp and tp + fn else 0.0
    out["recall"] = tp / (tp + fn) if tp + fp and tp + fn else 0.0
    p, r = out["precision"], out["recall"]
    out["f1"] = 2 * p * r / (p + r) if p + r else 0.0
    tracks = c["num_gt_tracks"]
    for k, name in (("mt", "mostly_tracked"), ("pt", "partially_tracked"), ("ml", "mostly_lost")):
        out[name] = c[k] / tracks if tracks else 0.0
    return out


class KittiMot:
    """KITTI tracking evaluation of several sequences, prepared once (IoU, ignore rules) and
    evaluated for any score threshold.

    Args:
        sequences: name -> ``(gt, hyp)`` KITTI tracking labels (camera frame; ground truth
            with its ``DontCare`` rows). ``hyp.score`` is needed by score thresholds only.
        mode: ``"3d"`` (rotated 3D IoU, default threshold 0.25) or ``"2d"`` (0.5).
        iou_threshold: IoU of a match; a pair matches at IoU >= the threshold.
        class_name: the KITTI class evaluated.
    """

    def __init__(
        self,
        sequences: Mapping[str, tuple[TrackingLabels, TrackingLabels]],
        mode: str = "3d",
        iou_threshold: float | None = None,
        class_name: str = "Car",
    ) -> None:
        if mode not in DEFAULT_IOU:
            raise ValueError(f"mode must be '2d' or '3d', got {mode!r}")
        thr = DEFAULT_IOU[mode] if iou_threshold is None else float(iou_threshold)
        if not 0.0 < thr <= 1.0:
            raise ValueError(f"iou_threshold must lie in (0, 1], got {iou_threshold}")
        if not sequences:
            raise ValueError("sequences must name at least one (gt, hyp) pair")
        self.mode, self.iou_threshold, self.class_name = mode, thr, class_name
        self._seqs = {
            name: _prepare(gt, hyp, class_name, mode) for name, (gt, hyp) in sequences.items()
        }

    def _header(self) -> dict[str, Any]:
        return {"class": self.class_name, "mode": self.mode, "iou_threshold": self.iou_threshold}

    def _count(
        self, seq: _Sequence, min_score: float | None
    ) -> tuple[dict[str, float], list[float]]:
        """Counts of one sequence with the tracks scoring at least ``min_score``, and the track
        scores of its matches."""
        keep_row = (
            np.ones(len(seq.track_id), bool) if min_score is None else seq.track_score >= min_score
        )
        c = dict.fromkeys((*_COUNTS, "iou_sum"), 0.0)
        matched_scores: list[float] = []
        appearances: dict[int, list[tuple[int, bool]]] = {}
        for fr in seq.frames:
            cols = np.flatnonzero(keep_row[fr.hyp_rows])
            iou = fr.iou[:, cols]
            r, k = _match(iou, self.iou_threshold)
            tracker = np.full(len(fr.gt_ids), -1, np.int64)
            tracker[r] = seq.track_id[fr.hyp_rows[cols[k]]]
            hyp_matched = np.zeros(len(cols), bool)
            hyp_matched[k] = True
            dropped = fr.hyp_droppable[cols] & ~hyp_matched
            c["tp"] += len(r)
            c["ignored_tp"] += int(fr.gt_ignored[r].sum())
            c["iou_sum"] += float(iou[r, k].sum())
            unmatched = tracker < 0
            c["fn"] += int((unmatched & ~fr.gt_ignored).sum())
            c["ignored_fn"] += int((unmatched & fr.gt_ignored).sum())
            c["fp"] += len(cols) - len(r) - int(dropped.sum())
            c["num_gt"] += int((~fr.gt_ignored).sum())
            c["num_hypotheses"] += len(cols)
            c["ignored_hypotheses"] += int(dropped.sum())
            c["num_frames"] += 1
            matched_scores += seq.track_score[fr.hyp_rows[cols[k]]].tolist()
            for gid, tid, ign in zip(
                fr.gt_ids.tolist(), tracker.tolist(), fr.gt_ignored.tolist(), strict=True
            ):
                appearances.setdefault(gid, []).append((tid, ign))
        for track in appearances.values():
            switches, frags, kind = _trajectory_counts(track)
            c["id_switches"] += switches
            c["fragmentations"] += frags
            if kind is not None:
                c["num_gt_tracks"] += 1
                c[kind] += 1
        return c, matched_scores

    def _evaluate(
        self, min_score: float | None, recall_point: float = 1.0
    ) -> tuple[dict[str, Any], list[float]]:
        per_seq: dict[str, Any] = {}
        total = dict.fromkeys((*_COUNTS, "iou_sum"), 0.0)
        scores: list[float] = []
        for name, seq in self._seqs.items():
            if min_score is not None and np.any(np.isnan(seq.track_score)):
                raise ValueError(
                    f"hyp: sequence {name} has rows without a score (the 18th column); a score "
                    "threshold needs one on every row"
                )
            c, s = self._count(seq, min_score)
            per_seq[name] = _summary(c, recall_point)
            scores += s
            for k in total:
                total[k] += c[k]
        result = {
            **self._header(),
            "min_track_score": min_score,
            "sequences": per_seq,
            "overall": _summary(total, recall_point),
        }
        return result, scores

    def evaluate(self, min_track_score: float | None = None) -> dict[str, Any]:
        """CLEAR MOT of the tracks whose mean score is at least ``min_track_score`` (None: all).

        Returns:
            ``{"class", "mode", "iou_threshold", "min_track_score", "sequences": {name: m},
            "overall": m}``; each ``m`` has ``mota``, ``motp`` (mean IoU of all matches),
            ``moda``, ``smota`` (MOTA clipped to [0, 1]), ``tp`` (all matches), ``ignored_tp``,
            ``fp``, ``fn``, ``ignored_fn``, ``id_switches``, ``fragmentations``, ``num_gt``
            (after the ignore rules), ``num_hypotheses``, ``ignored_hypotheses``,
            ``precision``, ``recall``, ``f1``, ``mostly_tracked`` / ``partially_tracked`` /
            ``mostly_lost`` (fractions of ``num_gt_tracks``, the objects not ignored
            throughout) and ``num_frames``.
        """
        return self._evaluate(min_track_score)[0]

    def sweep(self, score_cut: float | None = None) -> dict[str, Any]:
        """AB3DMOT's average over recall: sAMOTA, AMOTA, AMOTP, with MOTA at the best threshold
        and at the fixed ``score_cut`` (None: not evaluated).

        Returns:
            ``{"class", "mode", "iou_threshold", "recall_points", "samota", "amota", "amotp",
            "curve": [{"threshold", "recall_point", "mota", "motp", "smota", "fp", "fn",
            "id_switches", "recall", "precision"}], "best": {"threshold", **overall},
            "fixed": {"threshold", **overall} | None, "all_tracks": overall}``. Raises
            ``ValueError`` when a row has no score.
        """
        for name, seq in self._seqs.items():
            if np.any(np.isnan(seq.track_score)):
                raise ValueError(
                    f"hyp: sequence {name} has rows without a score (the 18th column); the "
                    "score sweep needs one on every row"
                )
        base, scores = self._evaluate(None)
        num_for_recall = base["overall"]["tp"] + base["overall"]["fn"]
        curve: list[dict[str, Any]] = []
        best_mota = 0.0
        best: dict[str, Any] = {"threshold": None, **base["overall"]}
        if scores and num_for_recall > 0:
            thresholds = devkit_thresholds(np.asarray(scores, np.float64), num_for_recall)[1:]
            recall_point = 0.0
            for thr in thresholds.tolist():
                recall_point += 1.0 / RECALL_POINTS
                m = self._evaluate(thr, recall_point)[0]["overall"]
                curve.append(
                    {
                        "threshold": thr,
                        "recall_point": recall_point,
                        **{k: m[k] for k in _CURVE_KEYS},
                    }
                )
                if m["mota"] > best_mota:
                    best_mota, best = m["mota"], {"threshold": thr, **m}
        fixed = None
        if score_cut is not None:
            fixed = {"threshold": float(score_cut), **self._evaluate(score_cut)[0]["overall"]}

        def mean(key: str) -> float:
            # a threshold without any match has no MOTP; the reference counts it as 0
            return float(sum(np.nan_to_num(p[key]) for p in curve) / RECALL_POINTS)

        return {
            **self._header(),
            "recall_points": RECALL_POINTS,
            "samota": mean("smota"),
            "amota": mean("mota"),
            "amotp": mean("motp"),
            "curve": curve,
            "best": best,
            "fixed": fixed,
            "all_tracks": base["overall"],
        }


def kitti_mot(
    gt: TrackingLabels,
    hyp: TrackingLabels,
    mode: str = "3d",
    iou_threshold: float | None = None,
    class_name: str = "Car",
    min_track_score: float | None = None,
) -> dict[str, Any]:
    """:meth:`KittiMot.evaluate` of one sequence: its ``overall`` figures with the header."""
    res = KittiMot({"seq": (gt, hyp)}, mode, iou_threshold, class_name).evaluate(min_track_score)
    out = dict(res["overall"])
    out.update({k: res[k] for k in ("class", "mode", "iou_threshold", "min_track_score")})
    return out
