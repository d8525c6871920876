"""The system's 3D objects against the 3D detections it was fed, scored on the same frames.

:class:`ObjectBoxLog` collects, frame by frame, two sets of KITTI tracking rows (camera frame of
each frame):

* ``system``: the step's ``objects`` with their 3D boxes from ``T_wo`` and ``dims`` seen from the
  step's ``T_wc`` (:class:`motslam.tracks.TrackLog`, as ``tracks.txt`` holds them), with the
  object's ``pose_source`` and ``num_points`` in ``extra``;
* ``detections``: the raw input detections of the frame that score at least ``min_score``
  (0.9, what SORT and the object states see), with their 3D boxes (a NaN 3D row becomes KITTI's
  "not given" values). A detection takes the track id of the step's object matched to it
  (``detection_index``), so raw detections and the system share identities and their CLEAR
  MOT figures differ only by the boxes; a detection no object took gets an id of its own
  (``UNMATCHED_ID_BASE + 1000 * frame + index``, never reused).

:func:`score_objects` scores labels against the ground truth: KITTI AP_bv and AP_3D (IoU 0.25,
Easy/Moderate/Hard) and 3D CLEAR MOT (IoU 0.25) on the rows that give a 3D box, 2D CLEAR MOT
(IoU 0.5) on every row. :func:`centre_errors` gives the distances of matched 3D centres.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

from motslam.data import TrackingLabels
from motslam.eval.detection import kitti_ap
from motslam.eval.tracking import clear_mot_sequences
from motslam.frame import Detections
from motslam.labels import CLASS_NAMES
from motslam.tracks import NO_ANGLE, NO_BOX3D, TrackLog, observation_angle

FloatArray = npt.NDArray[np.float64]

#: Detections below this score are not given to SORT (docs/design.md section 1, ``System.step``).
MIN_SCORE = 0.9
#: Ids of detections no object took start here (above any SORT id of a short run).
UNMATCHED_ID_BASE = 1_000_000


class ObjectBoxLog:
    """System boxes and raw input detections of a run, frame by frame (module docstring).

    Args:
        min_score: least score of a raw detection that is kept (the system's threshold).
    """

    def __init__(self, min_score: float = MIN_SCORE) -> None:
        self.min_score = float(min_score)
        self._tracks = TrackLog()
        self._sources: list[str] = []
        self._points: list[int] = []
        self._dets: list[TrackingLabels] = []

    def add(self, frame: int, detections: Detections, objects: Iterable[Any], T_wc: Any) -> None:
        """Record one step: its input ``detections``, its ``objects`` and camera ``T_wc``."""
        objects = list(objects)
        self._tracks.add(frame, objects, T_wc)
        for obj in objects:
            self._sources.append(str(getattr(obj, "pose_source", "none")))
            self._points.append(int(getattr(obj, "num_points", 0)))
        self._dets.append(detection_rows(frame, detections, objects, self.min_score))

    @property
    def system(self) -> TrackingLabels:
        """The system's objects as KITTI tracking rows; ``extra``: ``pose_source``,
        ``num_points``."""
        labels = self._tracks.labels()
        if len(labels):
            labels.extra = {
                "pose_source": np.asarray(self._sources),
                "num_points": np.asarray(self._points, dtype=np.int64),
            }
        return labels

    @property
    def detections(self) -> TrackingLabels:
        """The raw input detections (score >= ``min_score``) as KITTI tracking rows."""
        return TrackingLabels.concatenate(self._dets)


def detection_rows(
    frame: int,
    detections: Detections,
    objects: Iterable[Any] = (),
    min_score: float = MIN_SCORE,
) -> TrackingLabels:
    """One frame's input detections scoring at least ``min_score`` as KITTI tracking rows.

    The track id is that of the object whose ``detection_index`` is the detection's index,
    else ``UNMATCHED_ID_BASE + 1000 * frame + index``. Rows whose 3D box is not finite get
    KITTI's "not given" 3D values.
    """
    ids = {int(o.detection_index): int(o.track_id) for o in objects}
    scores = np.asarray(detections.scores, dtype=np.float64).reshape(-1)
    keep = np.flatnonzero(scores >= min_score)
    labels = np.asarray(detections.labels).reshape(-1)
    keep = keep[np.isin(labels[keep], list(CLASS_NAMES))]
    n = len(keep)
    if n == 0:
        return TrackingLabels.empty()
    boxes3d = np.asarray(detections.boxes3d, dtype=np.float64).reshape(-1, 7)
    if boxes3d.shape[0] == len(scores):
        b3 = boxes3d[keep].copy()
    else:
        b3 = np.full((n, 7), np.nan)
    given = np.all(np.isfinite(b3), axis=1) & np.all(b3[:, 3:6] > 0, axis=1)
    b3[~given] = NO_BOX3D
    alpha = np.full(n, NO_ANGLE)
    alpha[given] = observation_angle(b3[given])
    return TrackingLabels(
        frame=np.full(n, int(frame)),
        track_id=[ids.get(int(j), UNMATCHED_ID_BASE + 1000 * int(frame) + int(j)) for j in keep],
        type=[CLASS_NAMES[int(c)] for c in labels[keep]],
        truncated=-1.0,
        occluded=-1,
        alpha=alpha,
        bbox=np.asarray(detections.boxes, dtype=np.float64).reshape(-1, 4)[keep],
        dims=b3[:, 3:6],
        location=b3[:, 0:3],
        ry=b3[:, 6],
        score=scores[keep],
    )


def detections_on_rows(system: TrackingLabels, detections: TrackingLabels) -> TrackingLabels:
    """The raw input boxes on the system's rows: each row of ``system`` with the 3D box (and
    score) of the raw detection of its frame carrying its track id (:class:`ObjectBoxLog` gives
    a detection the id of the object matched to it), KITTI's "not given" 3D values where none
    does. Scored beside ``system``, it separates the boxes' quality from the rows the system
    reports (a track's first, unconfirmed detection and lone false positives are not)."""
    out = system.select(np.ones(len(system), dtype=bool))
    key = {
        (int(f), int(t)): i
        for i, (f, t) in enumerate(zip(detections.frame, detections.track_id, strict=True))
    }
    for i, (f, t) in enumerate(zip(system.frame, system.track_id, strict=True)):
        j = key.get((int(f), int(t)))
        if j is None or not detections.has_box3d[j]:
            out.location[i] = NO_BOX3D[0:3]
            out.dims[i] = NO_BOX3D[3:6]
            out.ry[i] = NO_ANGLE
            out.alpha[i] = NO_ANGLE
            continue
        out.location[i] = detections.location[j]
        out.dims[i] = detections.dims[j]
        out.ry[i] = detections.ry[j]
        out.alpha[i] = detections.alpha[j]
        out.score[i] = detections.score[j]
    return out


def frames_of(labels: TrackingLabels, frames: Iterable[int]) -> TrackingLabels:
    """The rows of ``labels`` whose frame is one of ``frames``."""
    return labels.select(np.isin(labels.frame, np.asarray(list(frames), dtype=np.int64)))


def score_objects(
    sequences: Mapping[str, tuple[TrackingLabels, TrackingLabels]],
    class_name: str = "Car",
    ap_sampling: str = "devkit",
) -> dict[str, Any]:
    """AP and CLEAR MOT of hypotheses against ground truth, per sequence and overall.

    Args:
        sequences: name -> ``(gt, hyp)`` (KITTI tracking labels on the same frames; ``hyp``
            needs scores).
        class_name: the evaluated class.
        ap_sampling: ``"devkit"`` or ``"exact"`` (:func:`motslam.eval.kitti_ap`).

    Returns:
        ``{"ap_bev", "ap_3d"}``: :func:`~motslam.eval.kitti_ap` over all sequences (IoU
        0.25); ``{"mot_3d", "mot_2d"}``: :func:`~motslam.eval.clear_mot_sequences` (IoU 0.25
        on 3D boxes, 0.5 on 2D boxes), each with ``sequences`` and ``overall``; and
        ``num_rows``, ``num_rows_3d`` of the hypotheses. 3D figures score the hypothesis rows
        that give a 3D box, 2D figures every row.
    """
    if not sequences:
        raise ValueError("sequences: expected at least one (gt, hyp) pair")
    names = list(sequences)
    gts = [sequences[k][0] for k in names]
    hyps = [sequences[k][1] for k in names]
    hyps3 = [h.select(h.has_box3d) for h in hyps]
    pairs = dict(zip(names, zip(gts, hyps, strict=True), strict=True))
    pairs3 = dict(zip(names, zip(gts, hyps3, strict=True), strict=True))
    return {
        "class": class_name,
        "ap_bev": kitti_ap(gts, hyps3, class_name, "bev", 0.25, ap_sampling),
        "ap_3d": kitti_ap(gts, hyps3, class_name, "3d", 0.25, ap_sampling),
        "mot_3d": clear_mot_sequences(pairs3, "3d", 0.25, class_name),
        "mot_2d": clear_mot_sequences(pairs, "2d", 0.5, class_name),
        "num_rows": int(sum(len(h) for h in hyps)),
        "num_rows_3d": int(sum(len(h) for h in hyps3)),
    }


def _centres(labels: TrackingLabels) -> FloatArray:
    """Geometric centres (N, 3) of the 3D boxes (bottom centre raised by h / 2)."""
    c = labels.location.copy()
    c[:, 1] -= labels.dims[:, 0] / 2.0
    return c


def centre_errors(
    gt: TrackingLabels,
    hyp: TrackingLabels,
    class_name: str = "Car",
    max_distance: float = 4.0,
) -> FloatArray:
    """Per hypothesis row with a 3D box: the distance (m) from its box centre to the centre
    of the ground-truth box it is matched to in its frame (Hungarian on centre distance,
    pairs farther than ``max_distance`` not matched), NaN when unmatched.

    Ground truth of ``class_name`` and of its neighbouring class (Van for Car) is matched.
    """
    from motslam.eval.detection import NEIGHBOURS

    out = np.full(len(hyp), np.nan)
    types = (class_name, *NEIGHBOURS.get(class_name, ()))
    g_ok = np.isin(gt.type, types) & gt.has_box3d
    h_ok = (hyp.type == class_name) & hyp.has_box3d
    for f in np.unique(hyp.frame[h_ok]):
        hi = np.flatnonzero(h_ok & (hyp.frame == f))
        gi = np.flatnonzero(g_ok & (gt.frame == f))
        if len(gi) == 0:
            continue
        d = np.linalg.norm(
            _centres(hyp.select(hi))[:, None, :] - _centres(gt.select(gi))[None, :, :], axis=2
        )
        cost = np.where(d <= max_distance, d, 1e6)
        rows, cols = linear_sum_assignment(cost)
        ok = d[rows, cols] <= max_distance
        out[hi[rows[ok]]] = d[rows[ok], cols[ok]]
    return out
