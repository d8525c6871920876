"""Decoding of DD3D head outputs into KITTI boxes: pure tensor functions.

Conventions of the official code (tridet ``fcos2d.py``, ``fcos3d.py``, ``utils/geometry.py``,
``structures/boxes3d.py``, ``data/datasets/kitti_3d/build.py``,
``evaluators/kitti_3d_evaluator.py``) reproduced here:

- Feature locations are ``(j * stride, i * stride)`` (``FEATURE_LOCATIONS_OFFSET: none``).
- 2D box: ``(x - l, y - t, x + r, y + b)``.
- Projected centre: location + offset; depth: ``raw / (|(1/fx, 1/fy)| * 500)`` (the K^-1
  diagonal, camera-aware depth), clamped to [0.1, 80] m; centre = depth * K^-1 [u, v, 1].
- Size ``(w, l, h) = (tanh(delta) + 1) * canonical size`` of the class (at most twice it;
  floored at 0.1 mm so that a saturated prediction stays a valid box).
- Quaternions are (w, x, y, z). The prediction is allocentric: the egocentric rotation is
  ``R_local_to_cam @ R(q)`` where the local frame has z along the viewing ray of the projected
  centre and y the camera's y made orthogonal to it.
- DD3D's object frame has x along the length, y along the width, z up; a KITTI box with yaw
  ``ry`` has the rotation ``R_y(ry) @ R_x(pi/2)`` and centre = bottom centre - (0, h/2, 0).
  ``ry`` is read back as the official evaluator does: the axis-angle of ``R_x(-pi/2) @ R``,
  with ``ry = -angle`` when the axis points along +z and ``+angle`` otherwise (exact for
  upright boxes; for a tilted prediction it is the full rotation angle, as upstream).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torchvision.ops import batched_nms

from motslam.nets.dd3d import config
from motslam.nets.dd3d.heads import FCOS2DOutputs, FCOS3DOutputs

EPS = 1e-7


def feature_locations(
    height: int,
    width: int,
    stride: int,
    *,
    dtype: torch.dtype = torch.float32,
    device: torch.device | str = "cpu",
) -> torch.Tensor:
    """(H*W, 2) pixel locations ``(x, y) = (j*stride, i*stride)`` of a feature map, row-major."""
    xs = torch.arange(width, dtype=dtype, device=device) * stride
    ys = torch.arange(height, dtype=dtype, device=device) * stride
    grid_y, grid_x = torch.meshgrid(ys, xs, indexing="ij")
    return torch.stack([grid_x.reshape(-1), grid_y.reshape(-1)], dim=1)


def boxes2d_from_ltrb(locations: torch.Tensor, ltrb: torch.Tensor) -> torch.Tensor:
    """(N, 4) boxes ``x1 y1 x2 y2`` from locations (N, 2) and distances ``l t r b`` (N, 4)."""
    x, y = locations[:, 0], locations[:, 1]
    return torch.stack([x - ltrb[:, 0], y - ltrb[:, 1], x + ltrb[:, 2], y + ltrb[:, 3]], dim=1)


def metric_depth(
    depth_raw: torch.Tensor,
    inv_K: torch.Tensor,
    *,
    focal_factor: float = config.DEPTH_FOCAL_FACTOR,
    min_depth: float = config.MIN_DEPTH,
    max_depth: float = config.MAX_DEPTH,
) -> torch.Tensor:
    """Depth (z, metres) from the raw head output: ``raw / (|(Kinv00, Kinv11)| * factor)``,
    clamped to ``[min_depth, max_depth]``. ``inv_K`` is (3, 3) or (N, 3, 3)."""
    inv_K = inv_K.reshape(-1, 3, 3)
    pixel_size = torch.sqrt(inv_K[:, 0, 0] ** 2 + inv_K[:, 1, 1] ** 2)
    return (depth_raw / (pixel_size * focal_factor)).clamp(min_depth, max_depth)


def raw_depth(
    depth: torch.Tensor, inv_K: torch.Tensor, *, focal_factor: float = config.DEPTH_FOCAL_FACTOR
) -> torch.Tensor:
    """The inverse of :func:`metric_depth` (without the clamp)."""
    inv_K = inv_K.reshape(-1, 3, 3)
    pixel_size = torch.sqrt(inv_K[:, 0, 0] ** 2 + inv_K[:, 1, 1] ** 2)
    return depth * pixel_size * focal_factor


def unproject(points: torch.Tensor, depth: torch.Tensor, inv_K: torch.Tensor) -> torch.Tensor:
    """(N, 3) camera points ``depth * K^-1 [u, v, 1]`` of pixels (N, 2) at depths (N,)."""
    rays = _rays(points, inv_K)
    return rays * depth.reshape(-1, 1)


def _rays(points: torch.Tensor, inv_K: torch.Tensor) -> torch.Tensor:
    homogeneous = torch.cat([points, torch.ones_like(points[:, :1])], dim=1)
    return homogeneous @ inv_K.reshape(3, 3).transpose(0, 1)


def normalize_quaternions(quat: torch.Tensor) -> torch.Tensor:
    """Unit quaternions, normalised twice as upstream (the norm clamped at 1e-7 first)."""
    quat = quat / quat.norm(dim=1, keepdim=True).clamp(min=EPS)
    return quat / quat.norm(dim=1, keepdim=True)


def quaternion_to_matrix(quat: torch.Tensor) -> torch.Tensor:
    """(N, 3, 3) rotations of unit quaternions (N, 4) ``(w, x, y, z)``."""
    w, x, y, z = quat.unbind(dim=1)
    rows = [
        1 - 2 * (y * y + z * z),
        2 * (x * y - z * w),
        2 * (x * z + y * w),
        2 * (x * y + z * w),
        1 - 2 * (x * x + z * z),
        2 * (y * z - x * w),
        2 * (x * z - y * w),
        2 * (y * z + x * w),
        1 - 2 * (x * x + y * y),
    ]
    return torch.stack(rows, dim=1).reshape(-1, 3, 3)


def matrix_to_quaternion(R: torch.Tensor) -> torch.Tensor:
    """(N, 4) unit quaternions ``(w, x, y, z)`` with ``w >= 0`` of rotations (N, 3, 3)."""
    m = R.reshape(-1, 3, 3)
    m00, m01, m02 = m[:, 0, 0], m[:, 0, 1], m[:, 0, 2]
    m10, m11, m12 = m[:, 1, 0], m[:, 1, 1], m[:, 1, 2]
    m20, m21, m22 = m[:, 2, 0], m[:, 2, 1], m[:, 2, 2]
    squares = torch.stack(
        [1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22],
        dim=1,
    )
    big = 0.5 * squares.clamp(min=0).sqrt()  # |w|, |x|, |y|, |z|
    four = 4 * big.clamp(min=EPS)
    cand_w = torch.stack(
        [big[:, 0], (m21 - m12) / four[:, 0], (m02 - m20) / four[:, 0], (m10 - m01) / four[:, 0]],
        dim=1,
    )
    cand_x = torch.stack(
        [(m21 - m12) / four[:, 1], big[:, 1], (m01 + m10) / four[:, 1], (m02 + m20) / four[:, 1]],
        dim=1,
    )
    cand_y = torch.stack(
        [(m02 - m20) / four[:, 2], (m01 + m10) / four[:, 2], big[:, 2], (m12 + m21) / four[:, 2]],
        dim=1,
    )
    cand_z = torch.stack(
        [(m10 - m01) / four[:, 3], (m02 + m20) / four[:, 3], (m12 + m21) / four[:, 3], big[:, 3]],
        dim=1,
    )
    candidates = torch.stack([cand_w, cand_x, cand_y, cand_z], dim=1)  # (N, 4 cases, 4)
    best = squares.argmax(dim=1)
    quat = candidates[torch.arange(m.shape[0], device=m.device), best]
    quat = torch.where(quat[:, :1] < 0, -quat, quat)
    return quat / quat.norm(dim=1, keepdim=True)


def local_to_camera(proj_ctr: torch.Tensor, inv_K: torch.Tensor) -> torch.Tensor:
    """(N, 3, 3) rotations from the allocentric (viewing-ray) frame to the camera frame.

    Columns x, y, z: z along the ray through ``proj_ctr``, y = camera y minus its component
    along z (Gram-Schmidt), x = y cross z."""
    ray = _rays(proj_ctr, inv_K)
    z = ray / ray.norm(dim=1, keepdim=True)
    y = torch.tensor([0.0, 1.0, 0.0], dtype=z.dtype, device=z.device) - z[:, 1:2] * z
    y = y / y.norm(dim=1, keepdim=True)
    x = torch.linalg.cross(y, z, dim=1)
    return torch.stack([x, y, z], dim=-1)


def allocentric_to_egocentric(
    quat: torch.Tensor, proj_ctr: torch.Tensor, inv_K: torch.Tensor
) -> torch.Tensor:
    """(N, 3, 3) object-to-camera rotations from allocentric unit quaternions (N, 4)."""
    return local_to_camera(proj_ctr, inv_K) @ quaternion_to_matrix(quat)


def _rx_half_pi(dtype: torch.dtype, device: torch.device) -> torch.Tensor:
    """R_x(pi/2): DD3D object axes (x length, y width, z up) -> KITTI object axes."""
    return torch.tensor(
        [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]], dtype=dtype, device=device
    )


def yaw_to_rotation(ry: torch.Tensor) -> torch.Tensor:
    """(N, 3, 3) DD3D object-to-camera rotations ``R_y(ry) @ R_x(pi/2)`` of KITTI yaws (N,)."""
    c, s = torch.cos(ry), torch.sin(ry)
    zero, one = torch.zeros_like(ry), torch.ones_like(ry)
    R_y = torch.stack([c, zero, s, zero, one, zero, -s, zero, c], dim=1).reshape(-1, 3, 3)
    return R_y @ _rx_half_pi(ry.dtype, ry.device)


def rotation_to_yaw(R: torch.Tensor) -> torch.Tensor:
    """(N,) KITTI ``ry`` of DD3D object-to-camera rotations (N, 3, 3), as the official
    evaluator: axis-angle (angle in [0, pi]) of ``R_x(-pi/2) @ R``; ``-angle`` if the axis has
    a positive z component, else ``+angle``."""
    Rk = _rx_half_pi(R.dtype, R.device).transpose(0, 1) @ R
    skew = torch.stack(
        [Rk[:, 2, 1] - Rk[:, 1, 2], Rk[:, 0, 2] - Rk[:, 2, 0], Rk[:, 1, 0] - Rk[:, 0, 1]], dim=1
    )
    cos_angle = (Rk[:, 0, 0] + Rk[:, 1, 1] + Rk[:, 2, 2] - 1) / 2
    angle = torch.atan2(skew.norm(dim=1) / 2, cos_angle)
    return torch.where(skew[:, 2] > 0, -angle, angle)


#: Smallest reported box side (metres): keeps saturated predictions strictly positive.
MIN_SIZE = 1e-4


def sizes_from_deltas(deltas: torch.Tensor, canonical: torch.Tensor) -> torch.Tensor:
    """(N, 3) sizes ``(w, l, h) = (tanh(delta) + 1) * canonical`` (both (N, 3)).

    Computed as ``2 sigmoid(2 delta)`` (the same function), which, unlike ``tanh + 1`` in
    float32, does not round to 0 for deltas below -9; the result is floored at
    :data:`MIN_SIZE`."""
    return (2.0 * torch.sigmoid(2.0 * deltas) * canonical).clamp(min=MIN_SIZE)


def deltas_from_sizes(sizes: torch.Tensor, canonical: torch.Tensor) -> torch.Tensor:
    """The inverse of :func:`sizes_from_deltas` (sizes strictly between 0 and twice canonical)."""
    return torch.atanh(sizes / canonical - 1.0)


def decode_boxes3d(
    quat: torch.Tensor,
    proj_ctr_offset: torch.Tensor,
    depth_raw: torch.Tensor,
    size_deltas: torch.Tensor,
    locations: torch.Tensor,
    inv_K: torch.Tensor,
    canonical: torch.Tensor,
    *,
    focal_factor: float = config.DEPTH_FOCAL_FACTOR,
    min_depth: float = config.MIN_DEPTH,
    max_depth: float = config.MAX_DEPTH,
) -> torch.Tensor:
    """(N, 7) KITTI boxes ``[x, y, z, h, w, l, ry]`` (location = bottom centre, camera frame).

    Args:
        quat: (N, 4) allocentric quaternions (w, x, y, z), any norm.
        proj_ctr_offset: (N, 2) projected-centre offsets from ``locations`` (pixels).
        depth_raw: (N,) raw depth outputs (after the per-level scale and offset).
        size_deltas: (N, 3) size outputs (after the per-level scale), order (w, l, h).
        locations: (N, 2) feature locations (pixels).
        inv_K: (3, 3) inverse intrinsics of the network input.
        canonical: (N, 3) canonical (w, l, h) of each row's class.
    """
    quat = normalize_quaternions(quat)
    depth = metric_depth(
        depth_raw, inv_K, focal_factor=focal_factor, min_depth=min_depth, max_depth=max_depth
    )
    proj_ctr = proj_ctr_offset + locations
    R = allocentric_to_egocentric(quat, proj_ctr, inv_K)
    centre = unproject(proj_ctr, depth, inv_K)
    wlh = sizes_from_deltas(size_deltas, canonical)
    ry = rotation_to_yaw(R)
    w, length, h = wlh.unbind(dim=1)
    bottom = centre + torch.stack([torch.zeros_like(h), h / 2, torch.zeros_like(h)], dim=1)
    return torch.cat([bottom, torch.stack([h, w, length, ry], dim=1)], dim=1)


@dataclass
class EncodedBoxes3D:
    """Head outputs that decode to given boxes (see :func:`encode_boxes3d`)."""

    quat: torch.Tensor
    proj_ctr_offset: torch.Tensor
    depth_raw: torch.Tensor
    size_deltas: torch.Tensor


def encode_boxes3d(
    boxes: torch.Tensor,
    locations: torch.Tensor,
    K: torch.Tensor,
    canonical: torch.Tensor,
    *,
    focal_factor: float = config.DEPTH_FOCAL_FACTOR,
) -> EncodedBoxes3D:
    """The inverse of :func:`decode_boxes3d`: head outputs at ``locations`` (N, 2) that decode
    to KITTI boxes (N, 7) under intrinsics ``K`` (3, 3) (the targets of DD3D's box loss)."""
    K = K.reshape(3, 3)
    inv_K = torch.linalg.inv(K)
    x, y, z, h, w, length, ry = boxes.unbind(dim=1)
    centre = torch.stack([x, y - h / 2, z], dim=1)
    projected = centre @ K.transpose(0, 1)
    proj_ctr = projected[:, :2] / projected[:, 2:3]
    R_ego = yaw_to_rotation(ry)
    R_alloc = local_to_camera(proj_ctr, inv_K).transpose(1, 2) @ R_ego
    return EncodedBoxes3D(
        quat=matrix_to_quaternion(R_alloc),
        proj_ctr_offset=proj_ctr - locations,
        depth_raw=raw_depth(z, inv_K, focal_factor=focal_factor),
        size_deltas=deltas_from_sizes(torch.stack([w, length, h], dim=1), canonical),
    )


@dataclass
class RawDetections:
    """Detections of one image in network-input pixels, best 3D score first.

    Attributes:
        boxes2d: (N, 4) FCOS 2D boxes ``x1 y1 x2 y2``.
        boxes3d: (N, 7) KITTI boxes ``[x, y, z, h, w, l, ry]``.
        scores2d: (N,) ``sqrt(sigmoid(cls) * sigmoid(centerness))``.
        scores3d: (N,) ``scores2d * sigmoid(conf3d)`` (the official KITTI score).
        labels: (N,) DD3D class indices (0 = Car, ...).
        levels: (N,) FPN level of each detection.
    """

    boxes2d: torch.Tensor
    boxes3d: torch.Tensor
    scores2d: torch.Tensor
    scores3d: torch.Tensor
    labels: torch.Tensor
    levels: torch.Tensor

    def select(self, keep: torch.Tensor) -> RawDetections:
        """The rows picked by an index or mask tensor."""
        return RawDetections(
            self.boxes2d[keep],
            self.boxes3d[keep],
            self.scores2d[keep],
            self.scores3d[keep],
            self.labels[keep],
            self.levels[keep],
        )


def _per_class(x: torch.Tensor, components: int, num_classes: int) -> torch.Tensor:
    """(K*C, H, W) -> (H*W, K, C) (channel = component * C + class)."""
    return x.permute(1, 2, 0).reshape(-1, components, num_classes)


def decode_detections(
    out2d: FCOS2DOutputs,
    out3d: FCOS3DOutputs,
    strides: tuple[int, ...],
    K: torch.Tensor,
    canonical_sizes: torch.Tensor,
    *,
    image: int = 0,
    pre_nms_thresh: float = config.PRE_NMS_THRESH,
    pre_nms_topk: int = config.PRE_NMS_TOPK,
    nms_thresh: float = config.NMS_THRESH,
    post_nms_topk: int = config.POST_NMS_TOPK,
    focal_factor: float = config.DEPTH_FOCAL_FACTOR,
    min_depth: float = config.MIN_DEPTH,
    max_depth: float = config.MAX_DEPTH,
) -> RawDetections:
    """Official DD3D inference for batch item ``image``: per level, keep (location, class)
    pairs whose ``sigmoid(cls) * sigmoid(ctr)`` exceeds ``pre_nms_thresh`` (at most
    ``pre_nms_topk``); decode 2D and 3D boxes; per-class NMS of the 2D boxes ranked by the 3D
    score; keep the ``post_nms_topk`` best by 2D score (ties kept, as upstream).

    ``K`` (3, 3) is the intrinsics of the network input; ``canonical_sizes`` (C, 3) (w, l, h).
    """
    inv_K = torch.linalg.inv(K.reshape(3, 3).to(torch.float64)).to(canonical_sizes.dtype)
    num_classes = canonical_sizes.shape[0]
    parts: list[RawDetections] = []
    for level, stride in enumerate(strides):
        logits = out2d.logits[level][image]
        height, width = logits.shape[-2:]
        locations = feature_locations(
            height, width, stride, dtype=logits.dtype, device=logits.device
        )
        scores = torch.sigmoid(_per_class(logits, 1, num_classes)[:, 0])
        ctr = torch.sigmoid(out2d.centerness[level][image].reshape(-1))
        scores = scores * ctr[:, None]
        candidates = (scores > pre_nms_thresh).nonzero()
        loc_idx, cls_idx = candidates[:, 0], candidates[:, 1]
        cand_scores = scores[loc_idx, cls_idx]
        if cand_scores.numel() > pre_nms_topk:
            cand_scores, top = cand_scores.topk(pre_nms_topk, sorted=False)
            loc_idx, cls_idx = loc_idx[top], cls_idx[top]
        ltrb = out2d.box2d_reg[level][image].permute(1, 2, 0).reshape(-1, 4)[loc_idx]
        locs = locations[loc_idx]
        quat = _per_class(out3d.quat[level][image], 4, num_classes)[loc_idx, :, cls_idx]
        ctr_off = _per_class(out3d.proj_ctr[level][image], 2, num_classes)[loc_idx, :, cls_idx]
        depth = _per_class(out3d.depth[level][image], 1, num_classes)[loc_idx, 0, cls_idx]
        size = _per_class(out3d.size[level][image], 3, num_classes)[loc_idx, :, cls_idx]
        conf = torch.sigmoid(
            _per_class(out3d.conf[level][image], 1, num_classes)[loc_idx, 0, cls_idx]
        )
        boxes3d = decode_boxes3d(
            quat,
            ctr_off,
            depth,
            size,
            locs,
            inv_K,
            canonical_sizes[cls_idx],
            focal_factor=focal_factor,
            min_depth=min_depth,
            max_depth=max_depth,
        )
        scores2d = cand_scores.sqrt()
        parts.append(
            RawDetections(
                boxes2d=boxes2d_from_ltrb(locs, ltrb),
                boxes3d=boxes3d,
                scores2d=scores2d,
                scores3d=scores2d * conf,
                labels=cls_idx,
                levels=torch.full_like(cls_idx, level),
            )
        )
    dets = RawDetections(
        *(torch.cat([getattr(p, f) for p in parts]) for f in RawDetections.__dataclass_fields__)
    )
    if nms_thresh > 0 and dets.labels.numel() > 0:
        dets = dets.select(batched_nms(dets.boxes2d, dets.scores3d, dets.labels, nms_thresh))
    n = dets.labels.numel()
    if n > post_nms_topk > 0:
        kth = torch.kthvalue(dets.scores2d, n - post_nms_topk + 1).values
        dets = dets.select(dets.scores2d >= kth)
    order = torch.argsort(dets.scores3d, descending=True, stable=True)
    return dets.select(order)


def canonical_sizes_tensor(
    dtype: torch.dtype = torch.float32, device: torch.device | str = "cpu"
) -> torch.Tensor:
    """(5, 3) canonical (w, l, h) of the KITTI classes, in DD3D's class order."""
    return torch.tensor(config.CANONICAL_BOX3D_SIZES, dtype=dtype, device=device)


__all__ = [
    "EncodedBoxes3D",
    "RawDetections",
    "allocentric_to_egocentric",
    "boxes2d_from_ltrb",
    "canonical_sizes_tensor",
    "decode_boxes3d",
    "decode_detections",
    "deltas_from_sizes",
    "encode_boxes3d",
    "feature_locations",
    "local_to_camera",
    "matrix_to_quaternion",
    "metric_depth",
    "normalize_quaternions",
    "quaternion_to_matrix",
    "raw_depth",
    "rotation_to_yaw",
    "sizes_from_deltas",
    "unproject",
    "yaw_to_rotation",
]
