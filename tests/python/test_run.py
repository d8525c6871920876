"""``motslam run`` end to end: a synthetic sequence in, docs/design.md section 4.2's results out."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import motslam
from motslam.cli import main
from motslam.data import Sequence, read_kitti_poses, read_tum_trajectory
from motslam.frontends import OracleFrontend
from motslam.sim import generate

FRAMES = 30


@pytest.fixture(scope="module")
def seq_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return generate("static", tmp_path_factory.mktemp("static"), frames=FRAMES, seed=1)


def test_run_writes_results_and_scores_them(seq_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main(["run", str(seq_dir), "--out", str(out), "--no-progress"]) == 0
    times, poses = read_tum_trajectory(out / "trajectory.txt")
    assert poses.shape == (FRAMES, 4, 4)
    assert np.allclose(times, Sequence(seq_dir).times)
    assert np.allclose(read_kitti_poses(out / "trajectory_kitti.txt"), poses, atol=1e-6)
    states = (out / "states.txt").read_text().split()
    assert states[1::2] == ["ok"] * FRAMES
    metrics = json.loads((out / "metrics.json").read_text())
    traj = metrics["trajectory"]
    assert traj["num_matched"] == FRAMES
    # metric map from the (degraded) depth: SE(3)-aligned APE well under 1 % of the path
    assert traj["se3"]["ape_rmse_percent"] < 1.0


def test_python_api_equals_the_command(seq_dir: Path, tmp_path: Path) -> None:
    """motslam.System over the oracle's FrameInputs gives the trajectory `motslam run` wrote."""
    out = tmp_path / "run"
    # Inline mapping, the engine's default and deterministic (the command's default is thread).
    args = ["run", str(seq_dir), "--out", str(out), "--no-progress", "--end", "10"]
    main([*args, "--mapping", "inline"])
    seq = Sequence(seq_dir)
    system = motslam.System(motslam.Config(camera=seq.camera, mode="motslam"))
    frames = OracleFrontend(seq, seed=0)
    for i in range(10):
        assert system.step(frames[i]).tracking_state == "ok"
    _, poses = system.trajectory()
    _, written = read_tum_trajectory(out / "trajectory.txt")
    assert np.allclose(poses, written, atol=1e-9)


def test_images_and_calib_only_run_monocular(seq_dir: Path, tmp_path: Path) -> None:
    """A folder with only image_02/ and calib.txt runs in mono mode without detections."""
    plain = tmp_path / "plain"
    shutil.copytree(seq_dir / "image_02", plain / "image_02")
    shutil.copy(seq_dir / "calib.txt", plain / "calib.txt")
    out = tmp_path / "run"
    assert main(["run", str(plain), "--out", str(out), "--no-progress", "--end", "5"]) == 0
    assert (out / "trajectory.txt").is_file()
    assert not (out / "metrics.json").exists()
    assert len((out / "states.txt").read_text().splitlines()) == 5


def test_bad_frame_range_is_an_error(seq_dir: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    code = main(["run", str(seq_dir), "--out", str(tmp_path), "--start", "5", "--end", "3"])
    assert code == 2
    assert "start, end" in capsys.readouterr().err
