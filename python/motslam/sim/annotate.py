"""Ground-truth labels of a rendered frame: 3D box, 2D box, truncation, occlusion, alpha.

For each object the 3D box comes from its pose and size (KITTI convention: location = bottom
centre in the camera frame, ``ry`` the yaw about camera y). The 2D box is the projected 3D box
clipped to the image ``[0, W] x [0, H]`` (``motslam._core.project_box3d``).
Truncation is the fraction of the projected 3D box's area (near-plane clipped at z = 0.1 m, not
clipped to the image) that lies outside the image. Occlusion compares the object's visible
pixels in the scene with the pixels it covers when rendered alone:

==========  ===============================  ===========================
level       visible fraction ``f``           KITTI meaning
==========  ===============================  ===========================
0           ``f >= 0.95``                    fully visible
1           ``0.5 <= f < 0.95``              partly occluded
2           ``0 < f < 0.5``                  largely occluded
==========  ===============================  ===========================

An object with no visible pixel gets no label row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from motslam import _core
from motslam.geometry import wrap_angle

Array = npt.NDArray[np.float64]

NEAR_Z = 0.1
#: Lower bounds of the visible fraction for occlusion levels 0 and 1.
OCCLUSION_VISIBLE = (0.95, 0.5)


@dataclass
class ObjectLabel:
    """One label row (before writing): box3d ``[x, y, z, h, w, l, ry]``, ``bbox`` x1 y1 x2 y2."""

    box3d: Array
    bbox: Array
    truncated: float
    occluded: int
    alpha: float
    visible_pixels: int


def box3d_from_pose(T_co: Array, dims: Array) -> Array:
    """KITTI box ``[x, y, z, h, w, l, ry]`` of an object at centre pose ``T_co`` (4,4)
    (``motslam._core.pose_to_box3d``)."""
    out = _core.pose_to_box3d(T_co[None].astype(np.float64), np.asarray(dims, np.float64)[None])
    return np.asarray(out, dtype=np.float64)[0]


def cuboid_corners(T_co: Array, dims: Array) -> Array:
    """The 8 corners (8,3) in the camera frame, KITTI devkit order (``motslam._core``)."""
    box = box3d_from_pose(T_co, dims)
    return np.asarray(_core.box3d_corners(box[None]), dtype=np.float64)[0]


_EDGES = (
    (0, 1),
    (1, 2),
    (2, 3),
    (3, 0),
    (4, 5),
    (5, 6),
    (6, 7),
    (7, 4),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
)


def projected_extent(corners_c: Array, K: Array) -> Array | None:
    """Bounding box x1 y1 x2 y2 of the projected box, clipped at the near plane z = 0.1 m only
    (it may extend past the image); None when the box lies wholly behind the near plane."""
    pts = [c for c in corners_c if c[2] >= NEAR_Z]
    for a, b in _EDGES:
        za, zb = corners_c[a, 2], corners_c[b, 2]
        if (za - NEAR_Z) * (zb - NEAR_Z) < 0:
            s = (NEAR_Z - za) / (zb - za)
            pts.append(corners_c[a] + s * (corners_c[b] - corners_c[a]))
    if not pts:
        return None
    p = np.array(pts) @ K.T
    uv = p[:, :2] / p[:, 2:3]
    return np.array([uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()])


def clip_box(box: Array, width: int, height: int) -> Array:
    """``box`` clipped to the image ``[0, width] x [0, height]`` (as ``project_box3d``)."""
    return np.array(
        [
            np.clip(box[0], 0, width),
            np.clip(box[1], 0, height),
            np.clip(box[2], 0, width),
            np.clip(box[3], 0, height),
        ]
    )


def truncation(extent: Array, width: int, height: int) -> float:
    """Fraction of the area of ``extent`` (x1 y1 x2 y2) outside the image."""
    area = max(0.0, extent[2] - extent[0]) * max(0.0, extent[3] - extent[1])
    if area <= 0.0:
        return 0.0
    c = clip_box(extent, width, height)
    inside = max(0.0, c[2] - c[0]) * max(0.0, c[3] - c[1])
    return float(np.clip(1.0 - inside / area, 0.0, 1.0))


def occlusion_level(visible: int, alone: int) -> int:
    """KITTI occlusion level from visible and alone pixel counts (3 when alone is 0)."""
    if alone <= 0:
        return 3
    f = visible / alone
    if f >= OCCLUSION_VISIBLE[0]:
        return 0
    if f >= OCCLUSION_VISIBLE[1]:
        return 1
    return 2


def _project_box3d(box3d: Array, K: Array, width: int, height: int) -> Array:
    """The 2D box of a 3D box, clipped to the image (``motslam._core.project_box3d``)."""
    cam = _core.PinholeCamera(
        float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), width, height
    )
    out = _core.project_box3d(box3d[None, :].astype(np.float64), cam, NEAR_Z)
    return np.asarray(out, dtype=np.float64)[0]


def label_object(
    T_co: Array, dims: Array, K: Array, width: int, height: int, visible: int, alone: int
) -> ObjectLabel | None:
    """The label of one object, or None when it is not visible (no pixel) or has no 2D box."""
    if visible <= 0:
        return None
    box3d = box3d_from_pose(T_co, dims)
    extent = projected_extent(cuboid_corners(T_co, dims), K)
    if extent is None:
        return None
    bbox = _project_box3d(box3d, K, width, height)
    if not np.all(np.isfinite(bbox)):
        return None
    x, z = box3d[0], box3d[2]
    alpha = float(wrap_angle(box3d[6] - math.atan2(x, z)))
    return ObjectLabel(
        box3d=box3d,
        bbox=bbox,
        truncated=truncation(extent, width, height),
        occluded=occlusion_level(visible, alone),
        alpha=alpha,
        visible_pixels=int(visible),
    )
