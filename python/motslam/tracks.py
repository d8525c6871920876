"""The objects a run tracked, frame by frame, as KITTI tracking rows (``tracks.txt``).

Each :class:`motslam.StepResult` carries ``objects``: the confirmed SORT tracks matched in that
frame (``track_id``, ``label``, ``score``, ``box``) and, once the object has a 3D state,
``has_pose``, ``T_wo`` (object -> world) and ``dims`` (h, w, l). :class:`TrackLog` gathers them
into :class:`~motslam.data.TrackingLabels`, which ``motslam eval`` scores with CLEAR MOT and
KITTI AP. The 3D columns are in the camera frame of each frame (docs/design.md section 4): with the
frame's camera pose ``T_wc``, ``T_co = inv(T_wc) @ T_wo`` gives the KITTI box
(:func:`motslam._core.pose_to_box3d`: bottom-centre location, dims, ``ry``) and the observation
angle ``alpha = ry - atan2(x, z)`` wrapped to (-pi, pi] (the KITTI devkit's convention, checked
against the simulator's and KITTI's own labels). The 2D box is the track's. An object without
a pose (or a frame logged without ``T_wc``) keeps the devkit's "not given" values (dims -1,
location -1000, ry and alpha -10), which the evaluation recognises and skips in 3D.

The score column is the track's confidence in that frame, :func:`track_confidence` of the
scores of the detections it was matched to so far (the mean), so a threshold on it (AB3DMOT's
sweep in :mod:`motslam.eval.kitti_mot`, a score cut) keeps or drops whole tracks.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from motslam._core import pose_to_box3d
from motslam.data import TrackingLabels, write_tracking_labels
from motslam.geometry import wrap_angle
from motslam.labels import CLASS_NAMES

FloatArray = npt.NDArray[np.float64]

#: KITTI's values for a column that is not given.
NO_DIMS = -1.0
NO_LOCATION = -1000.0
NO_ANGLE = -10.0
#: The "not given" 3D box row ``[x, y, z, h, w, l, ry]``.
NO_BOX3D = (NO_LOCATION, NO_LOCATION, NO_LOCATION, NO_DIMS, NO_DIMS, NO_DIMS, NO_ANGLE)


def observation_angle(boxes3d: npt.ArrayLike) -> FloatArray:
    """KITTI's observation angle ``alpha = ry - atan2(x, z)`` (wrapped to (-pi, pi]) of
    boxes (N, 7) ``[x, y, z, h, w, l, ry]`` in the camera frame."""
    b = np.asarray(boxes3d, dtype=np.float64).reshape(-1, 7)
    return wrap_angle(b[:, 6] - np.arctan2(b[:, 0], b[:, 2]))


def object_boxes3d(T_wc: npt.ArrayLike, T_wo: npt.ArrayLike, dims: npt.ArrayLike) -> FloatArray:
    """KITTI boxes (N, 7) in the camera frame of objects at ``T_wo`` (N, 4, 4), sizes ``dims``
    (N, 3) h w l, seen from a camera at ``T_wc`` (4, 4)."""
    T_cw = np.linalg.inv(np.asarray(T_wc, dtype=np.float64).reshape(4, 4))
    T_wo_all = np.asarray(T_wo, dtype=np.float64).reshape(-1, 4, 4)
    d = np.asarray(dims, dtype=np.float64).reshape(-1, 3)
    if T_wo_all.shape[0] != d.shape[0]:
        raise ValueError(
            f"T_wo, dims: expected as many poses as sizes, got {T_wo_all.shape[0]} and {d.shape[0]}"
        )
    if d.shape[0] == 0:
        return np.zeros((0, 7))
    T_co = np.ascontiguousarray(T_cw[None] @ T_wo_all)
    return np.asarray(pose_to_box3d(T_co, np.ascontiguousarray(d)), dtype=np.float64)


def object_box3d(obj: Any, T_wc: npt.ArrayLike | None) -> FloatArray | None:
    """The KITTI box (7,) of a step's object in the camera frame of ``T_wc``, or None when
    the object has no pose (``has_pose`` false or absent), no finite pose or ``T_wc`` is None."""
    if T_wc is None or not bool(getattr(obj, "has_pose", False)):
        return None
    T_wo = np.asarray(obj.T_wo, dtype=np.float64).reshape(4, 4)
    dims = np.asarray(obj.dims, dtype=np.float64).reshape(3)
    T = np.asarray(T_wc, dtype=np.float64).reshape(4, 4)
    if not (np.all(np.isfinite(T_wo)) and np.all(np.isfinite(dims)) and np.all(np.isfinite(T))):
        return None
    if not np.all(dims > 0):
        return None
    return object_boxes3d(T, T_wo[None], dims[None])[0]


def track_confidence(detection_scores: Sequence[float]) -> float:
    """A track's confidence in a frame: the mean score of the detections it was matched to in
    the frames it was reported so far, this one included.

    A mean over the track's life rather than the frame's detection score: a track that lives
    on weak detections stays weak, so ranking rows by it ranks tracks; on five KITTI replays
    it gave the better sAMOTA, by a little (docs/experiments.md, "KITTI 3D MOT evaluation
    (issue 18)").
    """
    if len(detection_scores) == 0:
        raise ValueError("detection_scores: expected at least one score")
    return float(np.mean(np.asarray(detection_scores, dtype=np.float64)))


class TrackLog:
    """The tracked objects of a run; :meth:`add` once per frame, then :meth:`write`."""

    def __init__(self) -> None:
        self._rows: list[tuple[int, int, str, float, tuple[float, ...], tuple[float, ...]]] = []
        self._detection_scores: dict[int, list[float]] = {}

    def add(self, frame: int, objects: Iterable[Any], T_wc: npt.ArrayLike | None = None) -> None:
        """Record the ``objects`` of a step (``track_id``, ``label``, ``score`` of the matched
        detection, ``box``; with ``has_pose``, ``T_wo``, ``dims`` a 3D box) seen from the camera
        pose ``T_wc`` (4, 4) of the frame (None: 2D rows only). A row's score is the
        :func:`track_confidence` of the track's detection scores so far."""
        if T_wc is not None:
            T = np.asarray(T_wc, dtype=np.float64)
            if T.shape != (4, 4):
                raise ValueError(f"T_wc: expected a (4, 4) camera pose, got shape {T.shape}")
        for obj in objects:
            label = int(obj.label)
            if label not in CLASS_NAMES:
                raise ValueError(f"objects: unknown class id {label} (expected {CLASS_NAMES})")
            x1, y1, x2, y2 = (float(v) for v in np.asarray(obj.box, np.float64).reshape(4))
            box3d = object_box3d(obj, T_wc)
            scores = self._detection_scores.setdefault(int(obj.track_id), [])
            scores.append(float(obj.score))
            self._rows.append(
                (
                    int(frame),
                    int(obj.track_id),
                    CLASS_NAMES[label],
                    track_confidence(scores),
                    (x1, y1, x2, y2),
                    NO_BOX3D if box3d is None else tuple(float(v) for v in box3d),
                )
            )

    def __len__(self) -> int:
        return len(self._rows)

    def labels(self) -> TrackingLabels:
        """The rows so far, in KITTI tracking form."""
        if not self._rows:
            return TrackingLabels.empty()
        frame, track_id, types, score, boxes, boxes3d = zip(*self._rows, strict=True)
        n = len(frame)
        b3 = np.asarray(boxes3d, dtype=np.float64).reshape(n, 7)
        given = np.all(b3[:, 3:6] > 0, axis=1)
        alpha = np.full(n, NO_ANGLE)
        alpha[given] = observation_angle(b3[given])
        return TrackingLabels(
            frame=np.asarray(frame),
            track_id=np.asarray(track_id),
            type=np.asarray(types),
            truncated=-1.0,
            occluded=-1,
            alpha=alpha,
            bbox=np.asarray(boxes, dtype=np.float64).reshape(n, 4),
            dims=b3[:, 3:6],
            location=b3[:, 0:3],
            ry=b3[:, 6],
            score=np.asarray(score, dtype=np.float64),
        )

    def write(self, path: str | os.PathLike[str]) -> Path:
        """Write ``tracks.txt`` (KITTI tracking format, with the track confidences)."""
        path = Path(path)
        write_tracking_labels(path, self.labels())
        return path


def has_3d(labels: TrackingLabels) -> bool:
    """Whether any row gives a 3D box (positive dimensions)."""
    return bool(np.any(labels.has_box3d))
