"""``motslam run --frontend neural``: checkpoints from --weights, errors that name the files."""

from __future__ import annotations

from pathlib import Path

import pytest

torch = pytest.importorskip("torch", reason="the neural front-end needs torch")
import torchvision  # noqa: E402, F401  (loaded before motslam.sim's EGL context, see run.py)

import motslam.sim  # noqa: E402
from motslam.cli import main  # noqa: E402
from motslam.data import read_tum_trajectory  # noqa: E402
from motslam.nets.maskrcnn import MaskRCNN  # noqa: E402


@pytest.fixture(scope="module")
def seq_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cli_neural") / "seq"
    return motslam.sim.generate("urban", out, frames=3, width=320, height=96)


def test_missing_weights_folder_names_every_file(
    seq_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["run", str(seq_dir), "--out", str(tmp_path / "o"), "--frontend", "neural",
                 "--weights", str(tmp_path), "--quiet"])  # fmt: skip
    err = capsys.readouterr().err
    assert code != 0
    for name in ("maskrcnn_r50_fpn.pth", "dd3d_dla34_kitti.pth", "bts_densenet161_kitti.pth"):
        assert str(tmp_path / name) in err
    assert "checkpoint file not found" in err


def test_neural_needs_weights(
    seq_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["run", str(seq_dir), "--out", str(tmp_path / "o"), "--frontend", "neural"])
    assert code != 0
    assert "weights: --frontend neural needs --weights" in capsys.readouterr().err


def test_run_with_a_saved_mask_rcnn(seq_dir: Path, tmp_path: Path) -> None:
    """Random weights saved as a checkpoint load through the CLI and the run covers every
    frame (no depth network, so the run is monocular and stays initialising)."""
    torch.set_num_threads(1)
    weights = tmp_path / "weights"
    weights.mkdir()
    MaskRCNN(random_init=True).save(weights / "maskrcnn_r50_fpn.pth")
    out = tmp_path / "out"
    code = main(["run", str(seq_dir), "--out", str(out), "--frontend", "neural",
                 "--weights", str(weights), "--networks", "maskrcnn", "--quiet"])  # fmt: skip
    assert code == 0
    states = (out / "states.txt").read_text().split("\n")
    assert len([s for s in states if s.strip()]) == 3
    times, _ = read_tum_trajectory(out / "trajectory.txt")
    assert len(times) <= 3


def test_prefetch_flag_keeps_the_outputs(
    seq_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--prefetch 0`` (networks, then the engine) and the default prefetch of 2 write the
    same results; a negative count is refused by name."""
    import threading

    torch.set_num_threads(1)
    torch.manual_seed(0)
    weights = tmp_path / "weights"
    weights.mkdir()
    MaskRCNN(random_init=True).save(weights / "maskrcnn_r50_fpn.pth")
    outs = []
    for extra in (["--prefetch", "0"], []):
        out = tmp_path / f"out{len(outs)}"
        args = ["run", str(seq_dir), "--out", str(out), "--frontend", "neural",
                "--weights", str(weights), "--networks", "maskrcnn", "--quiet"]  # fmt: skip
        code = main(args + extra)
        assert code == 0
        outs.append(out)
    for name in ("states.txt", "trajectory.txt", "map_points.txt"):
        assert (outs[0] / name).read_text() == (outs[1] / name).read_text(), name
    assert not [t for t in threading.enumerate() if t.name.startswith("motslam-")]
    code = main(["run", str(seq_dir), "--out", str(tmp_path / "bad"), "--frontend", "neural",
                 "--weights", str(weights), "--prefetch", "-1"])  # fmt: skip
    assert code != 0
    assert "prefetch: expected an integer >= 0, got -1" in capsys.readouterr().err
