"""The precomputed front-end: detections computed beforehand, read from files.

Any source (:mod:`motslam.loaders`) takes detections from ``detections=PATH``
(:mod:`motslam.data.detection_files`): a KITTI tracking result file, a folder of KITTI object
``NNNNNN.txt`` files, or a replay ``detections/`` folder; masks optionally from ``masks=PATH``
(a folder of KITTI-MOTS instance PNGs, or a COCO RLE JSON file), each mask going to the
detection whose box its own tight box overlaps best (one to one, IoU >= ``mask_iou``). KITTI
files locate 3D boxes in rectified camera 0 (``detections_camera=0``); they are moved into the
motslam camera with the source's calib (or ``calib=FILE``), as the replay does.

A ``replay`` sequence (``motslam synth --scenario replay``) renders a real KITTI tracking
sequence and carries that sequence's real detections, frame ids unchanged (frame ``i`` of the
sequence is KITTI frame ``i``)::

    detections/rrc/{Car,Pedestrian}.txt                RRC 2D boxes + scores (0..1)
    detections/pointrcnn/{Car,Pedestrian,Cyclist}.txt  PointRCNN 3D boxes (+ 2D, raw logits)
    detections/fcos3d/NNNNNN.txt                       FCOS3D monocular 3D (sequence 0002)
    detections/kitti_calib.txt                         the source KITTI calib

PointRCNN boxes (KITTI rectified camera-0 frame) are moved into camera 2's frame, in which the
sequence's images, labels and poses are, with ``kitti_calib.txt``.

Each frame's detections are the 2D detector's boxes; each gets the 3D box of the 3D
detection whose 2D box (PointRCNN's own; FCOS3D's projected with the camera) overlaps it best,
one-to-one, with IoU >= ``box3d_iou`` (else a NaN row). This is the least merging the
replay needs; the system's own score/IoU merging rule (docs/design.md section 1) is a separate step.

With ``keep_unmatched_3d`` (replay folders, PointRCNN), the 3D detections that no 2D detection
took follow the 2D ones as rows of their own: PointRCNN's 2D box (clipped to the image), its
logit mapped to 0..1 by a sigmoid, its 3D box. The world-frame association
(``Config.association = "world3d"``) tracks them; 2D SORT would take their boxes as 2D ones.

Masks come from the sequence's rendered ``instances/``: each detection takes the mask of the
ground-truth object (label_02 row of the frame) its box overlaps best, one-to-one, with IoU >=
``mask_iou``. A detection that matches no object (a false positive) gets the pixels of its
box that belong to no labelled object (``unmatched_mask="box"``, the default, as a network's
mask of a false positive covers background that the system then treats as an object), or no
pixel (``unmatched_mask="empty"``).

Depth is the oracle's: the ground-truth depth degraded by :class:`OracleNoise`'s depth model
(``depth="oracle"``), the ground truth itself (``"gt"``), or none (``None``).
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from motslam._core import project_box3d
from motslam.data import (
    Calib,
    Sequence,
    TrackingLabels,
    decode_instances,
    labels_in_camera,
    read_calib,
    read_fcos3d_detections,
    read_pointrcnn_detections,
    read_rrc_detections,
)
from motslam.data.detection_files import (
    CocoRleMasks,
    MotsPngMasks,
    detection_format,
    open_masks,
    read_kitti_detections,
)
from motslam.frontends.base import Frontend
from motslam.frontends.boxes import match_boxes
from motslam.frontends.noise import OracleNoise
from motslam.frontends.oracle import OracleFrontend, tracked_labels
from motslam.frontends.repair import RawDetections
from motslam.labels import CLASS_IDS, MOTS_IGNORE

if TYPE_CHECKING:
    from motslam.loaders.base import Loader

FloatArray = npt.NDArray[np.float64]

DETECTORS_2D = ("rrc", "pointrcnn")
DETECTORS_3D = ("pointrcnn", "fcos3d", None)
DEPTH_MODES = ("oracle", "gt", None)

#: Frames the 3D boxes of a KITTI detection file may be given in.
DETECTION_CAMERAS = (0, 2)
#: Bad lines of a detection file named in the warning (the rest are counted).
_BAD_LINES_SHOWN = 5

#: Measured FCOS3D depth / label depth on KITTI sequence 0002 (``fit_noise``: median 1.52).
FCOS3D_DEPTH_BIAS = 1.52


def _sigmoid(x: FloatArray) -> FloatArray:
    return np.asarray(1.0 / (1.0 + np.exp(-x)), dtype=np.float64)


def _in_sequence_camera(dets: TrackingLabels, folder: Path) -> TrackingLabels:
    """PointRCNN boxes moved from KITTI's rectified camera 0 into camera 2, the frame of the
    sequence's images and labels, with the source calib the replay keeps beside them."""
    calib_path = folder / "kitti_calib.txt"
    if not calib_path.is_file():
        raise ValueError(
            f"{calib_path}: missing; PointRCNN boxes are in KITTI's camera-0 frame and this "
            "calib is needed to move them into the sequence's camera (re-run the replay)"
        )
    return labels_in_camera(dets, read_calib(calib_path), camera=2)


def _read_class_files(folder: Path, names: tuple[str, ...], reader: str) -> TrackingLabels:
    parts = []
    for name in names:
        path = folder / f"{name}.txt"
        if not path.is_file():
            continue
        if reader == "rrc":
            parts.append(read_rrc_detections(path, name))
        else:
            parts.append(read_pointrcnn_detections(path))
    if not parts:
        raise ValueError(f"{folder}: no detection files ({', '.join(n + '.txt' for n in names)})")
    return TrackingLabels.concatenate(parts)


class PrecomputedFrontend(Frontend):
    """Per-frame inputs from detections computed beforehand (module docstring).

    Args:
        sequence: the frames: any :class:`~motslam.loaders.Loader` or a
            :class:`~motslam.data.Sequence` (a replay sequence when ``detections`` is None).
        detector_2d: replay folders: ``"rrc"`` (scores 0..1) or ``"pointrcnn"`` (its 2D
            boxes; its logits mapped to 0..1 by a sigmoid).
        detector_3d: replay folders: ``"pointrcnn"``, ``"fcos3d"`` or None (no 3D boxes).
        depth: ``"oracle"`` (the source's ground-truth depth degraded; none where the source
            has no depth), ``"gt"`` or None.
        noise: the oracle noise whose depth model degrades the depth.
        seed: seed of the depth degradation.
        fcos3d_depth_scale: FCOS3D boxes are moved along their viewing ray by this factor
            (1 = as in the file; ``1 / FCOS3D_DEPTH_BIAS`` undoes its measured depth bias).
        box3d_iou: least 2D IoU to attach a 3D detection to a 2D one.
        mask_iou: least IoU between a detection and a mask (or labelled object) to take it.
        unmatched_mask: replay folders: ``"box"`` or ``"empty"`` (module docstring).
        keep_unmatched_3d: replay folders with PointRCNN 3D boxes: the 3D detections that match
            no 2D one become rows of their own (module docstring).
        detections: a KITTI tracking result file, a KITTI object folder or a replay
            ``detections/`` folder; default: the sequence's ``detections/``.
        masks: a KITTI-MOTS PNG folder or a COCO RLE JSON file; default: none (replay
            folders: the sequence's rendered ``instances/``).
        detections_camera: the camera a KITTI file's 3D boxes are in (0: KITTI's own files,
            2: already in the motslam camera's frame).
        calib: a KITTI calib file to move camera-0 boxes with; default: the source's.
    """

    def __init__(
        self,
        sequence: Loader | Sequence | str | os.PathLike[str],
        detector_2d: str = "rrc",
        detector_3d: str | None = "pointrcnn",
        depth: str | None = "oracle",
        noise: OracleNoise | None = None,
        seed: int = 0,
        fcos3d_depth_scale: float = 1.0,
        box3d_iou: float = 0.5,
        mask_iou: float = 0.5,
        unmatched_mask: str = "box",
        keep_unmatched_3d: bool = False,
        detections: str | os.PathLike[str] | None = None,
        masks: str | os.PathLike[str] | None = None,
        detections_camera: int = 0,
        calib: str | os.PathLike[str] | None = None,
    ) -> None:
        if detector_2d not in DETECTORS_2D:
            raise ValueError(f"detector_2d: expected one of {DETECTORS_2D}, got {detector_2d!r}")
        if detector_3d not in DETECTORS_3D:
            raise ValueError(f"detector_3d: expected one of {DETECTORS_3D}, got {detector_3d!r}")
        if depth not in DEPTH_MODES:
            raise ValueError(f"depth: expected one of {DEPTH_MODES}, got {depth!r}")
        if unmatched_mask not in ("box", "empty"):
            raise ValueError(f"unmatched_mask: expected 'box' or 'empty', got {unmatched_mask!r}")
        if not fcos3d_depth_scale > 0:
            raise ValueError(
                f"fcos3d_depth_scale: expected a positive number, got {fcos3d_depth_scale}"
            )
        if detections_camera not in DETECTION_CAMERAS:
            raise ValueError(f"detections_camera: expected 0 or 2, got {detections_camera!r}")
        super().__init__(sequence)
        if detections is None:
            seq = self.sequence
            folder = None if seq is None else seq.detections_dir
            if folder is None:
                raise ValueError(
                    f"detections: {self.source.name} has no detections/ folder (not a replay?); "
                    "give detections=PATH (a KITTI tracking file, a KITTI object folder)"
                )
        else:
            folder = Path(detections)
        self.format = detection_format(folder)
        self.detector_2d = detector_2d
        self.detector_3d = detector_3d
        self.depth_mode = depth
        self.box3d_iou = float(box3d_iou)
        self.mask_iou = float(mask_iou)
        self.unmatched_mask = unmatched_mask
        if keep_unmatched_3d and detector_3d != "pointrcnn":
            raise ValueError(
                f"keep_unmatched_3d: needs detector_3d 'pointrcnn', got {detector_3d!r}"
            )
        self.keep_unmatched_3d = bool(keep_unmatched_3d)
        self._width, self._height = int(self.camera.width), int(self.camera.height)
        self._labels = tracked_labels(self.source.gt_labels)
        oracle_noise = noise if noise is not None else OracleNoise()
        if depth == "gt":
            oracle_noise = OracleNoise.off()
        self._oracle = OracleFrontend(self.source, noise=oracle_noise, seed=seed)
        self._mask_source: MotsPngMasks | CocoRleMasks | None = (
            None if masks is None else open_masks(masks)
        )
        if isinstance(self._mask_source, CocoRleMasks):
            self.load_report.dropped["mask_entry_malformed"] += self._mask_source.bad_entries
        self._dets3d: TrackingLabels | None = None
        self._boxes3d_2d: FloatArray | None = None
        if self.format == "replay":
            self._read_replay(folder, fcos3d_depth_scale)
        else:
            self._read_kitti(folder, detections_camera, calib)

    def _read_kitti(
        self, path: Path, camera: int, calib_path: str | os.PathLike[str] | None
    ) -> None:
        read = read_kitti_detections(path)
        if read.bad_lines:
            self.load_report.dropped["line_malformed"] += len(read.bad_lines)
            shown = "; ".join(read.bad_lines[:_BAD_LINES_SHOWN])
            more = len(read.bad_lines) - _BAD_LINES_SHOWN
            warnings.warn(
                f"detections: {len(read.bad_lines)} line(s) skipped: {shown}"
                + (f" (and {more} more)" if more > 0 else ""),
                stacklevel=3,
            )
        dets = read.labels.select(np.isin(read.labels.type, list(CLASS_IDS)))
        if camera == 0 and np.any(np.isfinite(dets.location)):
            calib = read_calib(calib_path) if calib_path is not None else self.source.calib
            if calib is None:
                raise ValueError(
                    f"calib: the 3D boxes of {os.fspath(path)} are in KITTI's camera 0 and "
                    f"{self.source.name} has no calib to move them into the camera; give a "
                    "calib file, or say the boxes are in camera 2"
                )
            dets = _in_camera(dets, calib)
        self._dets2d = dets

    def _read_replay(self, folder: Path, fcos3d_depth_scale: float) -> None:
        if self.detector_2d == "rrc":
            dets = _read_class_files(folder / "rrc", ("Car", "Pedestrian"), "rrc")
        else:
            dets = _read_class_files(folder / "pointrcnn", ("Car", "Pedestrian", "Cyclist"), "p")
            dets.score = _sigmoid(dets.score)
        self._dets2d = dets.select(np.isin(dets.type, list(CLASS_IDS)))
        if self.detector_3d == "pointrcnn":
            d3 = _read_class_files(folder / "pointrcnn", ("Car", "Pedestrian", "Cyclist"), "p")
            self._dets3d = _in_sequence_camera(d3, folder)
            self._boxes3d_2d = d3.bbox
        elif self.detector_3d == "fcos3d":
            d3 = read_fcos3d_detections(folder / "fcos3d")
            d3 = d3.select(np.isin(d3.type, list(CLASS_IDS)))
            if fcos3d_depth_scale != 1.0:
                # scale the geometric centre along its ray, keep the size
                centre = (
                    d3.location - np.c_[np.zeros(len(d3)), d3.dims[:, 0] / 2, np.zeros(len(d3))]
                )
                centre *= fcos3d_depth_scale
                d3.location = (
                    centre + np.c_[np.zeros(len(d3)), d3.dims[:, 0] / 2, np.zeros(len(d3))]
                )
            self._dets3d = d3
            self._boxes3d_2d = (
                np.asarray(project_box3d(d3.boxes3d, self.camera)) if len(d3) else np.zeros((0, 4))
            )

    def depth(self, i: int) -> npt.NDArray[np.float32] | None:
        """The oracle's degraded depth of frame ``i`` (the ground truth with ``depth="gt"``),
        or None with ``depth=None`` or a source without depth."""
        return None if self.depth_mode is None else self._oracle.depth(i)

    def raw_detections(self, i: int) -> RawDetections:
        """The detections of frame ``i`` (descending score), before the lenient layer."""
        d2 = self._dets2d.for_frame(i)
        order = np.argsort(-d2.score, kind="stable")
        d2 = d2.select(order)
        n = len(d2)
        boxes = d2.bbox.astype(np.float64).copy()
        labels = np.array([CLASS_IDS[str(t)] for t in d2.type], dtype=np.int32).reshape(n)
        if self.format != "replay":
            masks = None
            if self._mask_source is not None:
                masks = self._matched_masks(i, boxes)
            return RawDetections(boxes, d2.score.astype(np.float64), labels, masks, d2.boxes3d)
        # the replay's boxes are matched (3D boxes, masks) in the image, as the lenient
        # layer will clip them
        clipped = boxes.copy()
        clipped[:, [0, 2]] = np.clip(clipped[:, [0, 2]], 0.0, self._width)
        clipped[:, [1, 3]] = np.clip(clipped[:, [1, 3]], 0.0, self._height)
        boxes3d = np.full((n, 7), np.nan)
        scores = d2.score.astype(np.float64)
        if self._dets3d is not None and self._boxes3d_2d is not None:
            sel = np.flatnonzero(self._dets3d.frame == i)
            boxes_2d_of_3d = self._boxes3d_2d[sel]
            finite = np.all(np.isfinite(boxes_2d_of_3d), axis=1)
            sel, boxes_2d_of_3d = sel[finite], boxes_2d_of_3d[finite]
            taken = np.zeros(len(sel), dtype=bool)
            for a, b, _ in match_boxes(clipped, boxes_2d_of_3d, self.box3d_iou):
                boxes3d[a] = self._dets3d.boxes3d[sel[b]]
                taken[b] = True
            if self.keep_unmatched_3d:
                rest = np.flatnonzero(~taken)
                rest = rest[np.argsort(-self._dets3d.score[sel[rest]], kind="stable")]
                extra = boxes_2d_of_3d[rest].astype(np.float64).copy()
                extra[:, [0, 2]] = np.clip(extra[:, [0, 2]], 0.0, self._width)
                extra[:, [1, 3]] = np.clip(extra[:, [1, 3]], 0.0, self._height)
                seen = (extra[:, 2] > extra[:, 0]) & (extra[:, 3] > extra[:, 1])
                rest, extra = rest[seen], extra[seen]
                extra_labels = np.array(
                    [CLASS_IDS.get(str(t), -1) for t in self._dets3d.type[sel[rest]]],
                    dtype=np.int32,
                ).reshape(len(rest))
                known = extra_labels >= 0
                rest, extra, extra_labels = rest[known], extra[known], extra_labels[known]
                boxes = np.concatenate([boxes, extra])
                clipped = np.concatenate([clipped, extra])
                scores = np.concatenate(
                    [scores, _sigmoid(self._dets3d.score[sel[rest]].astype(np.float64))]
                )
                labels = np.concatenate([labels, extra_labels])
                boxes3d = np.concatenate([boxes3d, self._dets3d.boxes3d[sel[rest]]])
        if self._mask_source is not None:
            masks = self._matched_masks(i, clipped)
        else:
            masks = self._replay_masks(i, clipped)
        return RawDetections(boxes, scores, labels, masks, boxes3d)

    def _matched_masks(
        self, i: int, boxes: FloatArray
    ) -> list[npt.NDArray[np.bool_] | None] | None:
        """Each detection's mask from the mask source (None where no mask matches), or None
        when the source has no masks for the frame."""
        assert self._mask_source is not None
        found = self._mask_source.frame(i)
        if found is None:
            return None
        out: list[npt.NDArray[np.bool_] | None] = [None] * len(boxes)
        usable = np.flatnonzero(np.all(np.isfinite(found.boxes), axis=1))
        finite = np.flatnonzero(np.all(np.isfinite(boxes), axis=1))
        for a, b, _ in match_boxes(boxes[finite], found.boxes[usable], self.mask_iou):
            out[int(finite[a])] = found.masks[usable[b]]
        return out

    def _replay_masks(self, i: int, boxes: FloatArray) -> list[npt.NDArray[np.bool_] | None]:
        w, h = self._width, self._height
        masks: list[npt.NDArray[np.bool_] | None] = [None] * len(boxes)
        ids = self.source.instances(i)
        if ids is None or len(boxes) == 0:
            return masks
        classes, instances = decode_instances(ids)
        objects = (classes > 0) & (np.asarray(ids) != MOTS_IGNORE)
        rows = self._labels.for_frame(i)
        for a, b, _ in match_boxes(boxes, rows.bbox, self.mask_iou):
            masks[a] = objects & (instances == int(rows.track_id[b]))
        if self.unmatched_mask == "box":
            free = np.asarray(ids) == 0
            for a in range(len(boxes)):
                if masks[a] is not None:
                    continue
                x0, y0 = int(math.floor(boxes[a, 0])), int(math.floor(boxes[a, 1]))
                x1, y1 = int(math.ceil(boxes[a, 2])), int(math.ceil(boxes[a, 3]))
                mask = np.zeros((h, w), dtype=bool)
                mask[y0:y1, x0:x1] = free[y0:y1, x0:x1]
                masks[a] = mask if mask.any() else None  # wholly on objects: no mask
        return masks


def _in_camera(dets: TrackingLabels, calib: Calib) -> TrackingLabels:
    """KITTI camera-0 boxes moved into camera 2 (the motslam camera) by the calib."""
    return labels_in_camera(dets, calib, camera=2)
