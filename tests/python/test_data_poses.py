"""Tests of the KITTI pose, TUM trajectory and times readers/writers."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import motslam.data as md

SHARED_DATA = Path(
    os.environ.get(
        "MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[2].parent / "shared" / "data"
    )
)


def _random_poses(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, :3] = Rotation.random(n, random_state=seed).as_matrix()
    poses[:, :3, 3] = rng.normal(scale=50.0, size=(n, 3))
    return poses


def test_read_odometry_gt_known_values() -> None:
    path = SHARED_DATA / "kitti_odom_gt_poses" / "06.txt"
    if not path.is_file():
        pytest.skip(f"KITTI odometry GT not found at {path}")
    poses = md.read_kitti_poses(path)
    assert poses.shape == (1101, 4, 4)  # KITTI odometry 06 has 1101 frames
    np.testing.assert_allclose(poses[0], np.eye(4), atol=1e-8)
    np.testing.assert_array_equal(poses[:, 3], np.tile([0.0, 0, 0, 1], (1101, 1)))
    # The rotation blocks are rotations.
    R = poses[:, :3, :3]
    np.testing.assert_allclose(
        R @ np.transpose(R, (0, 2, 1)), np.tile(np.eye(3), (1101, 1, 1)), atol=1e-5
    )
    snippet = SHARED_DATA / "kitti_odom_snippets" / "seq06_f000-050" / "poses.txt"
    if snippet.is_file():  # last line without a newline; same as frames 0-50 of the GT
        np.testing.assert_allclose(md.read_kitti_poses(snippet), poses[:51], atol=1e-6)


def test_kitti_poses_round_trip(tmp_path: Path) -> None:
    poses = _random_poses(20)
    path = tmp_path / "poses.txt"
    md.write_kitti_poses(path, poses)
    lines = path.read_text().splitlines()
    assert len(lines) == 20 and all(len(line.split()) == 12 for line in lines)
    np.testing.assert_array_equal(md.read_kitti_poses(path), poses)
    md.write_kitti_poses(path, poses[:, :3, :])  # (N, 3, 4) accepted
    np.testing.assert_array_equal(md.read_kitti_poses(path), poses)
    md.write_kitti_poses(path, np.zeros((0, 4, 4)))
    assert md.read_kitti_poses(path).shape == (0, 4, 4)


def test_kitti_poses_errors(tmp_path: Path) -> None:
    path = tmp_path / "poses.txt"
    path.write_text("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n")
    with pytest.raises(ValueError, match=r"poses\.txt:2: expected 12 numbers, got 11"):
        md.read_kitti_poses(path)
    path.write_text("1 0 0 0 0 1 0 0 0 0 1 zero\n")
    with pytest.raises(ValueError, match=r"poses\.txt:1: expected a number, got 'zero'"):
        md.read_kitti_poses(path)
    with pytest.raises(ValueError, match=r"poses: expected shape \(N, 4, 4\)"):
        md.write_kitti_poses(path, np.zeros((2, 3, 3)))


def test_tum_matches_kitti_poses_on_real_file() -> None:
    path = SHARED_DATA / "kitti_tracking_train" / "oxts_poses_imu" / "0000.txt"
    if not path.is_file():
        pytest.skip(f"oxts_poses_imu not found at {path}")
    times, poses = md.read_tum_trajectory(path)
    assert times.shape == (154,) and poses.shape == (154, 4, 4)
    np.testing.assert_allclose(times, np.arange(154) * 0.05, atol=1e-9)
    # second line: 0.05 0.334389 -0.00227044 0.0120355 0.000187767 0.00234468 0.00786531 0.999966
    np.testing.assert_array_equal(poses[1, :3, 3], [0.334389, -0.00227044, 0.0120355])
    q = np.array([0.000187767, 0.00234468, 0.00786531, 0.999966])
    np.testing.assert_allclose(
        poses[1, :3, :3], Rotation.from_quat(q / np.linalg.norm(q)).as_matrix(), atol=1e-12
    )


def test_tum_round_trip(tmp_path: Path) -> None:
    poses = _random_poses(30, seed=3)
    times = np.arange(30) * 0.1 + 1e9
    path = tmp_path / "traj.txt"
    md.write_tum_trajectory(path, times, poses)
    first = path.read_text().splitlines()[0].split()
    assert len(first) == 8
    t2, p2 = md.read_tum_trajectory(path)
    np.testing.assert_array_equal(t2, times)
    np.testing.assert_allclose(p2, poses, atol=1e-12)
    # Comment lines are skipped.
    path.write_text("# t tx ty tz qx qy qz qw\n" + path.read_text())
    assert md.read_tum_trajectory(path)[1].shape == (30, 4, 4)


def test_tum_errors(tmp_path: Path) -> None:
    path = tmp_path / "traj.txt"
    path.write_text("0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 0 0\n")
    with pytest.raises(ValueError, match=r"traj\.txt:2: quaternion"):
        md.read_tum_trajectory(path)
    path.write_text("0 0 0 0 0 0 1\n")
    with pytest.raises(ValueError, match=r"traj\.txt:1: expected 8 numbers, got 7"):
        md.read_tum_trajectory(path)
    with pytest.raises(ValueError, match="timestamps: expected one per pose"):
        md.write_tum_trajectory(path, [0.0], _random_poses(2))
    bad = _random_poses(1)
    bad[0, :3, :3] *= 2.0
    with pytest.raises(ValueError, match="poses: expected rotation"):
        md.write_tum_trajectory(path, [0.0], bad)


def test_times_round_trip_and_errors(tmp_path: Path) -> None:
    times = np.array([0.0, 1e-7, 0.103822, 0.207652, 12345.678901234])
    path = tmp_path / "times.txt"
    md.write_times(path, times)
    np.testing.assert_array_equal(md.read_times(path), times)
    path.write_text("0.0\n0.1\n\n0.2 0.3\n")
    with pytest.raises(ValueError, match=r"times\.txt:4: expected 1 numbers for a timestamp"):
        md.read_times(path)
    path.write_text("0.0\nnow\n")
    with pytest.raises(ValueError, match=r"times\.txt:2: expected a number"):
        md.read_times(path)
    with pytest.raises(ValueError, match="times: expected finite"):
        md.write_times(path, [0.0, np.nan])
    # System.step needs increasing times: the reader says which line breaks that.
    for text, line, what in [
        ("0.0\n0.1\n0.1\n", 3, r"timestamps must increase: 0\.1 follows 0\.1"),
        ("0.0\n0.2\n\n0.1\n", 4, r"timestamps must increase: 0\.1 follows 0\.2"),
        ("0.0\nnan\n", 2, "expected a finite timestamp"),
        ("inf\n", 1, "expected a finite timestamp"),
    ]:
        path.write_text(text)
        with pytest.raises(ValueError, match=rf"times\.txt:{line}: {what}"):
            md.read_times(path)
