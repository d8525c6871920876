"""The oracle front-end: network-like inputs derived from ground truth (docs/design.md section 6).

Depth is the sequence's ground-truth depth degraded as BTS's output; detections are the
label_02 objects (2D box, instance mask from ``instances/``, 3D box) degraded as the real
detectors are: per-track AR(1) box errors, misses in runs, false positives, scores, eroded or
dilated masks and range-dependent 3D errors. See :mod:`motslam.frontends.noise`.
"""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from motslam.data import Sequence, TrackingLabels, decode_instances
from motslam.frontends.base import Frontend
from motslam.frontends.noise import (
    STREAM_FALSE_POSITIVE,
    DepthErrorField,
    OracleNoise,
    TrackNoise,
    degrade_depth,
    keyed_rng,
    make_track_noise,
    morph_mask,
)
from motslam.frontends.repair import RawDetections, crop_to_box
from motslam.geometry import wrap_angle
from motslam.labels import CLASS_IDS, MOTS_IGNORE

if TYPE_CHECKING:
    from motslam.loaders.base import Loader

FloatArray = npt.NDArray[np.float64]

#: Image size the false-positive rate was measured at (KITTI, pixels).
_KITTI_AREA = 1242.0 * 375.0


def tracked_labels(labels: TrackingLabels | None) -> TrackingLabels:
    """The label rows of classes motslam tracks (Car, Pedestrian, Cyclist, Van, Truck)."""
    if labels is None:
        return TrackingLabels.empty()
    keep = np.isin(labels.type, list(CLASS_IDS)) & (labels.track_id >= 0)
    return labels.select(keep)


class OracleFrontend(Frontend):
    """Per-frame :class:`~motslam.frame.FrameInput` from a sequence's ground truth, degraded.

    Args:
        sequence: the frames: any :class:`~motslam.loaders.Loader` (or a :class:`Sequence`)
            whose ground truth gives the objects (``gt_labels``), the depth (``depth(i)``) and
            the masks (``instances(i)``); a missing part gives no depth / no detections / no
            masks (keypoints are then labelled by box).
        noise: the degradation parameters (:meth:`OracleNoise.off` for exact ground truth).
        seed: every random draw is a function of (seed, track, frame), so outputs are the
            same for a seed whatever the order frames are accessed in.

    Detections of a frame come in descending score order: true detections (class id of the
    label's type, label's track objects), low-score outputs of missed objects, then false
    positives (class Car, mask = their box minus the pixels of labelled objects, no 3D box).
    """

    def __init__(
        self,
        sequence: Loader | Sequence | str | os.PathLike[str],
        noise: OracleNoise | None = None,
        seed: int = 0,
    ) -> None:
        if int(seed) < 0:
            raise ValueError(f"seed: expected a non-negative integer, got {seed}")
        super().__init__(sequence)
        self.noise = noise if noise is not None else OracleNoise()
        self.seed = int(seed)
        self._width, self._height = int(self.camera.width), int(self.camera.height)
        self._labels = tracked_labels(self.source.gt_labels)
        self._tracks: dict[int, TrackNoise] = {}
        self._depth_field: DepthErrorField | None = None
        depth = self.noise.depth
        if depth is not None and depth.abs_rel > 0:
            self._depth_field = DepthErrorField(
                depth, self._n, self._width, self._height, self.seed
            )

    # ------------------------------------------------------------------ depth

    def depth(self, i: int) -> npt.NDArray[np.float32] | None:
        """The degraded depth of frame ``i`` (None when the sequence has no depth)."""
        gt = self.source.depth(i)
        if gt is None:
            return None
        params = self.noise.depth
        if params is None:
            return gt.astype(np.float32)
        log_error = self._depth_field.log_error(i) if self._depth_field is not None else None
        return degrade_depth(gt, log_error, params)

    # ------------------------------------------------------------------ detections

    def track_noise(self, track_id: int) -> TrackNoise:
        """The noise of one track over the whole sequence (drawn once, then cached)."""
        cached = self._tracks.get(track_id)
        if cached is not None:
            return cached
        rows = self._labels.select(self._labels.track_id == track_id)
        misses = self.noise.misses
        if misses is not None and len(rows):
            recall = misses.recall(rows.bbox[:, 3] - rows.bbox[:, 1], rows.truncated, rows.occluded)
        else:
            recall = np.ones(len(rows))
        noise = make_track_noise(self.noise, self.seed, track_id, self._n, rows.frame, recall)
        self._tracks[track_id] = noise
        return noise

    def raw_detections(self, i: int) -> RawDetections:
        """The degraded detections of frame ``i`` (no masks when the source has no instance
        maps: the engine then labels keypoints by box)."""
        noise = self.noise
        rows = self._labels.for_frame(i)
        ids = self.source.instances(i)
        if ids is not None:
            classes, instances = decode_instances(ids)
            objects = (classes > 0) & (np.asarray(ids) != MOTS_IGNORE)
        w, h = self._width, self._height
        boxes: list[FloatArray] = []
        scores: list[float] = []
        labels: list[int] = []
        masks: list[npt.NDArray[np.bool_] | None] = []
        boxes3d: list[FloatArray] = []
        for k in range(len(rows)):
            tid = int(rows.track_id[k])
            mask = np.zeros((h, w), dtype=bool)
            if ids is not None:
                mask = objects & (instances == tid)
                if int(mask.sum()) < noise.min_visible_pixels:
                    continue
            tn = self.track_noise(tid)
            score = 1.0
            if noise.scores is not None:
                score = float(noise.scores.from_normal(tn.score_normal[i], True))
            if tn.missed[i]:
                assert noise.misses is not None
                if tn.u_low[i] >= noise.misses.low_score_share or noise.scores is None:
                    continue
                # the detector still fires, below the system's threshold
                score = float(noise.scores.low(tn.u_low[i] / noise.misses.low_score_share))
            box = rows.bbox[k].astype(np.float64).copy()
            if noise.boxes2d is not None:
                height = max(box[3] - box[1], 1.0)
                occluded = rows.occluded[k] >= 1 or rows.truncated[k] > 0
                scale = noise.boxes2d.occluded_scale if occluded else 1.0
                box = box + height * scale * tn.box2d[i]
                box[[0, 2]] = np.clip(box[[0, 2]], 0.0, w)
                box[[1, 3]] = np.clip(box[[1, 3]], 0.0, h)
                box[2] = max(box[2], box[0] + 1.0)
                box[3] = max(box[3], box[1] + 1.0)
            if noise.masks is not None:
                mask = morph_mask(mask, int(tn.mask_px[i]))
            # Mask R-CNN pastes each mask inside its own box: a noisy box crops its mask.
            mask = crop_to_box(mask, box)
            box3d = self._degrade_box3d(rows.boxes3d[k], tn, i)
            boxes.append(box)
            scores.append(score)
            labels.append(CLASS_IDS[str(rows.type[k])])
            masks.append(mask)
            boxes3d.append(box3d)
        self._add_false_positives(i, ids, boxes, scores, labels, masks, boxes3d)
        order = np.argsort(-np.asarray(scores, dtype=np.float64), kind="stable")
        n = len(boxes)
        return RawDetections(
            boxes=np.asarray(boxes, dtype=np.float64).reshape(n, 4)[order],
            scores=np.asarray(scores, dtype=np.float64).reshape(n)[order],
            labels=np.asarray(labels, dtype=np.int32).reshape(n)[order],
            masks=None if ids is None else [masks[k] for k in order],
            boxes3d=np.asarray(boxes3d, dtype=np.float64).reshape(n, 7)[order],
        )

    def _degrade_box3d(self, box: FloatArray, tn: TrackNoise, i: int) -> FloatArray:
        params = self.noise.boxes3d
        box = np.asarray(box, dtype=np.float64).copy()
        if params is None or not np.all(np.isfinite(box)):
            return box
        x, y, z, hh, ww, ll, ry = box
        centre = np.array([x, y - hh / 2.0, z])
        e_ray, e_x, e_y = tn.center[i]
        centre = centre * (1.0 + params.depth_rel_sd * e_ray)
        centre[0] += params.lateral_rel_sd * abs(z) * e_x
        centre[1] += params.lateral_rel_sd * abs(z) * e_y
        dims = np.array([hh, ww, ll]) * np.exp(params.size_rel_sd * tn.size[i])
        yaw = ry + math.radians(params.yaw_sd_deg) * tn.yaw[i] + (math.pi if tn.flip[i] else 0.0)
        yaw = float(wrap_angle(yaw))
        bottom = centre + np.array([0.0, dims[0] / 2.0, 0.0])
        return np.array([*bottom, *dims, yaw], dtype=np.float64)

    def _add_false_positives(
        self,
        i: int,
        ids: npt.NDArray[np.uint16] | None,
        boxes: list[FloatArray],
        scores: list[float],
        labels: list[int],
        masks: list[npt.NDArray[np.bool_] | None],
        boxes3d: list[FloatArray],
    ) -> None:
        fp = self.noise.false_positives
        if fp is None or fp.rate <= 0:
            return
        w, h = self._width, self._height
        rng = keyed_rng(self.seed, STREAM_FALSE_POSITIVE, i)
        count = int(rng.poisson(fp.rate * (w * h) / _KITTI_AREA))
        free = np.ones((h, w), dtype=bool) if ids is None else np.asarray(ids) == 0
        scale = h / 375.0
        for _ in range(count):
            bh = fp.height_median_px * scale * math.exp(fp.height_log_sd * rng.standard_normal())
            bw = bh * fp.aspect_median * math.exp(fp.aspect_log_sd * rng.standard_normal())
            bottom = h * (fp.bottom_mean + fp.bottom_sd * rng.standard_normal())
            left = rng.uniform(-0.5 * bw, w - 0.5 * bw)
            score_normal = rng.standard_normal()
            box = np.array([left, bottom - bh, left + bw, bottom])
            box[[0, 2]] = np.clip(box[[0, 2]], 0.0, w)
            box[[1, 3]] = np.clip(box[[1, 3]], 0.0, h)
            if box[2] - box[0] < 2.0 or box[3] - box[1] < 2.0:
                continue
            mask = np.zeros((h, w), dtype=bool)
            x0, y0 = int(math.floor(box[0])), int(math.floor(box[1]))
            x1, y1 = int(math.ceil(box[2])), int(math.ceil(box[3]))
            mask[y0:y1, x0:x1] = free[y0:y1, x0:x1]
            score = 0.95
            if self.noise.scores is not None:
                score = float(self.noise.scores.from_normal(score_normal, False))
            boxes.append(box)
            scores.append(score)
            labels.append(CLASS_IDS["Car"])
            masks.append(mask if mask.any() else None)  # wholly on objects: no mask
            boxes3d.append(np.full(7, np.nan))
