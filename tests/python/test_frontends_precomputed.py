"""PrecomputedFrontend on small replay-like sequence folders."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from motslam.data import (
    Calib,
    Sequence,
    TrackingLabels,
    encode_instances,
    read_calib,
    read_tracking_labels,
    write_calib,
    write_depth_png,
    write_image,
    write_instance_png,
    write_tracking_labels,
)
from motslam.frontends import OracleFrontend, OracleNoise
from motslam.frontends.precomputed import PrecomputedFrontend

SHARED_DATA = Path(
    os.environ.get(
        "MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[2].parent / "shared" / "data"
    )
)
KITTI = SHARED_DATA / "kitti_tracking_train"

WIDTH, HEIGHT, FX = 200, 100, 100.0


def _labels(rows: list[tuple[int, int, str, list[float], list[float]]]) -> TrackingLabels:
    n = len(rows)
    return TrackingLabels(
        frame=[r[0] for r in rows],
        track_id=[r[1] for r in rows],
        type=np.array([r[2] for r in rows]),
        truncated=np.zeros(n),
        occluded=np.zeros(n, int),
        alpha=np.zeros(n),
        bbox=np.array([r[3] for r in rows]).reshape(n, 4),
        dims=np.array([r[4][3:6] for r in rows]).reshape(n, 3),
        location=np.array([r[4][:3] for r in rows]).reshape(n, 3),
        ry=np.array([r[4][6] for r in rows]),
        score=np.full(n, np.nan),
    )


def _box_of(box3d: list[float]) -> list[float]:
    """2D box of an axis-aligned (ry = 0) KITTI box seen by the test camera."""
    x, y, z, h, w, length, _ = box3d
    zn = z - w / 2
    cx, cy = WIDTH / 2, HEIGHT / 2
    return [
        FX * (x - length / 2) / zn + cx,
        FX * (y - h) / zn + cy,
        FX * (x + length / 2) / zn + cx,
        FX * y / zn + cy,
    ]


CAM2_OFFSET_X = 0.06


@pytest.fixture(scope="module")
def replay(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    """Two cars and a pedestrian; RRC finds both cars + one false positive, misses the
    pedestrian in frame 1; PointRCNN gives 3D boxes for the cars; FCOS3D for car 0."""
    root = tmp_path_factory.mktemp("replay")
    frames = 3
    (root / "image_02").mkdir()
    (root / "depth").mkdir()
    (root / "instances").mkdir()
    P2 = np.array([[FX, 0, WIDTH / 2, 0], [0, FX, HEIGHT / 2, 0], [0, 0, 1, 0]])
    write_calib(root / "calib.txt", Calib(P2=P2))
    objects = {
        0: ("Car", [-2.0, 1.5, 10.0, 1.5, 1.6, 4.0, 0.0]),
        1: ("Car", [3.0, 1.5, 15.0, 1.5, 1.6, 4.0, 0.0]),
        2: ("Pedestrian", [0.5, 1.5, 8.0, 1.7, 0.6, 0.8, 0.0]),
    }
    rows = []
    rrc_car, rrc_ped, prcnn, fcos = [], [], [], {}
    for t in range(frames):
        write_image(root / "image_02" / f"{t:06d}.png", np.full((HEIGHT, WIDTH, 3), 90, np.uint8))
        depth = np.full((HEIGHT, WIDTH), 30.0, np.float32)
        ids = np.zeros((HEIGHT, WIDTH), np.uint16)
        for tid in (1, 0, 2):  # far to near
            kind, box3d = objects[tid]
            box = _box_of(box3d)
            rows.append((t, tid, kind, box, box3d))
            x0, y0, x1, y1 = (int(round(v)) for v in box)
            depth[y0:y1, x0:x1] = box3d[2] - box3d[4] / 2
            cls = 1 if kind == "Car" else 2
            ids[y0:y1, x0:x1] = encode_instances(np.array(cls), np.array(tid))
        write_depth_png(root / "depth" / f"{t:06d}.png", depth)
        write_instance_png(root / "instances" / f"{t:06d}.png", ids)
        for tid, score in ((0, 0.999), (1, 0.95)):
            b = np.array(_box_of(objects[tid][1])) + np.array([1.0, -0.5, 1.0, 0.5])
            rrc_car.append(f"{t},{b[0]:.3f},{b[1]:.3f},{b[2]:.3f},{b[3]:.3f},{score:.6f}")
            x, y, z, h, w, length, ry = objects[tid][1]
            prcnn.append(
                f"{t},2,{b[0]:.4f},{b[1]:.4f},{b[2]:.4f},{b[3]:.4f},5.0,{h},{w},{length},"
                f"{x + 0.1},{y},{z + 0.3},{ry},0.0"
            )
        rrc_car.append(f"{t},150.0,20.0,190.0,40.0,0.920000")  # a false positive
        if t != 1:
            b = np.array(_box_of(objects[2][1]))
            rrc_ped.append(f"{t},{b[0]:.3f},{b[1]:.3f},{b[2]:.3f},{b[3]:.3f},0.970000")
        x, y, z, h, w, length, ry = objects[0][1]
        # FCOS3D columns: class attr score bx by bz dx dy dz yaw (dims l h w), depth x1.5
        fcos[t] = (
            f"0 5 0.3 {x * 1.5} {(y - h / 2) * 1.5 + h / 2} {z * 1.5} {length} {h} {w} {ry} 0 0"
        )
    write_tracking_labels(root / "label_02.txt", _labels(rows))
    det = root / "detections"
    for sub in ("rrc", "pointrcnn", "fcos3d"):
        (det / sub).mkdir(parents=True)
    # The source calib: camera 2 sits 6 cm right of camera 0, in whose frame PointRCNN is.
    P2_kitti = P2.copy()
    P2_kitti[:, 3] = P2[:, :3] @ np.array([CAM2_OFFSET_X, 0.0, 0.0])
    write_calib(det / "kitti_calib.txt", Calib(P2=P2_kitti))
    (det / "rrc" / "Car.txt").write_text("\n".join(rrc_car) + "\n")
    (det / "rrc" / "Pedestrian.txt").write_text("\n".join(rrc_ped) + "\n")
    (det / "pointrcnn" / "Car.txt").write_text("\n".join(prcnn) + "\n")
    for t, line in fcos.items():
        (det / "fcos3d" / f"{t:06d}.txt").write_text(line + "\n")
    return Sequence(root)


def test_replays_the_detections_with_rendered_masks(replay: Sequence) -> None:
    front = PrecomputedFrontend(replay, detector_3d="pointrcnn", depth="gt")
    assert len(front) == 3
    ids = replay.instances(0)
    assert ids is not None
    frame = front[0]
    d = frame.detections
    assert len(d) == 4
    assert np.allclose(d.scores, [0.999, 0.97, 0.95, 0.92])
    assert d.labels.tolist() == [1, 2, 1, 1]
    assert np.array_equal(d.masks[0], ids == 1000)  # car 0
    assert np.array_equal(d.masks[1], ids == 2002)  # the pedestrian
    assert np.array_equal(d.masks[2], ids == 1001)  # car 1
    # the false positive: its box minus labelled objects (here it covers none)
    fp = np.zeros((HEIGHT, WIDTH), bool)
    fp[20:40, 150:190] = True
    assert np.array_equal(d.masks[3], fp & (ids == 0))
    # PointRCNN 3D boxes attached to the cars, none for the pedestrian and the FP
    # PointRCNN's camera-0 boxes moved into camera 2 by the source calib's offset
    dx = CAM2_OFFSET_X
    assert np.allclose(d.boxes3d[0], [-1.9 + dx, 1.5, 10.3, 1.5, 1.6, 4.0, 0.0])
    assert np.allclose(d.boxes3d[2], [3.1 + dx, 1.5, 15.3, 1.5, 1.6, 4.0, 0.0])
    assert np.isnan(d.boxes3d[[1, 3]]).all()
    gt0 = replay.depth(0)
    assert frame.depth is not None and gt0 is not None
    assert np.array_equal(frame.depth, gt0)
    assert len(front[1].detections) == 3  # the pedestrian missed in frame 1


def test_fcos3d_boxes_attach_by_projection_and_depth_scale(replay: Sequence) -> None:
    raw = PrecomputedFrontend(replay, detector_3d="fcos3d", depth=None)
    d = raw[2].detections
    assert raw[2].depth is None
    # a box 1.5x too far projects to a box 1.5x smaller: IoU about 0.44 < 0.5
    assert np.isnan(d.boxes3d).all()
    fixed = PrecomputedFrontend(replay, detector_3d="fcos3d", fcos3d_depth_scale=1 / 1.5)
    d = fixed[2].detections
    assert np.allclose(d.boxes3d[0], [-2.0, 1.5, 10.0, 1.5, 1.6, 4.0, 0.0])
    assert np.isnan(d.boxes3d[1:]).all()


def test_depth_is_the_oracles_degraded_depth(replay: Sequence) -> None:
    front = PrecomputedFrontend(replay, seed=3)
    oracle = OracleFrontend(replay, noise=OracleNoise(), seed=3)
    depth, expected, gt = front[1].depth, oracle.depth(1), replay.depth(1)
    assert depth is not None and expected is not None and gt is not None
    assert np.array_equal(depth, expected)
    assert not np.array_equal(depth, gt)


def test_unmatched_mask_empty_and_bad_arguments(replay: Sequence) -> None:
    front = PrecomputedFrontend(replay, detector_3d=None, unmatched_mask="empty")
    d = front[0].detections
    assert not d.masks[3].any() and np.isnan(d.boxes3d).all()
    with pytest.raises(ValueError, match="detector_2d"):
        PrecomputedFrontend(replay, detector_2d="yolo")
    with pytest.raises(ValueError, match="detector_3d"):
        PrecomputedFrontend(replay, detector_3d="dd3d")
    with pytest.raises(ValueError, match="unmatched_mask"):
        PrecomputedFrontend(replay, unmatched_mask="ellipse")


@pytest.mark.skipif(not KITTI.is_dir(), reason=f"shared data not found at {KITTI}")
def test_real_detection_files_of_sequence_0002(tmp_path: Path) -> None:
    """The real RRC / PointRCNN / FCOS3D files of KITTI 0002, at KITTI image size."""
    frames = 4
    root = tmp_path / "0002"
    (root / "image_02").mkdir(parents=True)
    for t in range(frames):
        write_image(root / "image_02" / f"{t:06d}.png", np.zeros((375, 1242, 3), np.uint8))
    write_calib(root / "calib.txt", read_calib(KITTI / "calib" / "0002.txt"))
    labels = read_tracking_labels(KITTI / "label_02" / "0002.txt")
    write_tracking_labels(root / "label_02.txt", labels.select(labels.frame < frames))
    det = root / "detections"
    for sub, folder in (("rrc", "rrc_2d_dets"), ("pointrcnn", "pointrcnn_dets")):
        (det / sub).mkdir(parents=True)
        for cls in ("Car", "Pedestrian", "Cyclist"):
            src = KITTI / folder / cls / "0002.txt"
            if src.is_file():
                shutil.copy(src, det / sub / f"{cls}.txt")
    shutil.copy(KITTI / "calib" / "0002.txt", det / "kitti_calib.txt")
    (det / "fcos3d").mkdir()
    for t in range(frames):
        shutil.copy(KITTI / "fcos3d_mono3d_dets_0002" / f"{t:06d}.txt", det / "fcos3d")
    seq = Sequence(root)
    rrc_rows = [
        line.split(",")
        for cls in ("Car", "Pedestrian")
        for line in (det / "rrc" / f"{cls}.txt").read_text().splitlines()
        if line.strip()
    ]
    front = PrecomputedFrontend(seq, detector_3d="pointrcnn", depth=None)
    for t in range(frames):
        d = front[t].detections
        assert len(d) == sum(1 for r in rrc_rows if int(r[0]) == t)
        assert d.masks.shape == (len(d), 375, 1242)
        good = d.scores >= 0.9
        # LiDAR 3D boxes attach to (nearly) every confident RRC car box
        assert np.isfinite(d.boxes3d[good & (d.labels == 1), 0]).mean() >= 0.75
    fcos = PrecomputedFrontend(seq, detector_3d="fcos3d", depth=None, fcos3d_depth_scale=1 / 1.52)
    attached = sum(int(np.isfinite(fcos[t].detections.boxes3d[:, 0]).sum()) for t in range(frames))
    assert attached >= 1


def test_keep_unmatched_3d_adds_the_pointrcnn_boxes_no_rrc_box_took(
    replay: Sequence, tmp_path: Path
) -> None:
    root = tmp_path / "replay"
    shutil.copytree(replay.root, root)
    # A PointRCNN car in frame 0 that RRC missed: 2D box (10, 60)-(40, 80), logit 3.
    with open(root / "detections" / "pointrcnn" / "Car.txt", "a") as f:
        f.write("0,2,10.0,60.0,40.0,80.0,3.0,1.5,1.6,4.0,-6.0,1.5,25.0,0.5,0.0\n")
    seq = Sequence(root)
    plain = PrecomputedFrontend(seq, depth=None)[0].detections
    kept = PrecomputedFrontend(seq, depth=None, keep_unmatched_3d=True)[0].detections
    assert len(plain) == 4 and len(kept) == 5
    np.testing.assert_array_equal(kept.boxes[:4], plain.boxes)
    np.testing.assert_allclose(kept.boxes[4], [10.0, 60.0, 40.0, 80.0])
    assert kept.scores[4] == pytest.approx(1.0 / (1.0 + np.exp(-3.0)))
    assert kept.labels[4] == 1
    np.testing.assert_allclose(
        kept.boxes3d[4], [-6.0 + CAM2_OFFSET_X, 1.5, 25.0, 1.5, 1.6, 4.0, 0.5]
    )
    # frame 1 has no such box: nothing is added
    one = PrecomputedFrontend(seq, depth=None, keep_unmatched_3d=True)[1].detections
    assert len(one) == len(PrecomputedFrontend(seq, depth=None)[1].detections) == 3
    with pytest.raises(ValueError, match="keep_unmatched_3d"):
        PrecomputedFrontend(seq, detector_3d="fcos3d", keep_unmatched_3d=True)
