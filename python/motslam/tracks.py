"""The objects a run tracked, frame by frame, as KITTI tracking rows (``tracks.txt``).

Each :class:`motslam.StepResult` carries ``objects``: the confirmed SORT tracks matched in that
frame (``track_id``, ``label``, ``score``, ``box``). :class:`TrackLog` gathers them into
:class:`~motslam.data.TrackingLabels`, which ``motslam eval`` scores with CLEAR MOT. Until the
objects have 3D states, the 3D columns hold the KITTI devkit's "not given" values (dims -1,
location -1000, ry and alpha -10), which the evaluation recognises and skips.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from motslam.data import TrackingLabels, write_tracking_labels
from motslam.labels import CLASS_NAMES

#: KITTI's values for a column that is not given.
NO_DIMS = -1.0
NO_LOCATION = -1000.0
NO_ANGLE = -10.0


class TrackLog:
    """The tracked objects of a run; :meth:`add` once per frame, then :meth:`write`."""

    def __init__(self) -> None:
        self._rows: list[tuple[int, int, str, float, tuple[float, float, float, float]]] = []

    def add(self, frame: int, objects: Iterable[Any]) -> None:
        """Record the ``objects`` of a step (``track_id``, ``label``, ``score``, ``box``)."""
        for obj in objects:
            label = int(obj.label)
            if label not in CLASS_NAMES:
                raise ValueError(f"objects: unknown class id {label} (expected {CLASS_NAMES})")
            x1, y1, x2, y2 = (float(v) for v in np.asarray(obj.box, np.float64).reshape(4))
            self._rows.append(
                (
                    int(frame),
                    int(obj.track_id),
                    CLASS_NAMES[label],
                    float(obj.score),
                    (x1, y1, x2, y2),
                )
            )

    def __len__(self) -> int:
        return len(self._rows)

    def labels(self) -> TrackingLabels:
        """The rows so far, in KITTI tracking form."""
        if not self._rows:
            return TrackingLabels.empty()
        frame, track_id, types, score, boxes = zip(*self._rows, strict=True)
        n = len(frame)
        return TrackingLabels(
            frame=np.asarray(frame),
            track_id=np.asarray(track_id),
            type=np.asarray(types),
            truncated=-1.0,
            occluded=-1,
            alpha=NO_ANGLE,
            bbox=np.asarray(boxes, dtype=np.float64).reshape(n, 4),
            dims=np.full((n, 3), NO_DIMS),
            location=np.full((n, 3), NO_LOCATION),
            ry=NO_ANGLE,
            score=np.asarray(score, dtype=np.float64),
        )

    def write(self, path: str | os.PathLike[str]) -> Path:
        """Write ``tracks.txt`` (KITTI tracking format, with scores)."""
        path = Path(path)
        write_tracking_labels(path, self.labels())
        return path


def has_3d(labels: TrackingLabels) -> bool:
    """Whether any row gives a 3D box (positive dimensions)."""
    return bool(np.any(labels.has_box3d))
