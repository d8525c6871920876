"""End to end: the RGB-D tracking backbone on a synthetic static sequence, against poses.txt."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from motslam import _core
from motslam.data import Sequence
from motslam.eval import evaluate_trajectory
from motslam.frontends import OracleFrontend
from motslam.sim import generate

FRAMES = 40


@pytest.fixture(scope="module")
def seq(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    return Sequence(generate("static", tmp_path_factory.mktemp("static"), frames=FRAMES, seed=0))


def _config(seq: Sequence, mode: str = "rgbd") -> _core.Config:
    K = seq.K
    w, h = seq.image_size
    return _core.Config(
        camera=_core.PinholeCamera(K[0, 0], K[1, 1], K[0, 2], K[1, 2], w, h), mode=mode
    )


def _run(
    seq: Sequence, depths: list[npt.NDArray[np.float32]], mode: str = "rgbd"
) -> tuple[
    list[str], npt.NDArray[np.float64], npt.NDArray[np.float64], list[npt.NDArray[np.float64]]
]:
    """States, trajectory (timestamps, T_wc) and the per-step T_wc of one run."""
    system = _core.System(_config(seq, mode))
    states, step_poses = [], []
    for i in range(len(seq)):
        out = system.step(seq.image(i), depth=depths[i], timestamp=float(seq.times[i]))
        states.append(out.tracking_state)
        step_poses.append(out.T_wc)
    times, poses = system.trajectory()
    return states, times, poses, step_poses


@pytest.fixture(scope="module")
def gt_depths(seq: Sequence) -> list[npt.NDArray[np.float32]]:
    depths = [seq.depth(i) for i in range(len(seq))]
    assert all(d is not None for d in depths)
    return depths  # type: ignore[return-value]


@pytest.fixture(scope="module")
def gt_run(seq: Sequence, gt_depths: list[npt.NDArray[np.float32]]) -> tuple:
    return _run(seq, gt_depths)


def _ape_percent(
    seq: Sequence, times: npt.NDArray[np.float64], poses: npt.NDArray[np.float64]
) -> dict:
    assert seq.poses is not None
    m = evaluate_trajectory(times, poses, seq.times, seq.poses)
    assert m["num_matched"] == len(seq)
    return {"se3": m["se3"]["ape_rmse_percent"], "sim3": m["sim3"]["ape_rmse_percent"]}


def test_ground_truth_depth_tracks_every_frame_accurately(seq: Sequence, gt_run: tuple) -> None:
    states, times, poses, _ = gt_run
    assert states == ["ok"] * len(seq)
    ape = _ape_percent(seq, times, poses)
    # Measured 0.04 % (SE3) with exact depth; 0.3 % leaves room without hiding a scale drift.
    assert ape["se3"] < 0.3, ape


def test_oracle_depth_tracks_every_frame(seq: Sequence) -> None:
    frontend = OracleFrontend(seq)
    depths = [frontend[i].depth for i in range(len(seq))]
    states, times, poses, _ = _run(seq, depths)  # type: ignore[arg-type]
    assert states == ["ok"] * len(seq)
    ape = _ape_percent(seq, times, poses)
    # The depth's smooth multiplicative error (AbsRel ~0.06) sets the map's scale.
    assert ape["se3"] < 1.0, ape
    assert ape["sim3"] < 0.7, ape


def test_two_runs_are_identical(
    seq: Sequence, gt_depths: list[npt.NDArray[np.float32]], gt_run: tuple
) -> None:
    states, times, poses, step_poses = _run(seq, gt_depths)
    assert states == gt_run[0]
    assert np.array_equal(times, gt_run[1])
    assert np.array_equal(poses, gt_run[2])
    assert all(np.array_equal(a, b) for a, b in zip(step_poses, gt_run[3], strict=True))


def test_trajectory_and_map_outputs(
    seq: Sequence, gt_depths: list[npt.NDArray[np.float32]]
) -> None:
    system = _core.System(_config(seq))
    out = system.step(seq.image(0), depth=gt_depths[0], timestamp=0.0)
    assert out.tracking_state == "ok" and out.is_keyframe and out.frame_id == 0
    np.testing.assert_allclose(out.T_wc, np.eye(4), atol=1e-12)
    points = system.map_points()
    assert points.ndim == 2 and points.shape[1] == 3 and len(points) == out.num_tracked >= 500
    # Map points of the first frame lie at their depths along the camera's rays.
    assert np.all(points[:, 2] > 0.1) and np.all(points[:, 2] <= 80.0)
    np.testing.assert_array_equal(system.keyframe_ids(), [0])
    times, poses = system.trajectory()
    assert times.shape == (1,) and poses.shape == (1, 4, 4)


def test_mono_mode_ignores_depth(seq: Sequence) -> None:
    with_depth, without = _core.System(_config(seq, "mono")), _core.System(_config(seq, "mono"))
    for i in range(3):
        a = with_depth.step(seq.image(i), depth=seq.depth(i), timestamp=float(seq.times[i]))
        b = without.step(seq.image(i), timestamp=float(seq.times[i]))
        assert a.tracking_state == b.tracking_state
        np.testing.assert_array_equal(a.T_wc, b.T_wc)
        if i == 0:  # the first frame waits for a second view
            assert a.tracking_state == "initializing"
            np.testing.assert_array_equal(a.T_wc, np.eye(4))


def test_no_depth_never_initialises_rgbd(seq: Sequence) -> None:
    system = _core.System(_config(seq))
    out = system.step(seq.image(0), timestamp=0.0)
    assert out.tracking_state == "initializing" and not out.is_keyframe


def test_bad_inputs_raise_value_error_naming_the_field(
    seq: Sequence, gt_depths: list[npt.NDArray[np.float32]]
) -> None:
    system = _core.System(_config(seq))
    image = seq.image(0)
    with pytest.raises(ValueError, match="image"):
        system.step(image[:, :-1])
    with pytest.raises(ValueError, match="image"):
        system.step(image.astype(np.float32))
    with pytest.raises(ValueError, match="depth"):
        system.step(image, depth=gt_depths[0][:-1])
    with pytest.raises(ValueError, match="depth"):
        system.step(image, depth=gt_depths[0].astype(np.int32))
    with pytest.raises(ValueError, match="boxes"):
        system.step(image, boxes=np.array([[0.0, 0.0, np.nan, 1.0]]), scores=np.ones(1))
    with pytest.raises(ValueError, match="detections"):
        system.step(image, boxes=np.zeros((2, 4)), scores=np.ones(3))
    with pytest.raises(ValueError, match="mode"):
        _core.Config(mode="stereo")
    with pytest.raises(ValueError, match="no setting"):
        _core.Config(no_such_setting=1)
    # A rejected frame leaves no trace.
    assert system.trajectory()[0].shape == (0,)
    out = system.step(
        image,
        depth=gt_depths[0],
        boxes=np.array([[0.0, 0.0, 1.0, 1.0]]),
        masks=np.zeros((1,) + image.shape[:2], bool),
    )
    assert out.frame_id == 0 and out.tracking_state == "ok"


def test_a_blank_frame_is_lost_and_tracking_resumes(
    seq: Sequence, gt_depths: list[npt.NDArray[np.float32]]
) -> None:
    system = _core.System(_config(seq))
    states = []
    for i in range(12):
        image = seq.image(i)
        if i == 6:
            image = np.zeros_like(image)  # no features at all
        states.append(system.step(image, depth=gt_depths[i], timestamp=float(seq.times[i])))
    # The frame after the blank one is tracked again from the kept velocity: "relocalized".
    assert [s.tracking_state for s in states] == ["ok"] * 6 + ["lost", "relocalized"] + ["ok"] * 4
    _, poses = system.trajectory()
    assert seq.poses is not None
    # The lost frame holds the constant-velocity prediction; the next frames are tracked again.
    err = np.linalg.norm(poses[:, :3, 3] - seq.poses[:12, :3, 3], axis=1)
    assert err[6] < 0.5 and np.all(err[7:] < 0.1), err
