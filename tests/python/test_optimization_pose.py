"""optimize_pose bindings: a synthetic camera with gross outliers, against the true pose."""

from __future__ import annotations

import numpy as np
import pytest

from motslam._core import PoseOptimizationResult, octave_inv_sigma2, optimize_pose
from motslam.geometry import SE3, PinholeCamera


@pytest.fixture
def cam() -> PinholeCamera:
    return PinholeCamera(721.5377, 721.5377, 609.5593, 172.854, 1242, 375)


def _scene(
    cam: PinholeCamera, n: int, outlier_fraction: float, seed: int
) -> tuple[SE3, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """True T_cw, pixels, world points, inv_sigma2 and the outlier mask of a random scene."""
    rng = np.random.default_rng(seed)
    T_cw = SE3.exp(np.array([1.0, -0.3, 5.0, 0.02, -0.4, 0.05]))
    uv_true = rng.uniform([0.0, 0.0], [cam.width, cam.height], size=(n, 2))
    depth = rng.uniform(4.0, 50.0, size=n)
    points_w = T_cw.inverse().act(cam.unproject(uv_true, depth))
    octave = rng.integers(0, 8, size=n)
    sigma = 1.2**octave
    uv = uv_true + sigma[:, None] * rng.normal(size=(n, 2))
    outlier = rng.uniform(size=n) < outlier_fraction
    # Gross outliers: shifted by 30-200 sigma in a random direction.
    angle = rng.uniform(0.0, 2.0 * np.pi, size=n)
    shift = rng.uniform(30.0, 200.0, size=n) * sigma
    uv[outlier] = uv_true[outlier] + (shift[:, None] * np.c_[np.cos(angle), np.sin(angle)])[outlier]
    inv_sigma2 = np.array([octave_inv_sigma2(int(o)) for o in octave])
    return T_cw, uv, points_w, inv_sigma2, outlier


def _errors(a: SE3, b: SE3) -> tuple[float, float]:
    """Translation (m) and rotation (deg) of a^-1 b."""
    d = (a.inverse() * b).log()
    return float(np.linalg.norm((a.inverse() * b).translation())), float(
        np.degrees(np.linalg.norm(d[3:]))
    )


def test_recovers_pose_and_outliers(cam: PinholeCamera) -> None:
    T_cw, uv, points_w, inv_sigma2, outlier = _scene(cam, 500, 0.2, 0)
    T_init = T_cw * SE3.exp(np.array([0.17, -0.17, 0.17, 0.03, 0.03, -0.03]))  # 0.3 m, 3 deg
    r = optimize_pose(cam, T_init, uv, points_w, inv_sigma2)
    assert isinstance(r, PoseOptimizationResult)
    assert r.success and r.passes_run == 4
    dt, dr = _errors(T_cw, r.T_cw)
    assert dt < 0.03 and dr < 0.1
    flagged = ~r.inliers
    assert r.inliers.dtype == bool and r.inliers.shape == (500,)
    assert r.num_inliers == int(r.inliers.sum())
    recall = (flagged & outlier).sum() / outlier.sum()
    precision = (flagged & outlier).sum() / flagged.sum()
    assert recall >= 0.99
    assert precision >= 0.75  # ~5 % of the inliers exceed chi2 5.991 by construction


def test_without_robust_passes_is_worse(cam: PinholeCamera) -> None:
    T_cw, uv, points_w, inv_sigma2, _ = _scene(cam, 300, 0.2, 1)
    T_init = T_cw * SE3.exp(np.array([0.1, 0.1, 0.1, 0.01, 0.01, 0.01]))
    robust = optimize_pose(cam, T_init, uv, points_w, inv_sigma2)
    plain = optimize_pose(cam, T_init, uv, points_w, inv_sigma2, passes=1, robust_passes=0)
    assert _errors(T_cw, plain.T_cw)[0] > 3.0 * _errors(T_cw, robust.T_cw)[0]


def test_too_few_and_bad_arguments(cam: PinholeCamera) -> None:
    T_cw, uv, points_w, _, _ = _scene(cam, 6, 0.0, 2)
    r = optimize_pose(cam, T_cw, uv, points_w)
    assert not r.success and r.num_inliers == 0 and not r.inliers.any()
    np.testing.assert_array_equal(r.T_cw.matrix(), T_cw.matrix())
    with pytest.raises(ValueError, match="points_w"):
        optimize_pose(cam, T_cw, uv, points_w[:3])
    with pytest.raises(ValueError, match="inv_sigma2"):
        optimize_pose(cam, T_cw, uv, points_w, np.zeros(len(uv)))
    with pytest.raises(ValueError, match="passes"):
        optimize_pose(cam, T_cw, uv, points_w, passes=0)
    assert octave_inv_sigma2(2) == pytest.approx(1.0 / 1.2**4)


def test_the_built_in_solver_gives_ceres_pose_and_inliers(cam: PinholeCamera) -> None:
    T_cw, uv, points_w, inv_sigma2, _ = _scene(cam, 800, 0.25, 3)
    T_init = T_cw * SE3.exp(np.array([0.3, -0.2, 0.4, 0.05, -0.04, 0.03]))
    ours = optimize_pose(cam, T_init, uv, points_w, inv_sigma2)
    ceres = optimize_pose(cam, T_init, uv, points_w, inv_sigma2, use_ceres=True)
    assert ours.success and ceres.success
    np.testing.assert_array_equal(ours.inliers, ceres.inliers)
    assert ours.iterations == ceres.iterations
    np.testing.assert_allclose(ours.T_cw.matrix(), ceres.T_cw.matrix(), rtol=0, atol=1e-10)
    assert _errors(T_cw, ours.T_cw)[0] < 0.03
