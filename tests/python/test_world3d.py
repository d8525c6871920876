"""World-frame 3D association (Config.association "world3d", issue 18): the engine's 3D GIoU
against shapely on random oriented boxes, its 3D Kalman filter against filterpy's KalmanFilter
on the same matrices (AB3DMOT's model, with AB3DMOT's yaw correction written as its
reference does), the camera -> world box transform, the bound tracker, and the setting itself.
The tracker's rules (crossing pair, low-score stage, archive) are in
tests/cpp/objects/test_world3d_tracker.cc."""

from __future__ import annotations

import math

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from shapely.geometry import MultiPoint, Polygon

from motslam import _core
from motslam.config_file import config_from_dict, config_to_dict


def _bev(b: np.ndarray) -> Polygon:
    """The bird's-eye rectangle (x, z) of [x, y, z, yaw, l, w, h], rot_y's sense."""
    c, s = math.cos(b[3]), math.sin(b[3])
    pts = []
    for dx, dz in ((1, 1), (1, -1), (-1, -1), (-1, 1)):
        ox, oz = dx * b[4] / 2, dz * b[5] / 2
        pts.append((b[0] + c * ox + s * oz, b[2] - s * ox + c * oz))
    return Polygon(pts)


def _giou_shapely(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    pa, pb = _bev(a), _bev(b)
    lo = max(a[1] - a[6] / 2, b[1] - b[6] / 2)
    hi = min(a[1] + a[6] / 2, b[1] + b[6] / 2)
    inter = pa.intersection(pb).area * max(0.0, hi - lo)
    union = a[4] * a[5] * a[6] + b[4] * b[5] * b[6] - inter
    hull = MultiPoint(list(pa.exterior.coords) + list(pb.exterior.coords)).convex_hull.area
    span = max(a[1] + a[6] / 2, b[1] + b[6] / 2) - min(a[1] - a[6] / 2, b[1] - b[6] / 2)
    enclosing = hull * span
    return inter / union, inter / union - (enclosing - union) / enclosing


def test_giou_3d_matches_shapely_on_random_boxes() -> None:
    rng = np.random.default_rng(18)
    overlapping = 0
    for _ in range(500):
        a = np.r_[rng.uniform(-2, 2, 3), rng.uniform(-np.pi, np.pi), rng.uniform(0.5, 5, 3)]
        b = np.r_[a[:3] + rng.normal(0, 1.5, 3), rng.uniform(-np.pi, np.pi), rng.uniform(0.5, 5, 3)]
        iou, giou = _giou_shapely(a, b)
        assert _core.iou_3d(a, b) == pytest.approx(iou, abs=1e-9)
        assert _core.giou_3d(a, b) == pytest.approx(giou, abs=1e-9)
        assert _core.giou_3d(b, a) == pytest.approx(giou, abs=1e-9)
        overlapping += iou > 0
    assert overlapping > 200  # most pairs overlap: the clipping is exercised


def _orientation_correction(pre: float, obs: float) -> float:
    """AB3DMOT's model/ab3dmot.py orientation_correction, for the state's yaw."""

    def within(a: float) -> float:
        if a >= np.pi:
            a -= 2 * np.pi
        if a < -np.pi:
            a += 2 * np.pi
        return a

    pre, obs = within(pre), within(obs)
    if np.pi / 2 < abs(obs - pre) < np.pi * 3 / 2:
        pre = within(pre + np.pi)
    if abs(obs - pre) >= np.pi * 3 / 2:
        pre += 2 * np.pi if obs > 0 else -2 * np.pi
    return pre


def _wrap(a: float) -> float:
    return float(math.remainder(a, 2 * math.pi))


def test_box3d_kalman_filter_matches_filterpy() -> None:
    # AB3DMOT's matrices, built as its kalman_filter.py builds them.
    ref = KalmanFilter(dim_x=10, dim_z=7)
    ref.F = np.eye(10)
    ref.F[0, 7] = ref.F[1, 8] = ref.F[2, 9] = 1
    ref.H = np.eye(7, 10)
    ref.P[7:, 7:] *= 1000.0
    ref.P *= 10.0
    ref.Q[7:, 7:] *= 0.01
    for name in ("F", "Q", "P0", "R"):
        theirs = {"F": ref.F, "Q": ref.Q, "P0": ref.P, "R": ref.R}[name]
        assert np.array_equal(getattr(_core.Box3dKalmanFilter, name)(), theirs), name
    rng = np.random.default_rng(5)
    z0 = np.array([3.0, 1.0, 20.0, 3.0, 4.2, 1.8, 1.6])
    ref.x = np.r_[z0, np.zeros(3)].reshape(10, 1)
    ours = _core.Box3dKalmanFilter(z0)
    truth = z0.copy()
    for k in range(60):
        ref.predict()
        ref.x[3, 0] = _wrap(ref.x[3, 0])
        ours.predict()
        np.testing.assert_allclose(ours.x, ref.x.ravel(), rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(ours.P, ref.P, rtol=1e-10, atol=1e-9)
        truth[:3] += [0.8, 0.0, -0.3]
        truth[3] = _wrap(truth[3] + 0.02)  # turning through the +-pi seam
        z = truth + rng.normal(0, [0.2, 0.05, 0.2, 0.05, 0.1, 0.05, 0.05])
        if k % 7 == 3:
            z[3] = _wrap(z[3] + np.pi)  # a flipped heading
        z[3] = _wrap(z[3])
        ref.x[3, 0] = _orientation_correction(ref.x[3, 0], z[3])
        ref.update(z.reshape(7, 1))
        ref.x[3, 0] = _wrap(ref.x[3, 0])
        ours.update(z)
        np.testing.assert_allclose(ours.x, ref.x.ravel(), rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(ours.P, ref.P, rtol=1e-10, atol=1e-9)
    assert ours.x[7] == pytest.approx(0.8, abs=0.1)


def test_world_box_moves_the_centre_and_heading() -> None:
    # KITTI box: bottom centre (1, 1.5, 10), h 1.5, yaw 0.3; the camera turned by 0.2 about y.
    box_c = np.array([1.0, 1.5, 10.0, 1.5, 1.8, 4.0, 0.3])
    T_wc = _core.SE3.exp(np.array([5.0, 0.0, 2.0, 0.0, 0.2, 0.0]))
    w = _core.world_box(box_c, T_wc)
    centre_c = np.array([1.0, 1.5 - 0.75, 10.0])
    R, t = T_wc.matrix()[:3, :3], T_wc.matrix()[:3, 3]
    np.testing.assert_allclose(w[:3], R @ centre_c + t, atol=1e-12)
    assert w[3] == pytest.approx(0.5, abs=1e-12)
    np.testing.assert_allclose(w[4:], [4.0, 1.8, 1.5])


def test_bound_tracker_keeps_ids_through_a_crossing_with_occlusion() -> None:
    # A near car and a far one cross in the image, 1.5 m per frame each way; the far one is
    # hidden for two frames at the crossing and coasts on its filter (max_age 2).
    camera = _core.PinholeCamera(721.5377, 721.5377, 609.5593, 172.854, 1242, 375)
    tracker = _core.World3dTracker(_core.World3dOptions(min_hits=0, max_age=2))
    for f in range(14):
        b3 = np.array(
            [
                [-7.0 + 1.5 * f, 1.6, 12.0, 1.5, 1.8, 4.0, 0.0],
                [7.0 - 1.5 * f, 1.6, 13.0, 1.5, 1.8, 4.0, 0.0],
            ]
        )
        if f in (4, 5):
            b3 = b3[:1]
        boxes = np.asarray(_core.project_box3d(b3, camera))
        tracks = tracker.update(
            boxes, np.full(len(b3), 0.95), np.ones(len(b3), int), b3, _core.SE3()
        )
        tracker.fuse(_core.SE3())
        matched = sorted(
            (t for t in tracks if t.detection_index >= 0), key=lambda t: t.detection_index
        )
        assert [t.track_id for t in matched] == [1, 2][: len(b3)], f"frame {f}"
        far = tracker.world_box_of(2)
        assert far is not None and far[0] == pytest.approx(7.0 - 1.5 * f, abs=0.6 if f > 2 else 1.6)


def test_association_setting() -> None:
    cfg = _core.Config()
    assert cfg.association == "sort2d"
    cfg.association = "world3d"
    again = config_from_dict(config_to_dict(cfg))
    assert again.association == "world3d"
    with pytest.raises(ValueError, match="association"):
        cfg.association = "sort3d"
    cfg.world3d_giou_threshold = 1.5
    with pytest.raises(ValueError, match="world3d_giou_threshold"):
        cfg.check()
