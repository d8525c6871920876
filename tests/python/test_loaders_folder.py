"""Image-folder and sequence-folder loaders, and the layout detection of open_loader."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from motslam.data import Sequence, read_calib, read_kitti_poses, write_image, write_kitti_poses
from motslam.frontends import OracleFrontend
from motslam.loaders import (
    ImageFolderLoader,
    SequenceLoader,
    detect_layout,
    open_loader,
    parse_intrinsics,
)
from motslam.sim import generate

SHARED_DATA = Path(
    os.environ.get(
        "MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[2].parent / "shared" / "data"
    )
)
SNIPPET = SHARED_DATA / "kitti_odom_snippets" / "seq06_f000-050"


@pytest.fixture(scope="module")
def seq_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return generate("parked", tmp_path_factory.mktemp("parked"), frames=4, width=320, height=96)


def test_parse_intrinsics() -> None:
    assert parse_intrinsics("718.9,718.9,607.2,185.2") == (718.9, 718.9, 607.2, 185.2)
    assert parse_intrinsics("1 2 3 4") == (1.0, 2.0, 3.0, 4.0)
    for bad in ("1,2,3", "a,b,c,d", "0,1,2,3", "1,2,3,4,5"):
        with pytest.raises(ValueError, match="intrinsics: expected 'fx,fy,cx,cy'"):
            parse_intrinsics(bad)


def test_image_folder_in_name_order_with_times_and_poses(tmp_path: Path) -> None:
    folder = tmp_path / "imgs"
    for name, value in (("b.png", 2), ("a.jpg", 1), ("c.png", 3)):
        write_image(folder / "x.png", np.full((6, 8, 3), value, np.uint8))
        (folder / "x.png").rename(folder / name)
    (folder / "notes.txt").write_text("not an image\n")
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[:, 2, 3] = [0.0, 1.0, 2.0]
    write_kitti_poses(tmp_path / "poses.txt", poses)
    loader = ImageFolderLoader(folder, "100,101,4,3", fps=20, poses=tmp_path / "poses.txt")
    assert len(loader) == 3
    assert [p.name for p in loader.files] == ["a.jpg", "b.png", "c.png"]
    assert [int(f.image[0, 0, 0]) for f in loader] == [1, 2, 3]
    cam = loader.camera
    assert (cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height) == (100, 101, 4, 3, 8, 6)
    assert np.allclose(loader.times, [0.0, 0.05, 0.1])
    T_wc = loader.truth(2).T_wc
    assert T_wc is not None and T_wc[2, 3] == 2.0
    assert detect_layout(folder) == "images"
    with pytest.raises(ValueError, match="intrinsics: a folder of images"):
        open_loader(folder)
    with pytest.raises(ValueError, match="'oracle' degrades ground-truth objects or depth"):
        open_loader(folder, intrinsics="1,1,0,0", frontend="oracle")
    write_kitti_poses(tmp_path / "short.txt", poses[:2])
    with pytest.raises(ValueError, match="2 poses for 3 frames"):
        _ = ImageFolderLoader(folder, (1, 1, 0, 0), poses=tmp_path / "short.txt").gt_poses
    with pytest.raises(ValueError, match="no image files"):
        ImageFolderLoader(tmp_path, (1, 1, 0, 0))


@pytest.mark.skipif(not SNIPPET.is_dir(), reason=f"shared KITTI odometry snippet absent: {SNIPPET}")
def test_image_folder_on_the_kitti_odometry_snippet() -> None:
    K = read_calib(SNIPPET / "calib.txt").K
    intrinsics = (K[0, 0], K[1, 1], K[0, 2], K[1, 2])
    loader = ImageFolderLoader(SNIPPET / "image_0", intrinsics, poses=SNIPPET / "poses.txt")
    assert len(loader) == 51
    assert loader.camera.fx == pytest.approx(707.0912)
    assert (loader.camera.width, loader.camera.height) == (1226, 370)
    frame = loader[0]
    assert frame.image.shape == (370, 1226) and frame.image.dtype == np.uint8
    gt = loader.gt_poses
    assert gt is not None and np.allclose(gt[0], np.eye(4))
    assert np.allclose(gt, read_kitti_poses(SNIPPET / "poses.txt"))


def test_sequence_loader_gives_the_front_end_inputs(seq_dir: Path) -> None:
    loader = open_loader(seq_dir, frontend="oracle", seed=3)
    assert isinstance(loader, OracleFrontend) and detect_layout(seq_dir) == "sequence"
    assert isinstance(loader.source, SequenceLoader)
    seq = Sequence(seq_dir)
    ref = OracleFrontend(seq, seed=3)[2]
    got = loader[2]
    assert np.array_equal(got.image, ref.image)
    assert got.depth is not None and ref.depth is not None
    assert np.array_equal(got.depth, ref.depth)
    assert np.array_equal(got.detections.boxes, ref.detections.boxes)
    assert got.timestamp == ref.timestamp
    assert loader.gt_poses is not None and seq.poses is not None
    assert np.allclose(loader.gt_poses, seq.poses)
    truth = loader.truth(1)
    assert truth.labels is not None and seq.labels is not None
    assert len(truth.labels) == len(seq.labels.for_frame(1)) > 0
    plain = open_loader(seq_dir)
    assert plain[0].depth is None and len(plain[0].detections) == 0
    with pytest.raises(ValueError, match="frontend: expected one of"):
        SequenceLoader(seq_dir, frontend="neural-nets")


def test_detect_layout_names_what_it_expected(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="none of: a sequence folder"):
        detect_layout(tmp_path / "empty")
    with pytest.raises(ValueError, match="source: expected a folder"):
        detect_layout(tmp_path / "missing")
