"""The numbers behind the pictures: projected box edges, overlay pixels, objects placed in the
world, per-pose APE against evo's, alignment, and the GIF writer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from scipy.spatial.transform import Rotation

from motslam import PinholeCamera
from motslam.data import TrackingLabels
from motslam.eval import evaluate_trajectory
from motslam.eval.trajectory import STRAIGHT_PATH_METHOD
from motslam.frame import Detections
from motslam.viz import draw_overlay, plot_trajectory, projected_box_edges, write_gif
from motslam.viz.align import align_sim3, associate
from motslam.viz.overlay import BACKGROUND_COLOUR, FOREGROUND_COLOUR, id_colour
from motslam.viz.report import orb_keypoints_by_mask
from motslam.viz.topdown import objects_in_world
from motslam.viz.trajectory import ape_per_pose

CAM = PinholeCamera(200.0, 200.0, 160.0, 60.0, 320, 120)


def _labels(
    boxes3d: np.ndarray, bbox: np.ndarray, track_ids: list[int], frame: int = 0
) -> TrackingLabels:
    n = len(track_ids)
    return TrackingLabels(
        frame=np.full(n, frame),
        track_id=np.array(track_ids),
        type=np.array(["Car"] * n),
        truncated=np.zeros(n),
        occluded=np.zeros(n, int),
        alpha=np.zeros(n),
        bbox=bbox,
        dims=boxes3d[:, 3:6],
        location=boxes3d[:, :3],
        ry=boxes3d[:, 6],
        score=np.full(n, 0.9),
    )


def test_projected_edges_hit_the_corners() -> None:
    # a 2 m cube, bottom centre 10 m ahead on the optical axis, unrotated
    box = np.array([[0.0, 1.0, 10.0, 2.0, 2.0, 2.0, 0.0]])
    edges = projected_box_edges(box, CAM)[0]
    assert edges is not None and len(edges) == 12
    pts = np.unique(np.round(np.array([p for e in edges for p in e]), 6), axis=0)
    # corners at x = +-1, y in {1, -1}, z in {9, 11}: u = 160 + 200 x / z, v = 60 + 200 y / z
    expected = {
        (round(160 + 200 * x / z, 6), round(60 + 200 * y / z, 6))
        for x in (-1, 1) for y in (-1, 1) for z in (9, 11)
    }  # fmt: skip
    assert {tuple(p) for p in pts} == expected
    behind = np.array([[0.0, 1.0, 0.5, 2.0, 2.0, 2.0, 0.0], [np.nan] * 7])
    assert projected_box_edges(behind, CAM) == [None, None]


def test_overlay_pixels_have_the_track_and_keypoint_colours() -> None:
    image = np.zeros((120, 320), np.uint8)
    box = np.array([[0.0, 1.0, 10.0, 2.0, 2.0, 2.0, 0.0]])
    tracks = _labels(box, np.array([[100.0, 30.0, 140.0, 70.0]]), [7])
    kp = np.array([[20.0, 100.0], [300.0, 100.0]])
    out = draw_overlay(
        image, CAM, tracks=tracks, keypoints=kp, keypoint_object_ids=np.array([0, 7])
    )
    assert out.shape == (120, 320, 3)
    col = np.array(id_colour(7))
    assert np.all(out[50, 100] == col)  # left edge of the 2D box
    # nearest corner of the 3D box (x = -1, y = 1 (bottom), z = 9) lies on a drawn edge
    u, v = 160 - 200 / 9, 60 + 200 / 9
    patch = out[int(v) - 1 : int(v) + 2, int(u) - 1 : int(u) + 2].reshape(-1, 3)
    assert np.any(np.all(patch == col, axis=1))
    assert np.all(out[100, 18] == BACKGROUND_COLOUR) or np.all(out[98, 20] == BACKGROUND_COLOUR)
    assert np.any(np.all(out[97:104, 297:304].reshape(-1, 3) == FOREGROUND_COLOUR, axis=1))
    assert np.all(out[5:110, 200:290] == 0)  # nothing drawn elsewhere
    det = Detections(
        boxes=np.array([[10.0, 10.0, 50.0, 40.0]]),
        scores=np.array([0.95]),
        labels=np.array([1], np.int32),
        boxes3d=np.full((1, 7), np.nan),
    )
    out2 = draw_overlay(image, CAM, detections=det, text="frame 0")
    assert np.all(out2[25, 10] == (255, 255, 0))


def test_objects_in_world_use_the_frame_pose() -> None:
    box = np.array([[1.0, 1.5, 10.0, 1.5, 1.6, 4.0, np.pi / 2]])
    labels = _labels(box, np.zeros((1, 4)), [3], frame=5)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("y", 0.3).as_matrix()
    T[:3, 3] = [2.0, 0.0, 7.0]
    placed = objects_in_world(labels, {5: T})
    ((frame, footprint),) = placed[3]
    assert frame == 5
    centre_c = np.array([1.0, 1.5, 10.0])
    assert np.allclose(footprint.mean(axis=0), T[:3, :3] @ centre_c + T[:3, 3])
    # ry = 90 degrees: the 4 m length lies along the camera's z axis before the pose
    sides = np.linalg.norm(np.diff(np.vstack([footprint, footprint[:1]]), axis=0), axis=1)
    assert sorted(np.round(sides, 6)) == [1.6, 1.6, 4.0, 4.0]
    assert objects_in_world(labels, {4: T}) == {}


def test_tracks_without_3d_boxes_are_not_placed() -> None:
    """tracks.txt rows with KITTI's "not given" 3D fields (dims -1, location -1000) have no
    place on the map."""
    placeholder = np.array([[-1000.0, -1000.0, -1000.0, -1.0, -1.0, -1.0, -10.0]])
    labels = _labels(placeholder, np.array([[10.0, 20.0, 50.0, 80.0]]), [3], frame=5)
    assert objects_in_world(labels, {5: np.eye(4)}) == {}


def _trajectories() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    n = 40
    t = np.arange(n) * 0.1
    gt = np.tile(np.eye(4), (n, 1, 1))
    gt[:, 0, 3] = 5 * np.sin(t)
    gt[:, 2, 3] = 3 * t**2 + t
    gt[:, :3, :3] = Rotation.from_euler("y", (t * 0.5)[:, None]).as_matrix()
    R = Rotation.from_euler("xyz", [0.1, -0.4, 0.2]).as_matrix()
    est = gt.copy()
    est[:, :3, 3] = 0.5 * gt[:, :3, 3] @ R.T + [1.0, 2.0, 3.0] + rng.normal(0, 0.02, (n, 3))
    est[:, :3, :3] = R @ gt[:, :3, :3]
    return t + 0.001, est, t, gt


def test_ape_per_pose_agrees_with_evo() -> None:
    te, est, tg, gt = _trajectories()
    _, _, err = ape_per_pose(te, est, tg, gt)
    ref = evaluate_trajectory(te, est, tg, gt)["sim3"]["ape_m"]
    assert np.sqrt(np.mean(err**2)) == pytest.approx(ref["rmse"], rel=1e-6)
    assert err.max() == pytest.approx(ref["max"], rel=1e-6)
    a = align_sim3(te, est, tg, gt)
    assert a.scale == pytest.approx(2.0, rel=0.02)
    assert np.allclose(a.poses(est)[:, :3, :3], gt[:, :3, :3], atol=0.05)
    ie, ig = associate(te, tg[::2])
    assert np.array_equal(ig, np.arange(20)) and np.array_equal(ie, np.arange(0, 40, 2))


def test_straight_paths_align_on_positions_and_pose_axes() -> None:
    n = 10
    gt = np.tile(np.eye(4), (n, 1, 1))
    gt[:, 2, 3] = np.arange(n)
    est = gt.copy()
    est[:, 2, 3] *= 0.25
    a = align_sim3(np.arange(n) * 0.1, est, np.arange(n) * 0.1, gt)
    assert a.method == STRAIGHT_PATH_METHOD and a.scale == pytest.approx(4.0)
    assert np.allclose(a.points(est[:, :3, 3]), gt[:, :3, 3])


def test_trajectory_png_and_gif(tmp_path: Path) -> None:
    te, est, tg, gt = _trajectories()
    path = plot_trajectory(tmp_path / "t.png", te, est, tg, gt)
    alone = plot_trajectory(tmp_path / "alone.png", te, est)
    for p in (path, alone):
        with Image.open(p) as im:
            assert im.width > 500
    frames = [np.full((30, 900, 3), v, np.uint8) for v in (0, 128, 255)]
    gif = write_gif(frames, tmp_path / "a.gif", fps=5, max_width=450)
    with Image.open(gif) as im:
        assert getattr(im, "n_frames", 1) == 3 and im.size == (450, 15)
        assert im.info["duration"] == 200
    with pytest.raises(ValueError, match="frames"):
        write_gif([], tmp_path / "b.gif")


def test_overlay_keypoints_are_split_by_the_masks() -> None:
    rng = np.random.default_rng(1)
    image = np.kron(rng.integers(0, 255, (30, 80)), np.ones((4, 4))).astype(np.uint8)
    masks = np.zeros((2, 120, 320), bool)
    masks[0, :, 200:] = True  # detection 0: the right part
    masks[1, :60, :100] = True  # detection 1: the top-left corner
    det = Detections(
        boxes=np.array([[200.0, 0.0, 319.0, 119.0], [0.0, 0.0, 99.0, 59.0]]),
        scores=np.array([0.9, 0.9]),
        labels=np.array([1, 2], np.int32),
        masks=masks,
        boxes3d=np.full((2, 7), np.nan),
    )
    uv, ids = orb_keypoints_by_mask(image, det, n_features=500)
    assert len(uv) > 100
    u, v = np.round(uv[:, 0]), np.round(uv[:, 1])
    expected = np.where(u >= 200, 1, np.where((u < 100) & (v < 60), 2, 0))
    assert np.array_equal(ids, expected)
    assert {0, 1, 2} <= set(ids.tolist())
