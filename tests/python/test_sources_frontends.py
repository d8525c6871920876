"""Every source with every front-end through one front-end interface (issue 16).

One synthetic sequence is laid out as every source (:mod:`source_fixtures`); each source runs
``motslam run`` with ``none``, ``precomputed`` (each detection format, each mask format) and
``oracle`` where it has ground truth, and the neural front-end with random-weight checkpoints
saved to a weights folder (every subset of the three networks on the sequence folder, all
three on the other sources).
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

try:  # torchvision's ops library segfaults when first loaded after an EGL context exists
    import torchvision  # noqa: F401
except ImportError:
    pass

from source_fixtures import SCORE, Sources, detection_rows, make_sources

import motslam.sim
from motslam.cli import main
from motslam.data import Sequence, read_tum_trajectory
from motslam.frontends import OracleFrontend, PrecomputedFrontend, make_frontend
from motslam.labels import CLASS_IDS
from motslam.loaders import open_loader

pytest.importorskip("av", reason="the video source needs PyAV")
N = 5


@pytest.fixture(scope="module")
def sources(tmp_path_factory: pytest.TempPathFactory) -> Sources:
    root = tmp_path_factory.mktemp("sources")
    seq = motslam.sim.generate("urban", root / "seq", frames=N, width=320, height=96, seed=3)
    return make_sources(seq, root)


def _source_args(sources: Sources, name: str) -> list[str]:
    return {
        "sequence": [str(sources.sequence)],
        "kitti_raw": [str(sources.kitti_raw)],
        "kitti_tracking": [str(sources.kitti_tracking), "--seq", "3"],
        "images": [str(sources.images), "--intrinsics", sources.intrinsics],
        "video": [str(sources.video), "--intrinsics", sources.intrinsics],
    }[name]


def _open(sources: Sources, name: str):  # type: ignore[no-untyped-def]
    args = _source_args(sources, name)
    seq = args[2] if "--seq" in args else None
    intrinsics = args[2] if "--intrinsics" in args else None
    return open_loader(args[0], seq=seq, intrinsics=intrinsics)


SOURCES = ("sequence", "kitti_raw", "kitti_tracking", "images", "video")
WITH_LABELS = ("sequence", "kitti_tracking")


def _run(sources: Sources, name: str, out: Path, *extra: str) -> dict:  # type: ignore[type-arg]
    code = main(["run", *_source_args(sources, name), "--out", str(out), "--quiet", *extra])
    assert code == 0
    states = (out / "states.txt").read_text().split("\n")
    assert [s.split()[0] for s in states if s] == [str(i) for i in range(N)]
    times, _ = read_tum_trajectory(out / "trajectory.txt")
    loader = _open(sources, name)
    assert np.all(np.isin(np.round(times, 6), np.round(loader.times, 6)))
    return json.loads((out / "run.json").read_text())


def test_the_same_frames_from_every_source(sources: Sources) -> None:
    """The five layouts give the same images (the video up to its lossy coding), camera and
    frame count; times come from each source's own clock."""
    seq = Sequence(sources.sequence)
    for name in SOURCES:
        loader = _open(sources, name)
        assert len(loader) == N
        cam = loader.camera
        assert (cam.width, cam.height) == seq.image_size
        assert cam.fx == pytest.approx(seq.K[0, 0])
        image = loader.image(2)
        if name == "video":
            assert np.abs(image.astype(int) - seq.image(2).astype(int)).mean() < 3.0
        else:
            assert np.array_equal(image, seq.image(2))
    video = _open(sources, "video")
    np.testing.assert_allclose(video.times, np.arange(N) * 0.1, atol=1e-9)
    # going back and forward again decodes the same picture
    assert np.array_equal(video.image(4), video.image(4))
    assert np.array_equal(video.image(1), _open(sources, "video").image(1))


@pytest.mark.parametrize("name", SOURCES)
def test_none_and_precomputed_run_on_every_source(
    sources: Sources, name: str, tmp_path: Path
) -> None:
    info = _run(sources, name, tmp_path / "none", "--frontend", "none")
    assert info["frontend"] == "none" and info["mode"] == "mono"
    # a folder of images and a video have no stereo calib: the one of the detections is given
    calib = ["--calib", str(sources.replay_folder / "kitti_calib.txt")]
    info = _run(sources, name, tmp_path / "pre", "--frontend", "precomputed", "--detections",
                str(sources.tracking_file), "--masks", str(sources.mots_masks),
                *(calib if name in ("images", "video") else []))  # fmt: skip
    assert info["frontend"] == "precomputed"
    assert info["lenient"]["skipped_frames"] == []
    assert info["detections"] == str(sources.tracking_file.resolve())
    if name not in WITH_LABELS:
        with pytest.raises(ValueError, match="oracle"):
            make_frontend("oracle", _open(sources, name))


@pytest.mark.parametrize("name", WITH_LABELS)
def test_oracle_runs_where_the_source_has_ground_truth(
    sources: Sources, name: str, tmp_path: Path
) -> None:
    info = _run(sources, name, tmp_path / "o", "--frontend", "oracle")
    assert info["frontend"] == "oracle"
    # KITTI tracking has labels but no depth or masks: boxes of the labels, monocular
    front = make_frontend("oracle", _open(sources, name))
    assert isinstance(front, OracleFrontend)
    frame = front[1]
    assert len(frame.detections) > 0
    assert (frame.depth is not None) == (name == "sequence")
    assert (frame.detections.masks.size > 0) == (name == "sequence")


DETECTION_FORMATS = ("tracking_file", "object_folder", "replay_folder")


@pytest.mark.parametrize("fmt", DETECTION_FORMATS)
@pytest.mark.parametrize("name", SOURCES)
def test_every_detection_format_gives_the_labels_in_the_camera(
    sources: Sources, name: str, fmt: str
) -> None:
    """Detections written from the labels in KITTI's camera 0 come back as the labels in the
    camera (camera 2), on every source: the calib comes from the source (the replay folder
    carries its own)."""
    loader = _open(sources, name)
    path = getattr(sources, fmt)
    calib = None
    if name in ("images", "video", "sequence") and fmt != "replay_folder":
        calib = sources.replay_folder / "kitti_calib.txt"  # these sources have no stereo calib
    front = PrecomputedFrontend(loader, detections=path, calib=calib, depth=None)
    rows = detection_rows(Sequence(sources.sequence))
    if fmt == "replay_folder":
        rows = rows.select(rows.type == "Car")
    for i in range(N):
        expect = rows.for_frame(i)
        dets = front.detections(i)
        assert len(dets) == len(expect)
        order = np.lexsort(expect.bbox.T[::-1])
        got = np.lexsort(dets.boxes.T[::-1])
        w, h = loader.camera.width, loader.camera.height
        boxes = expect.bbox[order].copy()
        boxes[:, [0, 2]] = np.clip(boxes[:, [0, 2]], 0, w)
        boxes[:, [1, 3]] = np.clip(boxes[:, [1, 3]], 0, h)
        np.testing.assert_allclose(dets.boxes[got], boxes, atol=1e-9)
        np.testing.assert_array_equal(dets.scores, SCORE)
        labels = [CLASS_IDS[str(t)] for t in expect.type[order]]
        np.testing.assert_array_equal(dets.labels[got], labels)
        np.testing.assert_allclose(dets.boxes3d[got], expect.boxes3d[order], atol=1e-9)


@pytest.mark.parametrize("masks", ("mots_masks", "coco_masks"))
def test_masks_go_to_their_detections(sources: Sources, masks: str) -> None:
    """A detection takes the instance mask of its own object, from KITTI-MOTS PNGs and from
    COCO RLE alike (one whose label box and visible pixels overlap too little gets none)."""
    seq = Sequence(sources.sequence)
    front = PrecomputedFrontend(
        _open(sources, "kitti_tracking"), detections=sources.tracking_file,
        masks=getattr(sources, masks), depth=None,
    )  # fmt: skip
    rows = detection_rows(seq)
    checked = 0
    for i in range(N):
        dets = front.detections(i)
        ids = seq.instances(i)
        assert ids is not None
        r = rows.for_frame(i)
        for k in range(len(dets)):
            j = int(np.argmin(np.abs(r.bbox - dets.boxes[k]).sum(axis=1)))
            mask = dets.masks[k]
            want = (ids % 1000 == r.track_id[j]) & (ids // 1000 > 0) & (ids != 10000)
            if not mask.any():
                continue
            # every pixel of the mask is its object's, and only the box crop took any away
            assert np.all(want[mask])
            x0, y0, x1, y1 = np.floor(dets.boxes[k]).astype(int) + [0, 0, 1, 1]
            assert mask.sum() == want[y0:y1, x0:x1].sum()
            checked += 1
    assert checked >= 2 * N


NETWORK_SETS = [
    ",".join(c) for k in (1, 2, 3) for c in itertools.combinations(("maskrcnn", "dd3d", "bts"), k)
]


@pytest.fixture(scope="module")
def weights(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Random-weight checkpoints of the three networks, saved as their loaders read them."""
    torch = pytest.importorskip("torch")
    from motslam.nets.bts import BTS
    from motslam.nets.dd3d import DD3D
    from motslam.nets.maskrcnn import MaskRCNN

    torch.set_num_threads(1)
    folder = tmp_path_factory.mktemp("weights")
    torch.manual_seed(0)
    MaskRCNN(random_init=True).save(folder / "maskrcnn_r50_fpn.pth")
    torch.save({"model": DD3D(random_init=True).state_dict()}, folder / "dd3d_dla34_kitti.pth")
    bts = BTS(random_init=True).model.state_dict()
    bts_file = folder / "bts_densenet161_kitti.pth"
    torch.save({"model": {"module." + k: v for k, v in bts.items()}}, bts_file)
    return folder


@pytest.mark.slow
@pytest.mark.parametrize("networks", NETWORK_SETS)
def test_neural_with_any_subset_of_the_networks(
    sources: Sources, weights: Path, networks: str, tmp_path: Path
) -> None:
    info = _run(sources, "sequence", tmp_path / "n", "--frontend", "neural", "--weights",
                str(weights), "--networks", networks, "--end", str(N))  # fmt: skip
    assert info["frontend"] == "neural"
    assert info["mode"] == ("motslam" if "bts" in networks else "mono")
    assert info["lenient"]["skipped_frames"] == []


@pytest.mark.slow
@pytest.mark.parametrize("name", [s for s in SOURCES if s != "sequence"])
def test_neural_on_every_source(sources: Sources, weights: Path, name: str, tmp_path: Path) -> None:
    info = _run(sources, name, tmp_path / "n", "--frontend", "neural", "--weights", str(weights))
    assert info["frontend"] == "neural" and info["mode"] == "motslam"
