"""APE / RPE through evo against trajectories with known errors and a numpy Umeyama."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from motslam.eval import evaluate_trajectory
from motslam.eval.trajectory import STRAIGHT_PATH_METHOD, align_poses

N = 40
RADIUS = 10.0


def _circle(n: int = N, radius: float = RADIUS) -> tuple[np.ndarray, np.ndarray]:
    """Poses on a planar circle (x-y plane), heading along the tangent; 10 Hz times."""
    poses = np.tile(np.eye(4), (n, 1, 1))
    for i in range(n):
        a = 2 * math.pi * i / n
        poses[i, :3, 3] = [radius * math.cos(a), radius * math.sin(a), 0.0]
        poses[i, :3, :3] = Rotation.from_euler("z", a + math.pi / 2).as_matrix()
    return np.arange(n) * 0.1, poses


def test_ground_truth_against_itself_is_perfect() -> None:
    t, poses = _circle()
    res = evaluate_trajectory(t, poses, t, poses)
    assert res["num_matched"] == N
    for key in ("sim3", "se3"):
        assert res[key]["ape_m"]["rmse"] == pytest.approx(0.0, abs=1e-9)
        assert res[key]["rpe"]["trans_m"]["max"] == pytest.approx(0.0, abs=1e-9)
        assert res[key]["rpe"]["rot_rad"]["max"] == pytest.approx(0.0, abs=1e-6)
        assert res[key]["scale"] == pytest.approx(1.0)
    # path of N-1 chords of the circle
    chord = 2 * RADIUS * math.sin(math.pi / N)
    assert res["path_length_m"] == pytest.approx((N - 1) * chord)


def test_constant_vertical_offset_gives_known_ape() -> None:
    t, est = _circle()
    gt = est.copy()
    d = 0.3
    # the ground truth weaves +-d out of the estimate's plane: zero mean and uncorrelated with
    # the positions, so the best alignment (with or without scale) is the identity and every
    # pose is off by exactly d
    gt[:, 2, 3] += d * (-1.0) ** np.arange(N)
    res = evaluate_trajectory(t, est, t, gt)
    for key in ("sim3", "se3"):
        ape = res[key]["ape_m"]
        assert ape["rmse"] == pytest.approx(d, abs=1e-9)
        assert ape["max"] == pytest.approx(d, abs=1e-9)
        assert ape["median"] == pytest.approx(d, abs=1e-9)
    assert res["sim3"]["scale"] == pytest.approx(1.0, abs=1e-9)
    path = res["path_length_m"]
    assert res["se3"]["ape_rmse_percent"] == pytest.approx(100 * d / path)


def test_scaled_and_moved_trajectory_sim3_recovers_scale() -> None:
    t, gt = _circle()
    s = 0.5
    R = Rotation.from_euler("xyz", [0.3, -0.2, 1.0]).as_matrix()
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [5.0, -2.0, 1.0]
    est = gt.copy()
    est[:, :3, 3] *= s  # monocular scale
    est = T @ est  # and an arbitrary world frame
    res = evaluate_trajectory(t, est, t, gt)
    assert res["sim3"]["scale"] == pytest.approx(1.0 / s)
    assert res["sim3"]["ape_m"]["rmse"] == pytest.approx(0.0, abs=1e-9)
    # rigidly aligned, a circle of half the radius is off by r/2 everywhere
    assert res["se3"]["ape_m"]["rmse"] == pytest.approx(s * RADIUS, abs=1e-9)
    assert res["se3"]["ape_m"]["max"] == pytest.approx(s * RADIUS, abs=1e-9)
    # rotation errors per frame are untouched by a similarity
    assert res["sim3"]["rpe"]["rot_rad"]["max"] == pytest.approx(0.0, abs=1e-6)


def test_rotation_drift_gives_known_rpe() -> None:
    t, gt = _circle()
    eps = 0.01  # rad of extra yaw per frame
    est = gt.copy()
    for i in range(N):
        est[i, :3, :3] = gt[i, :3, :3] @ Rotation.from_euler("z", i * eps).as_matrix()
    res = evaluate_trajectory(t, est, t, gt)
    rot = res["sim3"]["rpe"]["rot_rad"]
    assert rot["rmse"] == pytest.approx(eps, rel=1e-6)
    assert rot["max"] == pytest.approx(eps, rel=1e-6)
    assert rot["median"] == pytest.approx(eps, rel=1e-6)
    assert res["sim3"]["rpe"]["rot_deg"]["rmse"] == pytest.approx(math.degrees(eps), rel=1e-6)
    assert res["sim3"]["ape_m"]["rmse"] == pytest.approx(0.0, abs=1e-9)


def _umeyama(
    src: np.ndarray, dst: np.ndarray, with_scale: bool
) -> tuple[np.ndarray, np.ndarray, float]:
    """dst ~ s R src + t by Umeyama (1991), written directly in numpy."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    xs, xd = src - mu_s, dst - mu_d
    cov = xd.T @ xs / len(src)
    U, D, Vt = np.linalg.svd(cov)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1
    R = U @ S @ Vt
    s = float(np.trace(np.diag(D) @ S) / xs.var(0).sum()) if with_scale else 1.0
    return R, mu_d - s * R @ mu_s, s


def test_ape_agrees_with_direct_numpy_umeyama() -> None:
    rng = np.random.default_rng(7)
    t, gt = _circle()
    gt[:, 2, 3] = rng.normal(0.0, 1.0, N)  # not planar
    est = gt.copy()
    est[:, :3, 3] = 0.7 * gt[:, :3, 3] + rng.normal(0.0, 0.2, (N, 3))
    res = evaluate_trajectory(t, est, t, gt)
    for key, with_scale in (("sim3", True), ("se3", False)):
        R, tr, s = _umeyama(est[:, :3, 3], gt[:, :3, 3], with_scale)
        aligned = s * est[:, :3, 3] @ R.T + tr
        err = np.linalg.norm(aligned - gt[:, :3, 3], axis=1)
        assert res[key]["ape_m"]["rmse"] == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-9)
        assert res[key]["ape_m"]["max"] == pytest.approx(err.max(), rel=1e-9)
        assert res[key]["scale"] == pytest.approx(s, rel=1e-9)


def test_association_by_timestamp() -> None:
    t, gt = _circle()
    keep = np.arange(0, N, 2)
    res = evaluate_trajectory(t[keep] + 0.004, gt[keep], t, gt)
    assert res["num_matched"] == len(keep)
    assert res["sim3"]["ape_m"]["rmse"] == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ValueError, match="within"):
        evaluate_trajectory(t + 5.0, gt, t, gt)


def test_bad_input_raises() -> None:
    t, gt = _circle()
    with pytest.raises(ValueError, match="est_poses"):
        evaluate_trajectory(t, gt[:, :3], t, gt)
    with pytest.raises(ValueError, match="est_times"):
        evaluate_trajectory(t[:-1], gt, t, gt)
    with pytest.raises(ValueError, match="at least 3"):
        evaluate_trajectory(t[:2], gt[:2], t, gt)


def _straight(n: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """1 m per frame along z, camera axes unrotated."""
    gt = np.tile(np.eye(4), (n, 1, 1))
    gt[:, 2, 3] = np.arange(n) * 1.0
    return np.arange(n) * 0.1, gt


def _similarity(poses: np.ndarray, R: np.ndarray, t: np.ndarray, s: float) -> np.ndarray:
    out = poses.copy()
    out[:, :3, :3] = R @ poses[:, :3, :3]
    out[:, :3, 3] = s * poses[:, :3, 3] @ R.T + t
    return out


def test_straight_path_aligns_on_positions_and_pose_axes() -> None:
    """A straight path leaves the rotation about it to the poses' axes. An estimate that is a
    similarity of the ground truth, its first pose turned by 3 degrees, is aligned (to 2
    mm) on all the others: the first pose alone (the old fallback) would tilt the whole path by
    3 degrees, about 1.5 m at its end."""
    times, gt = _straight()
    R = Rotation.from_euler("xyz", [0.4, -1.1, 0.3]).as_matrix()
    est = _similarity(gt, R, np.array([3.0, -1.0, 2.0]), 0.5)
    est[0, :3, :3] = est[0, :3, :3] @ Rotation.from_euler("y", 3.0, degrees=True).as_matrix()
    m = evaluate_trajectory(times, est, times, gt)
    assert m["sim3"]["alignment"] == m["se3"]["alignment"] == STRAIGHT_PATH_METHOD
    assert m["sim3"]["scale"] == pytest.approx(2.0, rel=1e-6)
    assert m["sim3"]["ape_m"]["max"] < 2e-3
    # rigidly, a half-size path is off by half its spread about the centre
    expected = np.abs(0.5 * (np.arange(30) - 14.5))
    assert m["se3"]["ape_m"]["max"] == pytest.approx(expected.max(), rel=1e-3)


def test_straight_path_uses_every_pose_not_the_first() -> None:
    times, gt = _straight()
    est = gt.copy()
    yaw = Rotation.from_euler("y", 2.0, degrees=True).as_matrix()
    est[0, :3, :3] = yaw  # only the first orientation is wrong
    est[:, 0, 3] += 0.02 * np.sin(np.arange(30))  # and some lateral noise, zero mean
    m = evaluate_trajectory(times, est, times, gt)
    assert m["se3"]["ape_m"]["rmse"] < 0.03
    assert m["sim3"]["ape_m"]["rmse"] < 0.03


def _path(rng: np.random.Generator, n: int, straight: bool) -> np.ndarray:
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    steps = rng.uniform(0.5, 1.5, n)
    poses = np.tile(np.eye(4), (n, 1, 1))
    poses[:, :3, 3] = np.cumsum(steps)[:, None] * direction
    if not straight:
        poses[:, :3, 3] += rng.normal(0.0, 2.0, (n, 3)).cumsum(axis=0)
    for i in range(n):
        poses[i, :3, :3] = Rotation.from_rotvec(rng.normal(0.0, 0.1, 3)).as_matrix()
    return poses


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), straight=st.booleans(), n=st.integers(3, 40))
def test_sim3_error_never_exceeds_se3_error(seed: int, straight: bool, n: int) -> None:
    """Sim(3) can always choose scale 1: on any path, straight or not, with any noise, its
    APE is at most the SE(3) APE of the same run."""
    rng = np.random.default_rng(seed)
    gt = _path(rng, n, straight)
    R = Rotation.from_rotvec(rng.normal(0.0, 1.0, 3)).as_matrix()
    est = _similarity(gt, R, rng.normal(0.0, 5.0, 3), float(rng.uniform(0.2, 3.0)))
    est[:, :3, 3] += rng.normal(0.0, float(rng.uniform(0.0, 0.5)), (n, 3))
    if straight and rng.uniform() < 0.5:  # an estimate as straight as its ground truth
        est[:, :3, 3] = _similarity(gt, R, np.zeros(3), 0.7)[:, :3, 3]
    times = np.arange(n) * 0.1
    m = evaluate_trajectory(times, est, times, gt)
    assert m["sim3"]["ape_m"]["rmse"] <= m["se3"]["ape_m"]["rmse"] + 1e-9


def test_viz_alignment_is_the_evaluations() -> None:
    """The pictures align with the very code ``motslam eval`` scores with."""
    from motslam.viz.align import align_sim3

    times, gt = _straight()
    est = _similarity(gt, Rotation.from_euler("z", 0.7).as_matrix(), np.ones(3), 0.5)
    a = align_sim3(times, est, times, gt)
    sim = align_poses(est, gt, True)
    np.testing.assert_array_equal(a.R, sim.R)
    assert a.scale == sim.scale and a.method == sim.method == STRAIGHT_PATH_METHOD
    np.testing.assert_allclose(a.poses(est)[:, :3, 3], gt[:, :3, 3], atol=1e-9)
