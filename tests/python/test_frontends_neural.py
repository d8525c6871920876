"""The neural front-end: exact behaviour with fake networks, then the real random-weight ones."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

try:  # torchvision's ops library segfaults when first loaded after an EGL context exists
    import torchvision  # noqa: F401  (motslam.sim renders through EGL below)
except ImportError:
    pass

from net_outputs import Det3, Inst
from torch_fixtures import one_torch_thread  # noqa: E402, F401  (autouse)

import motslam.sim
from motslam._core import project_box3d
from motslam.data import Sequence
from motslam.frame import FrameInput
from motslam.frontends.merge import MergeConfig
from motslam.frontends.neural import WEIGHT_FILES, NeuralFrontend
from motslam.frontends.oracle import tracked_labels
from motslam.labels import CLASS_IDS
from motslam.nets.checkpoint import CheckpointError


@pytest.fixture(scope="module")
def sequence(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    root = motslam.sim.generate(
        "urban", tmp_path_factory.mktemp("neural") / "seq", frames=2, width=320, height=96
    )
    return Sequence(root)


class FakeMaskRCNN:
    """2D boxes = projections of the frame's labelled 3D boxes (score 0.95), plus one 0.5
    detection; masks = the boxes."""

    def __init__(self, seq: Sequence) -> None:
        self.seq = seq
        self.frame = 0
        self.calls: list[tuple[int, ...]] = []

    def detect(self, image: np.ndarray) -> Inst:
        self.calls.append(image.shape)
        rows = tracked_labels(self.seq.labels).for_frame(self.frame)
        boxes = np.asarray(project_box3d(rows.boxes3d, self.seq.camera)).reshape(-1, 4)
        boxes = boxes[np.all(np.isfinite(boxes), axis=1)]
        boxes = np.vstack([boxes, [[1.0, 1.0, 11.0, 11.0]]])
        scores = np.r_[np.full(len(boxes) - 1, 0.95), 0.5]
        h, w = image.shape[:2]
        masks = np.zeros((len(boxes), h, w), dtype=bool)
        for k, (x1, y1, x2, y2) in enumerate(np.round(boxes).astype(int)):
            masks[k, y1:y2, x1:x2] = True
        return Inst(boxes, scores, np.full(len(boxes), CLASS_IDS["Car"]), masks)


class FakeDD3D:
    def __init__(self, seq: Sequence) -> None:
        self.seq = seq
        self.frame = 0
        self.Ks: list[np.ndarray] = []

    def detect(self, image: np.ndarray, K: np.ndarray) -> Det3:
        self.Ks.append(K)
        rows = tracked_labels(self.seq.labels).for_frame(self.frame)
        return Det3(rows.boxes3d, np.full(len(rows), 0.92), np.full(len(rows), CLASS_IDS["Car"]))


class FakeBTS:
    def __init__(self) -> None:
        self.focals: list[float] = []

    def predict(self, image: np.ndarray, focal: float) -> np.ndarray:
        self.focals.append(focal)
        return np.full(image.shape[:2], 7.0, dtype=np.float64)


def test_fake_networks_exact_frame_inputs(sequence: Sequence) -> None:
    mask, d3, bts = FakeMaskRCNN(sequence), FakeDD3D(sequence), FakeBTS()
    front = NeuralFrontend(sequence, maskrcnn=mask, dd3d=d3, bts=bts)
    assert len(front) == 2
    frame = front[0]
    assert isinstance(frame, FrameInput)
    rows = tracked_labels(sequence.labels).for_frame(0)
    projected = np.asarray(project_box3d(rows.boxes3d, sequence.camera))
    visible = np.all(np.isfinite(projected), axis=1)
    assert visible.sum() >= 1
    dets = frame.detections
    # the 0.5 detection is dropped; every projected label box merged with its own 3D box
    assert len(dets) == visible.sum()
    np.testing.assert_array_equal(dets.scores, 0.95)
    np.testing.assert_array_equal(dets.boxes3d, rows.boxes3d[visible])
    assert dets.masks.shape == (len(dets), 96, 320)
    assert frame.depth is not None and frame.depth.dtype == np.float32
    np.testing.assert_array_equal(frame.depth, 7.0)
    assert frame.timestamp == pytest.approx(sequence.times[0])
    np.testing.assert_array_equal(frame.image, sequence.image(0))
    # each network ran once for the frame, on the RGB image, with the sequence's K / focal
    assert mask.calls == [(96, 320, 3)]
    assert len(d3.Ks) == 1
    np.testing.assert_array_equal(d3.Ks[0], sequence.K)
    assert bts.focals == [pytest.approx(sequence.K[0, 0])]
    assert len(front.timings_ms["maskrcnn"]) == 1
    # 3D scores below the 3D threshold: no 3D boxes at all
    front = NeuralFrontend(
        sequence, maskrcnn=mask, dd3d=d3, merge=MergeConfig(score_threshold_3d=0.93)
    )
    dets = front[0].detections
    assert len(dets) == visible.sum() and np.all(np.isnan(dets.boxes3d))


def test_each_network_is_optional(sequence: Sequence) -> None:
    nothing = NeuralFrontend(sequence.root)  # a path works as well
    frame = nothing[1]
    assert frame.depth is None and len(frame.detections) == 0
    d3 = FakeDD3D(sequence)
    only3d = NeuralFrontend(sequence, dd3d=d3)[0]
    rows = tracked_labels(sequence.labels).for_frame(0)
    projected = np.asarray(project_box3d(rows.boxes3d, sequence.camera))
    visible = np.all(np.isfinite(projected), axis=1)
    assert len(only3d.detections) == visible.sum()
    assert only3d.detections.masks.size == 0  # no masks without Mask R-CNN
    np.testing.assert_allclose(only3d.detections.boxes, projected[visible])
    only2d = NeuralFrontend(sequence, maskrcnn=FakeMaskRCNN(sequence))[0]
    assert np.all(np.isnan(only2d.detections.boxes3d)) and only2d.depth is None
    with pytest.raises(ValueError, match="bts"):
        NeuralFrontend(sequence, bts=object())  # type: ignore[arg-type]


def test_from_weights_names_missing_files(tmp_path: Path, sequence: Sequence) -> None:
    with pytest.raises(CheckpointError) as err:
        NeuralFrontend.from_weights(tmp_path, sequence)
    for name in WEIGHT_FILES.values():
        assert str(tmp_path / name) in str(err.value)
    (tmp_path / "maskrcnn_r50_fpn.pth").write_bytes(b"")
    with pytest.raises(CheckpointError) as err:
        NeuralFrontend.from_weights(tmp_path, sequence, networks=["maskrcnn", "bts"])
    assert str(tmp_path / "bts_densenet161_kitti.pth") in str(err.value)
    assert str(tmp_path / "maskrcnn_r50_fpn.pth") + "," not in str(err.value)
    with pytest.raises(ValueError, match="networks"):
        NeuralFrontend.from_weights(tmp_path, sequence, networks=["yolo"])


def test_from_weights_with_a_saved_random_maskrcnn(tmp_path: Path, sequence: Sequence) -> None:
    torch = pytest.importorskip("torch")
    from motslam.nets.maskrcnn import MaskRCNN

    torch.manual_seed(0)
    MaskRCNN(random_init=True).save(tmp_path / WEIGHT_FILES["maskrcnn"])
    front = NeuralFrontend.from_weights(
        tmp_path,
        sequence,
        networks=["maskrcnn"],
        merge=MergeConfig(score_threshold=0.0),
        options={"maskrcnn": {"score_threshold": 0.0, "proposals": 10, "max_detections": 3}},
    )
    assert isinstance(front.maskrcnn, MaskRCNN)
    dets = front[0].detections
    assert dets.masks.shape == (len(dets), 96, 320) and dets.masks.dtype == np.bool_
    assert np.all(np.isin(dets.labels, list(CLASS_IDS.values())))


def test_random_weight_networks_give_valid_frame_inputs(sequence: Sequence) -> None:
    pytest.importorskip("torch")
    from motslam.nets.maskrcnn import MaskRCNN

    nets: dict[str, Any] = {
        "maskrcnn": MaskRCNN(random_init=True, score_threshold=0.0, proposals=10, max_detections=3)
    }
    try:
        from motslam.nets.dd3d import DD3D

        nets["dd3d"] = DD3D(random_init=True, score_threshold=0.0)
    except ImportError:
        pass
    try:
        from motslam.nets.bts import BTS

        nets["bts"] = BTS(random_init=True)
    except ImportError:
        pass
    merge = MergeConfig(score_threshold=0.0, iou_threshold=0.0)
    front = NeuralFrontend(sequence, merge=merge, **nets)
    frame = front[0]
    dets = frame.detections
    n = len(dets)
    assert dets.boxes.shape == (n, 4) and dets.boxes3d.shape == (n, 7)
    assert dets.scores.shape == (n,) and np.all((dets.scores >= 0) & (dets.scores <= 1))
    assert dets.masks.shape == (n, 96, 320)
    if "bts" in nets:
        assert frame.depth is not None and frame.depth.shape == (96, 320)
        assert frame.depth.dtype == np.float32
        assert np.all(frame.depth > 0) and np.all(frame.depth <= 80.0)
    else:
        assert frame.depth is None
