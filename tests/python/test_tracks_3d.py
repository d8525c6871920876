"""``tracks.txt`` with 3D fields: objects with a pose ``T_wo`` and ``dims`` become KITTI boxes
in each frame's camera; ``motslam eval`` then scores 3D MOT and AP_bv / AP_3D."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from object_standins import StandIn, gt_objects, tracked_rows

import motslam.sim
from motslam.data import Sequence, read_tracking_labels
from motslam.eval import evaluate_results
from motslam.tracks import TrackLog, has_3d, object_boxes3d, observation_angle, wrap_angle

FRAMES = 8


@pytest.fixture(scope="module")
def seq(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    root = tmp_path_factory.mktemp("tracks3d") / "seq"
    return Sequence(motslam.sim.generate("highway", root, frames=FRAMES, width=621, height=188))


def _log(seq: Sequence, with_pose: bool = True) -> TrackLog:
    assert seq.poses is not None
    log = TrackLog()
    for f in range(FRAMES):
        log.add(f, gt_objects(seq, f, with_pose), seq.poses[f])
    return log


def test_rows_from_ground_truth_poses_give_back_the_labels(seq: Sequence, tmp_path: Path) -> None:
    back = read_tracking_labels(_log(seq).write(tmp_path / "tracks.txt"))
    truth = [tracked_rows(seq, f) for f in range(FRAMES)]
    n = sum(len(t) for t in truth)
    assert n > 2 * FRAMES and len(back) == n
    k = 0
    for t in truth:
        got = back.select(np.arange(k, k + len(t)))
        k += len(t)
        assert got.track_id.tolist() == t.track_id.tolist()
        np.testing.assert_allclose(got.location, t.location, atol=1e-6)
        np.testing.assert_allclose(got.dims, t.dims, atol=1e-6)
        assert np.abs(wrap_angle(got.ry - t.ry)).max() < 1e-6
        # alpha = ry - atan2(x, z), the labels' own (sim and KITTI devkit convention)
        assert np.abs(wrap_angle(got.alpha - t.alpha)).max() < 1e-6
        np.testing.assert_allclose(got.bbox, t.bbox, atol=1e-9)
    assert has_3d(back) and bool(np.all(back.has_box3d))


def test_alpha_follows_the_kitti_convention_on_kitti_labels() -> None:
    """On a car straight ahead alpha = ry; to the right (x > 0) alpha = ry - atan2(x, z)."""
    boxes = np.array([[0.0, 1.6, 10.0, 1.5, 1.6, 4.0, 0.3], [10.0, 1.6, 10.0, 1.5, 1.6, 4.0, 0.0]])
    np.testing.assert_allclose(observation_angle(boxes), [0.3, -np.pi / 4])
    # behind the camera: ry - pi = -pi, wrapped to (-pi, pi]
    assert observation_angle(np.array([[0.0, 0.0, -1.0, 1, 1, 1, 0.0]]))[0] == np.pi
    assert wrap_angle(-np.pi) == pytest.approx(np.pi)


def test_objects_without_pose_keep_the_not_given_values(seq: Sequence, tmp_path: Path) -> None:
    assert seq.poses is not None
    log = TrackLog()
    objs = gt_objects(seq, 0)
    objs[0].has_pose = False
    log.add(0, objs, seq.poses[0])
    log.add(1, gt_objects(seq, 1), None)  # no camera pose: 2D rows only
    back = read_tracking_labels(log.write(tmp_path / "tracks.txt"))
    no = ~back.has_box3d
    assert no.tolist() == [True] + [False] * (len(objs) - 1) + [True] * (len(back) - len(objs))
    assert np.all(back.dims[no] == -1) and np.all(back.location[no] == -1000)
    assert np.all(back.ry[no] == -10) and np.all(back.alpha[no] == -10)


def test_a_2d_only_object_is_not_given_a_box() -> None:
    """Objects of a build without 3D states (no has_pose attribute) give 2D rows only."""

    class Plain:
        track_id, label, score, box = 4, 1, 0.95, (1.0, 2.0, 30.0, 40.0)

    log = TrackLog()
    log.add(0, [Plain()], np.eye(4))
    assert not has_3d(log.labels())


def test_camera_frame_follows_the_frame_pose() -> None:
    """An object 10 m along world z, seen from a camera 4 m along z: 6 m ahead (bottom centre
    h / 2 below the centre); with the camera's z turned onto world +x, 6 m to its left."""
    T_wo = np.eye(4)
    T_wo[2, 3] = 10.0
    T_wc = np.eye(4)
    T_wc[2, 3] = 4.0
    box = object_boxes3d(T_wc, T_wo[None], np.array([[1.5, 1.6, 4.0]]))[0]
    np.testing.assert_allclose(box, [0.0, 0.75, 6.0, 1.5, 1.6, 4.0, 0.0], atol=1e-12)
    c, s = np.cos(np.pi / 2), np.sin(np.pi / 2)
    T_wc[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]  # camera z along world +x
    box = object_boxes3d(T_wc, T_wo[None], np.array([[1.5, 1.6, 4.0]]))[0]
    np.testing.assert_allclose(box[:3], [-6.0, 0.75, 0.0], atol=1e-12)


def test_bad_camera_pose_is_named() -> None:
    with pytest.raises(ValueError, match="T_wc: expected a \\(4, 4\\)"):
        TrackLog().add(0, [StandIn(1, 1, 0.9, (0, 0, 1, 1))], np.eye(3))


def test_eval_scores_3d_rows(seq: Sequence, tmp_path: Path) -> None:
    """Ground-truth poses in tracks.txt: 3D MOTA 1, AP_bv = AP_3D = 100; rows without a pose
    are scored in 2D only."""
    run = tmp_path / "run"
    run.mkdir()
    _log(seq).write(run / "tracks.txt")
    metrics = evaluate_results(run, seq.root, classes=("Car",), write=False, ap_sampling="exact")
    car = metrics["tracking"]["Car"]
    assert set(car) == {"2d", "3d"}
    assert car["3d"]["mota"] == pytest.approx(1.0) and car["3d"]["motp_iou"] > 0.999
    assert car["2d"]["mota"] == pytest.approx(1.0)
    for metric in ("bev", "3d"):
        ap = metrics["detection"]["Car"][metric]
        assert all(
            ap[k] == pytest.approx(100.0)
            for k in ("easy", "moderate", "hard")
            if ap["num_gt"][k] > 0
        ), ap
    # Every other frame without a pose: 3D misses those, 2D does not.
    assert seq.poses is not None
    half = TrackLog()
    for f in range(FRAMES):
        half.add(f, gt_objects(seq, f, with_pose=f % 2 == 0), seq.poses[f])
    half.write(run / "tracks.txt")
    metrics = evaluate_results(run, seq.root, classes=("Car",), write=False)
    car = metrics["tracking"]["Car"]
    assert car["2d"]["mota"] == pytest.approx(1.0)
    assert car["3d"]["fp"] == 0 and 0.3 < car["3d"]["mota"] < 0.7, car["3d"]
