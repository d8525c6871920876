"""KITTI raw and KITTI tracking loaders: calibration, timestamps, oxts ground truth, labels."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motslam.data import (
    Calib,
    read_calib,
    read_tracking_labels,
    read_tum_trajectory,
    write_calib,
    write_image,
)
from motslam.loaders import KittiRawLoader, KittiTrackingLoader, open_loader, read_raw_timestamps

SHARED_DATA = Path(
    os.environ.get(
        "MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[2].parent / "shared" / "data"
    )
)
TRACKING = SHARED_DATA / "kitti_tracking_train"

K = np.array([[721.5, 0.0, 609.6], [0.0, 721.5, 172.9], [0.0, 0.0, 1.0]])
#: velodyne (x fwd, y left, z up) -> camera (x right, y down, z fwd), with a lever arm
R_CAM_VELO = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
T_CAM_VELO = np.array([-0.004, -0.076, -0.27])
T_VELO_IMU = np.array([-0.81, 0.32, -0.80])
EARTH = 6378137.0


def _row(values: np.ndarray) -> str:
    return " ".join(f"{v:.12e}" for v in np.ravel(values))


def _write_raw_calib(folder: Path) -> None:
    lines = ["calib_time: 09-Jan-2012 13:57:47", "corner_dist: 9.950000e-02"]
    for cam, tx in ((0, 0.0), (1, -0.54), (2, 0.06), (3, -0.47)):
        P = np.hstack([K, (K @ np.array([tx, 0.0, 0.0]))[:, None]])
        lines += [
            f"S_rect_0{cam}: 1.242000e+03 3.750000e+02",
            f"R_rect_0{cam}: {_row(np.eye(3))}",
            f"P_rect_0{cam}: {_row(P)}",
        ]
    (folder / "calib_cam_to_cam.txt").write_text("\n".join(lines) + "\n")
    (folder / "calib_velo_to_cam.txt").write_text(
        f"calib_time: 15-Mar-2012 11:37:16\nR: {_row(R_CAM_VELO)}\nT: {_row(T_CAM_VELO)}\n"
        "delta_f: 0.000000e+00 0.000000e+00\ndelta_c: 0.000000e+00 0.000000e+00\n"
    )
    (folder / "calib_imu_to_velo.txt").write_text(
        f"calib_time: 25-May-2012 16:47:16\nR: {_row(np.eye(3))}\nT: {_row(T_VELO_IMU)}\n"
    )


def write_raw_drive(tmp: Path, n: int = 6, with_oxts: bool = True) -> tuple[Path, np.ndarray]:
    """A raw drive driving east (yaw 0) at varying speed; returns (drive, forward metres)."""
    date = tmp / "2011_09_26"
    drive = date / "2011_09_26_drive_0001_sync"
    date.mkdir(parents=True)
    _write_raw_calib(date)
    lat0, lon0 = 49.0, 8.4
    lons = lon0 + np.cumsum(np.r_[0.0, np.linspace(1e-5, 2e-5, n - 1)])
    forward = math.cos(math.radians(lat0)) * EARTH * np.radians(lons - lon0)
    stamps = []
    for i in range(n):
        write_image(drive / "image_02" / "data" / f"{i:010d}.png", np.full((4, 6, 3), i, np.uint8))
        stamps.append(f"2011-09-26 13:02:{25 + i // 10:02d}.{(i % 10) * 103456789:09d}")
        if with_oxts:
            packet = np.zeros(30)
            packet[:3] = (lat0, lons[i], 112.0)
            (drive / "oxts" / "data").mkdir(parents=True, exist_ok=True)
            (drive / "oxts" / "data" / f"{i:010d}.txt").write_text(_row(packet) + "\n")
    (drive / "image_02" / "timestamps.txt").write_text("\n".join(stamps) + "\n")
    return drive, forward


def test_raw_drive_camera_times_and_oxts_poses(tmp_path: Path) -> None:
    drive, forward = write_raw_drive(tmp_path)
    loader = open_loader(drive)
    assert isinstance(loader, KittiRawLoader)
    assert len(loader) == 6
    cam = loader.camera
    assert (cam.fx, cam.cx, cam.width, cam.height) == (721.5, 609.6, 6, 4)
    # 0.103456789 s steps, written in nanoseconds
    assert np.allclose(np.diff(loader.times), 0.103456789, atol=1e-9)
    assert loader.times[0] == 0.0
    poses = loader.gt_poses
    assert poses is not None and poses.shape == (6, 4, 4)
    # driving along the IMU's x axis = the camera's optical axis: pure z motion, metres of
    # the Mercator projection, whatever the lever arms
    assert np.allclose(poses[:, :3, :3], np.eye(3), atol=1e-12)
    assert np.allclose(poses[:, :3, 3], np.c_[0 * forward, 0 * forward, forward], atol=1e-6)
    assert forward[-1] > 5.0
    frame = loader[2]
    assert frame.image.shape == (4, 6, 3) and int(frame.image[0, 0, 0]) == 2
    assert frame.timestamp == pytest.approx(2 * 0.103456789)
    assert frame.depth is None and len(frame.detections) == 0
    truth = loader.truth(-1)
    assert truth.labels is None and truth.T_wc is not None
    assert truth.T_wc[2, 3] == pytest.approx(forward[-1])


def test_raw_drive_ground_truth_folder_is_evaluable(tmp_path: Path) -> None:
    drive, forward = write_raw_drive(tmp_path)
    loader = KittiRawLoader(drive)
    gt = loader.write_ground_truth(tmp_path / "gt", start=1, end=5)
    assert gt is not None
    seq_calib = read_calib(gt / "calib.txt")
    assert np.allclose(seq_calib.K, K)
    lines = (gt / "poses.txt").read_text().splitlines()
    assert len(lines) == 4
    assert float(lines[0].split()[11]) == pytest.approx(forward[1])


def test_raw_drive_errors_name_the_problem(tmp_path: Path) -> None:
    drive, _ = write_raw_drive(tmp_path, with_oxts=True)
    (drive / "oxts" / "data" / "0000000005.txt").unlink()
    with pytest.raises(ValueError, match="5 oxts packets for 6 image frames"):
        _ = KittiRawLoader(drive).gt_poses
    (drive.parent / "calib_imu_to_velo.txt").unlink()
    with pytest.raises(ValueError, match="calib_imu_to_velo.txt"):
        KittiRawLoader(drive)
    bad = tmp_path / "ts.txt"
    bad.write_text("2011-09-26 13:02:25.964389445\nyesterday\n")
    with pytest.raises(ValueError, match=r"ts\.txt:2"):
        read_raw_timestamps(bad)
    bad.write_text(
        "2011-09-26 13:02:25.964389445\n2011-09-26 13:02:26.068386463\n"
        "2011-09-26 13:02:26.068386463\n"
    )
    with pytest.raises(ValueError, match=r"ts\.txt:3: timestamps must increase"):
        read_raw_timestamps(bad)
    bad.write_text("2011-09-26 13:02:25.964389445\nNaT\n")
    with pytest.raises(ValueError, match=r"ts\.txt:2: expected 'YYYY-MM-DD"):
        read_raw_timestamps(bad)
    drive2, _ = write_raw_drive(tmp_path / "b", with_oxts=False)
    assert KittiRawLoader(drive2).gt_poses is None
    assert KittiRawLoader(drive2).write_ground_truth(tmp_path / "none") is None


def _tracking_root(tmp: Path, n: int, labels: str, calib: Calib) -> Path:
    root = tmp / "kitti_tracking"
    for i in range(n):
        write_image(
            root / "training" / "image_02" / "0003" / f"{i:06d}.png", np.zeros((5, 7, 3), np.uint8)
        )
    (root / "training" / "label_02").mkdir(parents=True)
    (root / "training" / "label_02" / "0003.txt").write_text(labels)
    write_calib(root / "training" / "calib" / "0003.txt", calib)
    return root


def test_tracking_labels_move_into_camera_2(tmp_path: Path) -> None:
    P2 = np.hstack([K, (K @ np.array([0.06, -0.001, 0.002]))[:, None]])
    labels = (
        "0 1 Car 0 0 -1.5 100 50 200 120 1.5 1.6 3.9 2.0 1.6 15.0 0.1\n"
        "2 1 Car 0 1 -1.5 110 50 210 120 1.5 1.6 3.9 2.0 1.6 14.0 0.1\n"
        "2 -1 DontCare -1 -1 -10 0 0 10 10 -1 -1 -1 -1000 -1000 -1000 -10\n"
    )
    root = _tracking_root(tmp_path, 3, labels, Calib(P2=P2, P0=np.hstack([K, np.zeros((3, 1))])))
    loader = open_loader(root, seq=3)
    assert isinstance(loader, KittiTrackingLoader) and len(loader) == 3
    assert loader.gt_poses is None  # no oxts
    gt = loader.gt_labels
    assert gt is not None and len(gt) == 3
    assert np.allclose(gt.location[0], [2.06, 1.599, 15.002])
    assert np.allclose(gt.location[2], [-1000, -1000, -1000])  # DontCare untouched
    assert len(loader.truth(2).labels or []) == 2 and len(loader.truth(1).labels or []) == 0
    assert np.allclose(loader.times, [0.0, 0.1, 0.2])
    with pytest.raises(ValueError, match="needs --seq"):
        open_loader(root)
    with pytest.raises(ValueError, match="0004"):
        KittiTrackingLoader(root, 4)


@pytest.mark.skipif(not TRACKING.is_dir(), reason=f"shared KITTI tracking data absent: {TRACKING}")
def test_tracking_loader_on_the_shared_sequence_0000(tmp_path: Path) -> None:
    """Labels, calib and oxts of the real sequence 0000 (images stand-ins: the data has none);
    the camera path is checked against the oxts poses of another source (oxts_poses_imu)."""
    n = 154
    root = tmp_path / "kt" / "training"
    for part in ("label_02", "calib", "oxts"):
        (root / part).mkdir(parents=True)
        (root / part / "0000.txt").symlink_to(TRACKING / part / "0000.txt")
    for i in range(n):
        write_image(root / "image_02" / "0000" / f"{i:06d}.png", np.zeros((2, 2), np.uint8))
    loader = KittiTrackingLoader(tmp_path / "kt", "0000")
    assert len(loader) == n
    raw = read_tracking_labels(TRACKING / "label_02" / "0000.txt")
    gt = loader.gt_labels
    assert gt is not None and len(gt) == len(raw)
    calib = read_calib(TRACKING / "calib" / "0000.txt")
    car = np.flatnonzero(raw.type == "Car")[0]
    assert np.allclose(gt.location[car] - raw.location[car], calib.camera_offset(2))
    poses = loader.gt_poses
    assert poses is not None and poses.shape == (n, 4, 4)
    assert np.allclose(poses[0], np.eye(4), atol=1e-9)
    # reference: T_imu0_imui of oxts_poses_imu (TUM, source D), conjugated into camera 2
    _, T_imu = read_tum_trajectory(TRACKING / "oxts_poses_imu" / "0000.txt")
    T_ci = calib.T_camk_cam0(2) @ calib.T_cam_imu
    ref = T_ci[None] @ T_imu @ np.linalg.inv(T_ci)[None]
    assert np.max(np.linalg.norm(poses[:, :3, 3] - ref[:, :3, 3], axis=1)) < 0.005
    rot = Rotation.from_matrix(np.transpose(poses[:, :3, :3], (0, 2, 1)) @ ref[:, :3, :3])
    assert np.max(rot.magnitude()) < 1e-3
    path = np.sum(np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1))
    assert 10.0 < path < 200.0
