"""Typed Python face of the C++ geometry in :mod:`motslam._core`.

Lie groups (``SO3``, ``SE3``, ``Sim3``), the pinhole camera and KITTI 3D boxes. Transforms are
named by the frames they map: ``T_wc`` maps camera points to the world, ``T_co`` object points
to the camera. SE3 tangents are ``[v (translation part), omega (rotation part)]``; Sim3 tangents
append ``sigma = log(scale)``. KITTI boxes are ``[x, y, z, h, w, l, ry]`` in the camera frame
with the location at the bottom centre; the object frame sits at the geometric centre with axes
``R_y(ry)``.

float64 inputs are read in place (no copy) whatever their strides; other numeric input is
converted. Wrong shapes raise ``ValueError`` naming the argument and the expected shape.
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
