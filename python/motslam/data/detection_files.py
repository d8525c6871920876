"""Your own detections: KITTI tracking result files, KITTI object per-frame folders, masks.

Detections (:func:`read_kitti_detections`)::

    # KITTI tracking format, one file per sequence (track id ignored, score optional -> 1)
    # frame track type trunc occ alpha x1 y1 x2 y2 h w l x y z ry [score]
    0 -1 Car 0 0 -10 296.7 161.8 455.2 292.1 1.65 1.67 3.64 -4.57 1.86 13.51 1.59 0.93

    # KITTI object format, a folder of NNNNNN.txt (frame = the file's number)
    # type trunc occ alpha x1 y1 x2 y2 h w l x y z ry [score]
    Pedestrian 0 0 -10 712.4 143.0 810.7 307.9 -1 -1 -1 -1000 -1000 -1000 -10 0.88

A 3D box is optional: KITTI's placeholder (``h w l`` = -1, ``x y z`` = -1000) means none.
Locations are in KITTI's rectified camera 0 unless the caller says otherwise; the precomputed
front-end moves them into the motslam camera with the calib. Reading is lenient, as the rest
of the precomputed path: a line that does not parse is skipped and reported, never fatal.

Masks (:class:`MotsPngMasks`, :class:`CocoRleMasks`) give the instance masks of a frame, each
with its tight bounding box; the front-end gives each detection the mask whose box overlaps
its own best.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from motslam.data._text import PathLike, iter_lines
from motslam.data.instances import read_instance_png
from motslam.data.tracking_labels import TYPE_DTYPE, TrackingLabels
from motslam.labels import MOTS_IGNORE

#: KITTI's "no 3D box" placeholder: dims -1, location -1000.
_NO_DIMS, _NO_LOCATION = -1.0, -1000.0


@dataclass
class DetectionFile:
    """Detections read from a file or folder, and the lines that could not be read."""

    labels: TrackingLabels
    bad_lines: list[str] = field(default_factory=list)


def _no_box3d(dims: npt.NDArray[np.float64], loc: npt.NDArray[np.float64]) -> bool:
    return bool(np.all(dims == _NO_DIMS) and np.all(loc == _NO_LOCATION))


def _parse_rows(
    path: Path, frame: int | None, bad: list[str]
) -> list[tuple[int, str, list[float]]]:
    """``(frame, type, 14 numbers trunc occ alpha bbox dims loc ry score)`` per good line."""
    rows: list[tuple[int, str, list[float]]] = []
    head = 2 if frame is None else 0  # the tracking format starts with frame and track id
    for lineno, tokens in iter_lines(path):
        where = f"{os.fspath(path)}:{lineno}"
        if len(tokens) - head not in (15, 16):
            expected = "17 or 18" if frame is None else "15 or 16"
            bad.append(f"{where}: expected {expected} fields, got {len(tokens)}")
            continue
        try:
            f = int(tokens[0]) if frame is None else frame
            numbers = [float(t) for t in tokens[head + 1 :]]
        except ValueError:
            bad.append(f"{where}: a field is not a number")
            continue
        name = tokens[head]
        if f < 0 or len(name) > TYPE_DTYPE.itemsize // 4:
            bad.append(f"{where}: negative frame or type name too long")
            continue
        if len(numbers) == 14:
            numbers.append(1.0)  # no score column: a detection the file is sure of
        rows.append((f, name, numbers))
    return rows


def _labels(rows: list[tuple[int, str, list[float]]]) -> TrackingLabels:
    if not rows:
        return TrackingLabels.empty()
    v = np.array([r[2] for r in rows], dtype=np.float64)
    dims, loc = v[:, 7:10].copy(), v[:, 10:13].copy()
    for k in range(len(v)):
        if _no_box3d(dims[k], loc[k]):
            dims[k], loc[k], v[k, 13] = np.nan, np.nan, np.nan
    return TrackingLabels(
        frame=np.array([r[0] for r in rows], np.int64),
        track_id=-1,
        type=np.array([r[1] for r in rows], TYPE_DTYPE),
        truncated=v[:, 0],
        occluded=v[:, 1].astype(np.int64),
        alpha=v[:, 2],
        bbox=v[:, 3:7],
        dims=dims,
        location=loc,
        ry=v[:, 13],
        score=v[:, 14],
    )


def detection_format(path: PathLike) -> str:
    """``kitti_tracking`` (a file), ``kitti_object`` (a folder of ``NNNNNN.txt``) or
    ``replay`` (our replay ``detections/`` folder: ``rrc/`` or ``pointrcnn/`` inside)."""
    p = Path(path)
    if p.is_file():
        return "kitti_tracking"
    if not p.is_dir():
        raise ValueError(f"detections: expected a file or a folder, got {os.fspath(p)}")
    if (p / "rrc").is_dir() or (p / "pointrcnn").is_dir():
        return "replay"
    if any(f.stem.isdigit() for f in p.glob("*.txt")):
        return "kitti_object"
    raise ValueError(
        f"detections: {os.fspath(p)} is none of: a KITTI tracking result file, a folder of "
        "KITTI object NNNNNN.txt files, a replay detections/ folder (rrc/, pointrcnn/)"
    )


def read_kitti_detections(path: PathLike) -> DetectionFile:
    """The rows of a KITTI tracking result file or a KITTI object per-frame folder (module
    docstring), boxes as written (camera 0 for KITTI's own files)."""
    p = Path(path)
    bad: list[str] = []
    if detection_format(p) == "kitti_tracking":
        rows = _parse_rows(p, None, bad)
    elif detection_format(p) == "kitti_object":
        rows = []
        for file in sorted(p.glob("*.txt")):
            if not file.stem.isdigit():
                bad.append(f"{os.fspath(file)}: not a frame file NNNNNN.txt")
                continue
            rows += _parse_rows(file, int(file.stem), bad)
    else:
        raise ValueError(f"detections: {os.fspath(p)} is a replay folder, not a KITTI format")
    return DetectionFile(_labels(rows).sorted(), bad)


@dataclass
class FrameMasks:
    """The instance masks of one frame: (K, H, W) bool and their tight boxes (K, 4)."""

    masks: npt.NDArray[np.bool_]
    boxes: npt.NDArray[np.float64]


def tight_boxes(masks: npt.NDArray[np.bool_]) -> npt.NDArray[np.float64]:
    """(K, 4) ``x1 y1 x2 y2`` pixel-edge boxes of masks (K, H, W); NaN rows for empty masks."""
    out = np.full((masks.shape[0], 4), np.nan)
    for k, m in enumerate(masks):
        cols, rows = np.flatnonzero(m.any(axis=0)), np.flatnonzero(m.any(axis=1))
        if cols.size:
            out[k] = [cols[0], rows[0], cols[-1] + 1, rows[-1] + 1]
    return out


class MotsPngMasks:
    """A folder of KITTI-MOTS instance PNGs (``NNNNNN.png``, uint16 ``class * 1000 + id``;
    10000 = ignore). Frame ``i`` is ``{i:06d}.png``; a missing file gives no masks."""

    def __init__(self, folder: PathLike) -> None:
        self.root = Path(folder)
        if not self.root.is_dir() or not any(self.root.glob("*.png")):
            raise ValueError(f"masks: expected a folder of NNNNNN.png, got {os.fspath(folder)}")

    def frame(self, i: int) -> FrameMasks | None:
        path = self.root / f"{i:06d}.png"
        if not path.is_file():
            return None
        ids = read_instance_png(path)
        values = [v for v in np.unique(ids) if v != 0 and v != MOTS_IGNORE]
        masks = np.stack([ids == v for v in values]) if values else np.zeros((0, *ids.shape), bool)
        return FrameMasks(masks, tight_boxes(masks))


class CocoRleMasks:
    """COCO-style results with RLE masks, decoded by ``pycocotools``: a JSON list of
    ``{"image_id": frame, "segmentation": {"size": [H, W], "counts": ...}, ...}`` (or a dict
    with such a list under ``"annotations"``); ``image_id`` is the 0-based frame index."""

    def __init__(self, path: PathLike) -> None:
        try:
            from pycocotools import mask as rle
        except ImportError as err:
            raise ImportError(
                "masks: COCO RLE masks need pycocotools (pip install .[coco])"
            ) from err
        self._rle = rle
        p = Path(path)
        try:
            data = json.loads(p.read_text())
        except (OSError, ValueError) as err:
            raise ValueError(f"{os.fspath(p)}: not a readable JSON file ({err})") from None
        if isinstance(data, dict):
            data = data.get("annotations")
        if not isinstance(data, list):
            raise ValueError(f"{os.fspath(p)}: expected a list of COCO results with RLE masks")
        self.path = p
        self._by_frame: dict[int, list[dict[str, object]]] = {}
        self.bad_entries = 0
        for entry in data:
            seg = entry.get("segmentation") if isinstance(entry, dict) else None
            frame = entry.get("image_id") if isinstance(entry, dict) else None
            if not isinstance(seg, dict) or not isinstance(frame, int) or "counts" not in seg:
                self.bad_entries += 1
                continue
            self._by_frame.setdefault(frame, []).append(seg)

    def frame(self, i: int) -> FrameMasks | None:
        segs = self._by_frame.get(i)
        if not segs:
            return None
        masks = []
        for seg in segs:
            counts = seg["counts"]
            if isinstance(counts, list):  # uncompressed RLE
                height, width = (int(v) for v in seg["size"])  # type: ignore[attr-defined]
                seg = self._rle.frPyObjects(seg, height, width)
            elif isinstance(counts, str):
                seg = {"size": seg["size"], "counts": counts.encode("ascii")}
            try:
                masks.append(np.asarray(self._rle.decode(seg), dtype=bool))
            except Exception as err:  # pycocotools raises several kinds for a bad RLE
                raise ValueError(
                    f"{os.fspath(self.path)}: frame {i}: a mask is not a valid RLE ({err})"
                ) from None
        shapes = {m.shape for m in masks}
        if len(shapes) != 1:
            raise ValueError(f"{os.fspath(self.path)}: frame {i}: masks of several sizes")
        stack = np.stack(masks)
        return FrameMasks(stack, tight_boxes(stack))


def open_masks(path: PathLike) -> MotsPngMasks | CocoRleMasks:
    """The mask source of ``path``: a folder of KITTI-MOTS PNGs or a COCO RLE JSON file."""
    p = Path(path)
    if p.is_dir():
        return MotsPngMasks(p)
    if p.is_file() and p.suffix.lower() == ".json":
        return CocoRleMasks(p)
    raise ValueError(
        f"masks: expected a folder of KITTI-MOTS NNNNNN.png or a COCO RLE .json file, "
        f"got {os.fspath(p)}"
    )
