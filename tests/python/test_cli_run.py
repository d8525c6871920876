"""``motslam run``: settings files, plain image folders, rerun logging, run.json, errors."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motslam.cli import main
from motslam.config_file import load_config
from motslam.data import Sequence, read_tum_trajectory
from motslam.sim import generate

FRAMES = 12


@pytest.fixture(scope="module")
def seq_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return generate(
        "urban", tmp_path_factory.mktemp("urban"), frames=FRAMES, seed=0, width=416, height=128
    )


def test_run_with_a_config_file(seq_dir: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    cfg = tmp_path / "cfg.yaml"
    # inline mapping: deterministic, so that the second run below repeats the first
    cfg.write_text("mode: rgbd\nmapping: inline\norb:\n  n_features: 800\nfps: 5\n")
    out = tmp_path / "run"
    assert main(["run", str(seq_dir), "--out", str(out), "--config", str(cfg), "--quiet"]) == 0
    used = load_config(out / "config.yaml")
    assert (used.mode, used.mapping, used.n_features, used.fps) == ("rgbd", "inline", 800, 5.0)
    # the camera comes from the sequence, not from the file's default
    assert used.camera.width == 416 and used.camera.fx == pytest.approx(Sequence(seq_dir).K[0, 0])
    info = json.loads((out / "run.json").read_text())
    assert info["mode"] == "rgbd" and info["frontend"] == "oracle"
    assert info["layout"] == "sequence" and info["frames"] == [0, FRAMES]
    assert Path(info["gt_dir"]) == seq_dir.resolve()
    points = np.loadtxt(out / "map_points.txt")
    assert points.shape[1] == 3 and info["num_map_points"] == len(points) > 100
    captured = capsys.readouterr()
    assert "frames/s" in captured.out
    assert "motslam:" not in captured.err  # no progress bar when stderr is not a terminal
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["trajectory"]["num_matched"] == FRAMES
    # the run's config.yaml reads back as a --config file: same settings, same trajectory
    out2 = tmp_path / "run2"
    main(["run", str(seq_dir), "--out", str(out2), "--config", str(out / "config.yaml"), "--quiet"])
    assert np.allclose(
        read_tum_trajectory(out2 / "trajectory.txt")[1],
        read_tum_trajectory(out / "trajectory.txt")[1],
    )


def test_mapping_inline_by_default_and_thread_as_asked(seq_dir: Path, tmp_path: Path) -> None:
    """``motslam run`` maps inline unless --mapping or the settings file says otherwise."""
    runs = {"default": [], "inline": ["--mapping", "inline"], "thread": ["--mapping", "thread"]}
    for name, extra in runs.items():
        out = tmp_path / name
        args = ["run", str(seq_dir), "--out", str(out), "--quiet", "--end", "6", *extra]
        assert main(args) == 0
        expected = "thread" if name == "thread" else "inline"
        assert load_config(out / "config.yaml").mapping == expected, name
        assert len(read_tum_trajectory(out / "trajectory.txt")[0]) == 6
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("mapping: thread\n")
    out = tmp_path / "file"
    assert main(["run", str(seq_dir), "--out", str(out), "--config", str(cfg), "--quiet"]) == 0
    assert load_config(out / "config.yaml").mapping == "thread"


def test_bad_config_file_is_an_error(seq_dir: Path, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("n_feature: 800\n")
    code = main(["run", str(seq_dir), "--out", str(tmp_path / "r"), "--config", str(cfg)])
    assert code == 2
    assert "unknown keys n_feature" in capsys.readouterr().err


def test_run_on_a_plain_image_folder(seq_dir: Path, tmp_path: Path) -> None:
    images = tmp_path / "frames"
    shutil.copytree(seq_dir / "image_02", images)
    K = Sequence(seq_dir).K
    intr = f"{K[0, 0]},{K[1, 1]},{K[0, 2]},{K[1, 2]}"
    out = tmp_path / "run"
    args = ["run", "--images", str(images), "--intrinsics", intr, "--out", str(out), "--quiet"]
    assert main([*args, "--end", "6"]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["layout"] == "images" and info["mode"] == "mono"
    assert info["intrinsics"] == intr and info["gt_dir"] is None
    assert len((out / "states.txt").read_text().splitlines()) == 6
    assert not (out / "metrics.json").exists()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--images", "X"], "intrinsics: --images needs --intrinsics"),
        ([], "source: expected SOURCE"),
        (["--images", "X", "--intrinsics", "1,2,3"], "intrinsics: expected 'fx,fy,cx,cy'"),
    ],
)
def test_source_errors(tmp_path: Path, capsys, extra: list[str], message: str) -> None:  # type: ignore[no-untyped-def]
    images = tmp_path / "X"
    images.mkdir()
    (images / "a.png").write_bytes(b"")
    args = [a if a != "X" else str(images) for a in extra]
    assert main(["run", "--out", str(tmp_path / "o"), *args]) == 2
    assert message in capsys.readouterr().err


def test_rerun_recording(seq_dir: Path, tmp_path: Path) -> None:
    pytest.importorskip("rerun", reason="rerun-sdk not installed")
    rrd = tmp_path / "run.rrd"
    out = tmp_path / "run"
    code = main(
        ["run", str(seq_dir), "--out", str(out), "--end", "4", "--rerun", str(rrd), "--quiet"]
    )
    assert code == 0
    data = rrd.read_bytes()
    assert data[:4] == b"RRF2" and len(data) > 4 * 416 * 128  # four images at least
    viewer = Path(sys.executable).parent / "rerun"
    if viewer.is_file():  # the package's own reader lists what was logged
        text = subprocess.run(
            [str(viewer), "rrd", "print", str(rrd)], capture_output=True, text=True, timeout=120
        ).stdout
        for entity in (
            "/world/camera/image",
            "/world/camera/boxes3d",
            "/world/path",
            "/world/points",
            "/world/camera/image/detections",
        ):
            assert entity in text, entity


def test_rerun_without_the_package_names_it(
    seq_dir: Path, tmp_path: Path, monkeypatch, capsys
) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun raises ImportError
    code = main(["run", str(seq_dir), "--out", str(tmp_path / "o"), "--rerun", "x.rrd"])
    assert code == 2
    assert "pip install rerun-sdk" in capsys.readouterr().err


def test_run_on_a_kitti_raw_drive_writes_its_ground_truth(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    from test_loaders_kitti import write_raw_drive

    from motslam.data import read_kitti_poses
    from motslam.loaders import KittiRawLoader

    drive, _ = write_raw_drive(tmp_path)
    out = tmp_path / "run"
    assert main(["run", str(drive), "--out", str(out), "--start", "1", "--quiet"]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["layout"] == "kitti_raw" and info["mode"] == "mono"
    assert Path(info["gt_dir"]) == (out / "ground_truth").resolve()
    gt = KittiRawLoader(drive).gt_poses
    assert gt is not None
    assert np.allclose(read_kitti_poses(out / "ground_truth" / "poses.txt"), gt[1:])
    # 6x4 images: nothing to track, so no trajectory to score (and no crash)
    assert (out / "states.txt").read_text().split()[1::2] == ["initializing"] * 5
    assert not (out / "metrics.json").exists()
    assert main(["eval", str(out)]) == 2
    assert main(["plot", str(out), "--out", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err
    assert "nothing to score" in err and "nothing to draw" in err
