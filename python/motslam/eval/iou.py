"""Box overlaps: 2D IoU (:mod:`motslam.geometry`'s), bird's-eye-view IoU and rotated 3D IoU
of KITTI boxes.

3D boxes are KITTI-convention rows ``[x, y, z, h, w, l, ry]`` in the camera frame (y down):
``(x, y, z)`` is the bottom centre, the box spans ``[y - h, y]`` in height, the length ``l``
lies along the box's x axis and the width ``w`` along its z axis, rotated by ``ry`` about the
camera y axis. The bird's-eye-view (BEV) footprint is the box's bottom face in the camera
x-z plane; the 3D overlap is the footprint intersection area times the height overlap, as the
KITTI devkit computes it.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import shapely

from motslam._core import box3d_corners
from motslam.geometry import ioa_2d, iou_2d, overlaps_2d

__all__ = ["bev_footprints", "ioa_2d", "iou_2d", "iou_3d", "iou_bev", "overlaps_2d"]

FloatArray = npt.NDArray[np.float64]


def _as_boxes(boxes: npt.ArrayLike, width: int, name: str) -> FloatArray:
    arr = np.asarray(boxes, dtype=np.float64)
    if arr.ndim == 1 and arr.shape[0] == width:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{name} must have shape (N, {width}), got {arr.shape}")
    return arr


def bev_footprints(boxes3d: npt.ArrayLike) -> FloatArray:
    """The BEV footprint corners of KITTI 3D boxes.

    Args:
        boxes3d: (N, 7) ``[x, y, z, h, w, l, ry]`` camera frame.

    Returns:
        (N, 4, 2) corners ``(x, z)`` of the bottom face, in the order of
        :func:`motslam._core.box3d_corners` (a simple polygon).
    """
    b = _as_boxes(boxes3d, 7, "boxes3d")
    if b.shape[0] == 0:
        return np.zeros((0, 4, 2))
    corners = np.asarray(box3d_corners(np.ascontiguousarray(b)), dtype=np.float64)
    return corners[:, :4][:, :, [0, 2]]


def _polygons(boxes3d: FloatArray) -> npt.NDArray[np.object_]:
    valid = np.all(np.isfinite(boxes3d), axis=1)
    polys = np.full(boxes3d.shape[0], None, dtype=object)
    if np.any(valid):
        polys[valid] = shapely.polygons(bev_footprints(boxes3d[valid]))
    return polys


def _bev_intersection(a: FloatArray, b: FloatArray) -> FloatArray:
    pa = _polygons(a)
    pb = _polygons(b)
    inter = np.zeros((a.shape[0], b.shape[0]))
    for i, poly_a in enumerate(pa):
        if poly_a is None:
            continue
        ok = np.array([p is not None for p in pb], dtype=bool)
        if not np.any(ok):
            continue
        inter[i, ok] = shapely.area(shapely.intersection(poly_a, pb[ok]))
    return inter


def iou_bev(boxes_a: npt.ArrayLike, boxes_b: npt.ArrayLike) -> FloatArray:
    """Pairwise bird's-eye-view IoU of rotated KITTI 3D boxes (footprints in the x-z plane).

    Args:
        boxes_a: (N, 7) ``[x, y, z, h, w, l, ry]``.
        boxes_b: (M, 7) likewise.

    Returns:
        (N, M) IoU in [0, 1]; 0 for rows with a NaN.
    """
    a = _as_boxes(boxes_a, 7, "boxes_a")
    b = _as_boxes(boxes_b, 7, "boxes_b")
    inter = _bev_intersection(a, b)
    area_a = (a[:, 4] * a[:, 5])[:, None]
    area_b = (b[:, 4] * b[:, 5])[None, :]
    union = area_a + area_b - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return np.nan_to_num(iou, nan=0.0)


def iou_3d(boxes_a: npt.ArrayLike, boxes_b: npt.ArrayLike) -> FloatArray:
    """Pairwise rotated 3D IoU of KITTI 3D boxes.

    The intersection volume is the BEV footprint intersection (shapely) times the overlap of
    the height intervals ``[y - h, y]`` (y down), which is exact for boxes rotated about y only.

    Args:
        boxes_a: (N, 7) ``[x, y, z, h, w, l, ry]``.
        boxes_b: (M, 7) likewise.

    Returns:
        (N, M) IoU in [0, 1]; 0 for rows with a NaN.
    """
    a = _as_boxes(boxes_a, 7, "boxes_a")
    b = _as_boxes(boxes_b, 7, "boxes_b")
    inter_bev = _bev_intersection(a, b)
    top = np.maximum(a[:, None, 1] - a[:, None, 3], b[None, :, 1] - b[None, :, 3])
    bottom = np.minimum(a[:, None, 1], b[None, :, 1])
    inter = inter_bev * np.clip(bottom - top, 0.0, None)
    vol_a = (a[:, 3] * a[:, 4] * a[:, 5])[:, None]
    vol_b = (b[:, 3] * b[:, 4] * b[:, 5])[None, :]
    union = vol_a + vol_b - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return np.nan_to_num(iou, nan=0.0)
