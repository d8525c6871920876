"""KITTI tracking labels (``label_02.txt``; also ``tracks.txt`` results and detections).

One line per object per frame::

    frame track_id type truncated occluded alpha x1 y1 x2 y2 h w l x y z ry [score]

Location ``x y z`` is the bottom centre of the 3D box in the rectified camera frame (KITTI
convention, y down), ``ry`` the yaw about camera y. ``DontCare`` rows (track id -1, 3D fields
-1 / -1000 / -10) are kept as they are.
"""

from __future__ import annotations

from collections.abc import Mapping
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from motslam.data._text import (
    PathLike,
    fmt,
    iter_lines,
    location,
    parse_float,
    parse_int,
    write_text,
)

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
#: dtype of :attr:`TrackingLabels.type`.
TYPE_DTYPE = np.dtype("<U16")

_COLUMNS: dict[str, tuple[int, ...]] = {
    # name -> trailing shape
    "frame": (),
    "track_id": (),
    "type": (),
    "truncated": (),
    "occluded": (),
    "alpha": (),
    "bbox": (4,),
    "dims": (3,),
    "location": (3,),
    "ry": (),
    "score": (),
}


@dataclass(init=False, eq=False)
class TrackingLabels:
    """A struct of arrays, one row per object per frame.

    Attributes:
        frame: (N,) int frame index.
        track_id: (N,) int track id (-1 for DontCare rows and untracked detections).
        type: (N,) ``<U16`` KITTI type name (``Car``, ``Pedestrian``, ``DontCare``, ...).
        truncated: (N,) float (KITTI tracking: 0, 1, 2; KITTI object: 0..1).
        occluded: (N,) int (0 visible .. 3 unknown; -1 unknown).
        alpha: (N,) observation angle.
        bbox: (N, 4) 2D box ``x1 y1 x2 y2`` in pixels.
        dims: (N, 3) ``h w l`` metres.
        location: (N, 3) ``x y z`` bottom centre, camera frame, metres.
        ry: (N,) yaw about camera y.
        score: (N,) confidence; NaN when the source has no score.
        extra: further per-row arrays (first axis N) a source carries beyond the KITTI
            columns, e.g. the raw FCOS3D columns; kept by :meth:`select` and
            :meth:`concatenate`, not written by :func:`write_tracking_labels`.
    """

    frame: IntArray
    track_id: IntArray
    type: npt.NDArray[np.str_]
    truncated: FloatArray
    occluded: IntArray
    alpha: FloatArray
    bbox: FloatArray
    dims: FloatArray
    location: FloatArray
    ry: FloatArray
    score: FloatArray
    extra: dict[str, npt.NDArray[np.generic]] = field(default_factory=dict)

    def __init__(
        self,
        frame: npt.ArrayLike,
        track_id: npt.ArrayLike,
        type: npt.ArrayLike,  # the KITTI column name
        truncated: npt.ArrayLike,
        occluded: npt.ArrayLike,
        alpha: npt.ArrayLike,
        bbox: npt.ArrayLike,
        dims: npt.ArrayLike,
        location: npt.ArrayLike,
        ry: npt.ArrayLike,
        score: npt.ArrayLike,
        extra: Mapping[str, npt.ArrayLike] | None = None,
    ) -> None:
        """Convert and check the columns; a scalar broadcasts to all N rows (N from frame)."""
        columns = {
            "frame": frame,
            "track_id": track_id,
            "type": type,
            "truncated": truncated,
            "occluded": occluded,
            "alpha": alpha,
            "bbox": bbox,
            "dims": dims,
            "location": location,
            "ry": ry,
            "score": score,
        }
        for name, value in columns.items():
            setattr(self, name, value)
        self.extra = {key: np.asarray(value) for key, value in (extra or {}).items()}
        self._check()

    def _check(self) -> None:
        self.frame = np.asarray(self.frame, dtype=np.int64).reshape(-1)
        n = self.frame.shape[0]
        for name, tail in _COLUMNS.items():
            if name == "frame":
                continue
            if name == "type":
                dtype: npt.DTypeLike = TYPE_DTYPE
            elif name in ("track_id", "occluded"):
                dtype = np.int64
            else:
                dtype = np.float64
            array = np.asarray(getattr(self, name), dtype=dtype)
            if array.ndim == 0:
                array = np.full((n, *tail), array, dtype=dtype)
            elif array.size == 0 and n == 0:
                array = array.reshape((0, *tail))
            if array.shape != (n, *tail):
                raise ValueError(
                    f"TrackingLabels.{name}: expected shape {(n, *tail)}, got {array.shape}"
                )
            setattr(self, name, array)
        extra = {}
        for key, value in self.extra.items():
            array = np.asarray(value)
            if array.ndim == 0 or array.shape[0] != n:
                raise ValueError(
                    f"TrackingLabels.extra[{key!r}]: expected first dimension {n}, "
                    f"got shape {array.shape}"
                )
            extra[key] = array
        self.extra = extra

    def __len__(self) -> int:
        return int(self.frame.shape[0])

    def __repr__(self) -> str:
        frames = f", frames {self.frame.min()}..{self.frame.max()}" if len(self) else ""
        return f"TrackingLabels({len(self)} rows{frames})"

    @classmethod
    def empty(cls) -> TrackingLabels:
        """Labels with no rows."""
        return cls(
            frame=np.zeros(0, np.int64),
            track_id=np.zeros(0, np.int64),
            type=np.zeros(0, TYPE_DTYPE),
            truncated=np.zeros(0),
            occluded=np.zeros(0, np.int64),
            alpha=np.zeros(0),
            bbox=np.zeros((0, 4)),
            dims=np.zeros((0, 3)),
            location=np.zeros((0, 3)),
            ry=np.zeros(0),
            score=np.zeros(0),
        )

    def select(self, mask: npt.ArrayLike) -> TrackingLabels:
        """The rows where a boolean mask (N,) is true, or the rows at integer index(es)."""
        index = np.asarray(mask)
        if index.ndim == 0:  # a single row index
            index = index[None]
        if index.dtype == bool and index.shape != (len(self),):
            raise ValueError(f"mask: expected a boolean array of shape ({len(self)},)")
        return TrackingLabels(
            **{name: getattr(self, name)[index] for name in _COLUMNS},
            extra={key: value[index] for key, value in self.extra.items()},
        )

    def for_frame(self, frame: int) -> TrackingLabels:
        """The rows of one frame."""
        return self.select(self.frame == int(frame))

    def frames(self) -> IntArray:
        """Sorted unique frame indices present."""
        return np.unique(self.frame)

    def sorted(self) -> TrackingLabels:
        """Rows sorted by frame, stable (file order kept within a frame)."""
        return self.select(np.argsort(self.frame, kind="stable"))

    @property
    def boxes3d(self) -> FloatArray:
        """(N, 7) ``[x, y, z, h, w, l, ry]`` (the :class:`motslam.Detections` layout)."""
        return np.concatenate([self.location, self.dims, self.ry[:, None]], axis=1)

    @property
    def has_box3d(self) -> npt.NDArray[np.bool_]:
        """(N,) rows that give a 3D box: finite, positive dimensions (KITTI writes "no 3D box"
        as dimensions -1, e.g. 2D-only tracks)."""
        return np.all(np.isfinite(self.boxes3d), axis=1) & np.all(self.dims > 0, axis=1)

    @staticmethod
    def concatenate(parts: SequenceABC[TrackingLabels]) -> TrackingLabels:
        """Rows of all parts in order; ``extra`` keeps the keys every part has."""
        if not parts:
            return TrackingLabels.empty()
        keys = set(parts[0].extra)
        for part in parts[1:]:
            keys &= set(part.extra)
        return TrackingLabels(
            **{name: np.concatenate([getattr(p, name) for p in parts]) for name in _COLUMNS},
            extra={k: np.concatenate([p.extra[k] for p in parts]) for k in sorted(keys)},
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TrackingLabels):
            return NotImplemented
        if len(self) != len(other) or set(self.extra) != set(other.extra):
            return False
        for name in _COLUMNS:
            mine, theirs = getattr(self, name), getattr(other, name)
            if not np.array_equal(mine, theirs, equal_nan=name != "type"):
                return False
        return all(np.array_equal(self.extra[k], other.extra[k]) for k in self.extra)

    __hash__ = None  # type: ignore[assignment]


def read_tracking_labels(path: PathLike) -> TrackingLabels:
    """Read a KITTI tracking label file (17 fields a line, 18 with a score).

    Raises ``ValueError`` naming the file and line for a wrong field count or a non-number.
    """
    frame: list[int] = []
    track: list[int] = []
    types: list[str] = []
    occluded: list[int] = []
    numbers: list[list[float]] = []  # truncated alpha bbox(4) dims(3) loc(3) ry score
    for lineno, tokens in iter_lines(path):
        if len(tokens) not in (17, 18):
            raise ValueError(
                f"{location(path, lineno)}: expected 17 or 18 fields "
                f"(frame track_id type truncated occluded alpha bbox(4) h w l x y z ry "
                f"[score]), got {len(tokens)}"
            )
        frame.append(parse_int(tokens[0], path, lineno, "an integer frame"))
        track.append(parse_int(tokens[1], path, lineno, "an integer track id"))
        if len(tokens[2]) > TYPE_DTYPE.itemsize // 4:
            raise ValueError(f"{location(path, lineno)}: type name {tokens[2]!r} is too long")
        types.append(tokens[2])
        occluded.append(parse_int(tokens[4], path, lineno, "an integer occlusion level"))
        row = [parse_float(tokens[3], path, lineno)]
        row += [parse_float(t, path, lineno) for t in tokens[5:17]]
        row.append(parse_float(tokens[17], path, lineno) if len(tokens) == 18 else np.nan)
        numbers.append(row)
    if not frame:
        return TrackingLabels.empty()
    values = np.array(numbers, dtype=np.float64)
    return TrackingLabels(
        frame=np.array(frame, np.int64),
        track_id=np.array(track, np.int64),
        type=np.array(types, TYPE_DTYPE),
        truncated=values[:, 0],
        occluded=np.array(occluded, np.int64),
        alpha=values[:, 1],
        bbox=values[:, 2:6],
        dims=values[:, 6:9],
        location=values[:, 9:12],
        ry=values[:, 12],
        score=values[:, 13],
    )


def write_tracking_labels(path: PathLike, labels: TrackingLabels) -> None:
    """Write labels in KITTI tracking format, in row order.

    The score column is written only when some score is finite (then NaN scores appear as
    ``nan``). Numbers are written so they read back exactly. ``extra`` is not written.
    """
    with_score = bool(np.any(np.isfinite(labels.score)))
    lines = []
    for i in range(len(labels)):
        fields = [
            str(int(labels.frame[i])),
            str(int(labels.track_id[i])),
            str(labels.type[i]),
            fmt(labels.truncated[i]),
            str(int(labels.occluded[i])),
            fmt(labels.alpha[i]),
            *(fmt(v) for v in labels.bbox[i]),
            *(fmt(v) for v in labels.dims[i]),
            *(fmt(v) for v in labels.location[i]),
            fmt(labels.ry[i]),
        ]
        if with_score:
            fields.append(fmt(labels.score[i]))
        lines.append(" ".join(fields))
    write_text(path, lines)
