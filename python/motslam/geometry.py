"""Typed Python face of the C++ geometry in :mod:`motslam._core`.

Lie groups (``SO3``, ``SE3``, ``Sim3``), the pinhole camera and KITTI 3D boxes. Transforms are
named by the frames they map: ``T_wc`` maps camera points to the world, ``T_co`` object points
to the camera. SE3 tangents are ``[v (translation part), omega (rotation part)]``; Sim3 tangents
append ``sigma = log(scale)``. KITTI boxes are ``[x, y, z, h, w, l, ry]`` in the camera frame
with the location at the bottom centre; the object frame sits at the geometric centre with axes
``R_y(ry)``.

float64 inputs are read in place (no copy) whatever their strides; other numeric input is
converted. Wrong shapes raise ``ValueError`` naming the argument and the expected shape.

2D boxes ``x1 y1 x2 y2`` (pixels): :func:`overlaps_2d`, :func:`iou_2d`, :func:`ioa_2d`, the one
2D overlap of the package (evaluation, front-ends and noise fitting use it).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from motslam._core import SE3, SO3, PinholeCamera, Sim3
from motslam._core import box3d_corners as _box3d_corners
from motslam._core import box3d_to_pose as _box3d_to_pose
from motslam._core import pose_to_box3d as _pose_to_box3d
from motslam._core import project_box3d as _project_box3d

__all__ = [
    "SO3",
    "SE3",
    "Sim3",
    "PinholeCamera",
    "box3d_corners",
    "box3d_to_pose",
    "pose_to_box3d",
    "project_box3d",
    "wrap_angle",
    "ioa_2d",
    "iou_2d",
    "overlaps_2d",
]


def box3d_corners(boxes: ArrayLike) -> NDArray[np.float64]:
    """Corners (N, 8, 3) in the camera frame of KITTI boxes (N, 7), KITTI devkit order."""
    return np.asarray(_box3d_corners(boxes))


def box3d_to_pose(boxes: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(T_co (N, 4, 4), dims (N, 3) [h, w, l])`` of KITTI boxes (N, 7); NaN rows stay NaN."""
    T_co, dims = _box3d_to_pose(boxes)
    return np.asarray(T_co), np.asarray(dims)


def pose_to_box3d(T_co: ArrayLike, dims: ArrayLike) -> NDArray[np.float64]:
    """KITTI boxes (N, 7) from object poses T_co (N, 4, 4) and dims (N, 3) [h, w, l]."""
    return np.asarray(_pose_to_box3d(T_co, dims))


def project_box3d(
    boxes: ArrayLike, camera: PinholeCamera, near_z: float = 0.1
) -> NDArray[np.float64]:
    """2D boxes (N, 4) x1y1x2y2 of projected KITTI boxes (N, 7), clipped at z = near_z and to
    the image; NaN rows when nothing is visible."""
    return np.asarray(_project_box3d(boxes, camera, near_z))


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64]:
    """Angles wrapped to (-pi, pi] (KITTI's range for ``ry`` and ``alpha``)."""
    a = np.asarray(angle, dtype=np.float64)
    out = np.asarray(np.mod(a + np.pi, 2.0 * np.pi) - np.pi, dtype=np.float64)
    return np.where(out == -np.pi, np.pi, out)


def _as_boxes(boxes: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(boxes, dtype=np.float64)
    if arr.ndim == 1 and arr.shape[0] == 4:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise ValueError(f"{name} must have shape (N, 4), got {arr.shape}")
    return arr


def overlaps_2d(
    boxes_a: ArrayLike, boxes_b: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``(intersection (N, M), area_a (N,), area_b (M,))`` of 2D boxes ``x1 y1 x2 y2``."""
    a = _as_boxes(boxes_a, "boxes_a")
    b = _as_boxes(boxes_b, "boxes_b")
    return _intersection_2d(a, b), _area_2d(a), _area_2d(b)


def iou_2d(boxes_a: ArrayLike, boxes_b: ArrayLike) -> NDArray[np.float64]:
    """Pairwise IoU of 2D boxes ``x1 y1 x2 y2`` (pixels, continuous coordinates).

    Args:
        boxes_a: (N, 4) boxes.
        boxes_b: (M, 4) boxes.

    Returns:
        (N, M) IoU in [0, 1]; 0 where a box has no area or a coordinate is NaN.
    """
    inter, area_a, area_b = overlaps_2d(boxes_a, boxes_b)
    union = area_a[:, None] + area_b[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return np.nan_to_num(iou, nan=0.0)


def ioa_2d(boxes_a: ArrayLike, regions: ArrayLike) -> NDArray[np.float64]:
    """Pairwise intersection over the area of the first box (KITTI's DontCare test).

    Args:
        boxes_a: (N, 4) boxes ``x1 y1 x2 y2``.
        regions: (M, 4) regions ``x1 y1 x2 y2``.

    Returns:
        (N, M) ``area(a & r) / area(a)``; 0 where ``a`` has no area.
    """
    a = _as_boxes(boxes_a, "boxes_a")
    r = _as_boxes(regions, "regions")
    inter = _intersection_2d(a, r)
    area_a = _area_2d(a)[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        ioa = np.where(area_a > 0, inter / area_a, 0.0)
    return np.nan_to_num(ioa, nan=0.0)


def _area_2d(b: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.clip(b[:, 2] - b[:, 0], 0.0, None) * np.clip(b[:, 3] - b[:, 1], 0.0, None)


def _intersection_2d(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    iw = np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0])
    ih = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1])
    return np.clip(iw, 0.0, None) * np.clip(ih, 0.0, None)
