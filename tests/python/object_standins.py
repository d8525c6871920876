"""Stand-ins for ``motslam._core.TrackedObject`` with a 3D state, made from ground truth.

The tracks and object-evaluation tests build ``StepResult.objects``-like lists from a
synthetic sequence's labels and camera poses: each labelled object of a frame becomes an
object whose ``T_wo = T_wc @ T_co`` (``T_co`` from the label's box) and ``dims`` are the
ground truth, so the written 3D rows must give back the labels.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from motslam import _core
from motslam.data import Sequence, TrackingLabels
from motslam.frame import Detections
from motslam.labels import CLASS_IDS

FloatArray = npt.NDArray[np.float64]


@dataclass
class StandIn:
    """The attributes of a ``TrackedObject`` that tracks.txt and the object evaluation read."""

    track_id: int
    label: int
    score: float
    box: tuple[float, float, float, float]
    detection_index: int = -1
    has_pose: bool = False
    T_wo: FloatArray = field(default_factory=lambda: np.eye(4))
    dims: FloatArray = field(default_factory=lambda: np.zeros(3))
    velocity: FloatArray = field(default_factory=lambda: np.zeros(3))
    pose_source: str = "none"
    num_points: int = 0


def tracked_rows(seq: Sequence, frame: int) -> TrackingLabels:
    """The label rows of ``frame`` of a class motslam tracks, with a 3D box."""
    assert seq.labels is not None
    rows = seq.labels.for_frame(frame)
    return rows.select(np.isin(rows.type, list(CLASS_IDS)) & rows.has_box3d)


def gt_objects(seq: Sequence, frame: int, with_pose: bool = True) -> list[StandIn]:
    """Stand-in objects of ``frame`` at their ground-truth poses (``with_pose``) or without."""
    assert seq.poses is not None
    rows = tracked_rows(seq, frame)
    T_co, dims = _core.box3d_to_pose(np.ascontiguousarray(rows.boxes3d))
    T_wo = seq.poses[frame][None] @ np.asarray(T_co)
    return [
        StandIn(
            track_id=int(rows.track_id[k]),
            label=CLASS_IDS[str(rows.type[k])],
            score=0.99,
            box=tuple(float(v) for v in rows.bbox[k]),  # type: ignore[arg-type]
            detection_index=k,
            has_pose=with_pose,
            T_wo=T_wo[k] if with_pose else np.eye(4),
            dims=np.asarray(dims)[k] if with_pose else np.zeros(3),
            pose_source="optimized" if with_pose else "none",
        )
        for k in range(len(rows))
    ]


def gt_detections(seq: Sequence, frame: int, box3d_offset: FloatArray | None = None) -> Detections:
    """The label rows of ``frame`` as detections (score 0.99), in :func:`tracked_rows` order;
    ``box3d_offset`` (N, 7) is added to their 3D boxes."""
    rows = tracked_rows(seq, frame)
    boxes3d = rows.boxes3d if box3d_offset is None else rows.boxes3d + box3d_offset
    return Detections(
        boxes=rows.bbox,
        scores=np.full(len(rows), 0.99),
        labels=np.array([CLASS_IDS[str(t)] for t in rows.type], dtype=np.int32),
        boxes3d=boxes3d,
    )
