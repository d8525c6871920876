"""``NeuralFrontend(prefetch=N)``: the same frames and steps as without prefetch, the networks
running ahead (and side by side), failures at their own frame, and no worker left behind."""

from __future__ import annotations

import json
import os
import sys
import threading
import time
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
from motslam.data import Sequence
from motslam.frame import FrameInput
from motslam.frontends.merge import MergeConfig
from motslam.frontends.neural import NeuralFrontend
from motslam.frontends.neural_pipeline import (
    NETWORK_COST,
    NICE_INCREMENT,
    FramePipeline,
    lower_priorities,
    split_threads,
)
from motslam.labels import CLASS_IDS
from motslam.loaders import SequenceLoader
from motslam.run import SKIPPED, run_loader

FRAMES = 6


@pytest.fixture(scope="module")
def sequence(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    root = motslam.sim.generate(
        "urban", tmp_path_factory.mktemp("prefetch") / "seq", frames=FRAMES, width=320, height=96
    )
    return Sequence(root)


def workers() -> list[threading.Thread]:
    """The pipeline's worker threads still alive (named ``motslam-<stage>_<n>``)."""
    return [t for t in threading.enumerate() if t.name.startswith("motslam-") and t.is_alive()]


def _first(image: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(image if image.ndim == 2 else image[:, :, 0])


class Recorder:
    """Fake networks that know each frame by its image, log when each call ran, sleep
    ``seconds`` (releasing the GIL, as torch does) and fail on the frames of ``fail``."""

    def __init__(self, seq: Sequence, seconds: float = 0.0, fail: frozenset[int] = frozenset()):
        # the networks get the RGB image: a frame is known by its first channel
        self.keys = {_first(seq.image(i)).tobytes(): i for i in range(len(seq))}
        self.seconds, self.fail = seconds, fail
        self.calls: list[tuple[str, int, float, float]] = []
        self.lock = threading.Lock()

    def _call(self, name: str, image: np.ndarray) -> int:
        start = time.perf_counter()
        i = self.keys[_first(image).tobytes()]
        time.sleep(self.seconds)
        with self.lock:
            self.calls.append((name, i, start, time.perf_counter()))
        if i in self.fail:
            raise ValueError(f"{name}: cannot run on frame {i}")
        return i

    def frames(self, name: str) -> list[int]:
        with self.lock:
            return [i for n, i, _, _ in self.calls if n == name]

    def interval(self, name: str, i: int) -> tuple[float, float]:
        with self.lock:
            return next((a, b) for n, k, a, b in self.calls if n == name and k == i)

    def nets(self) -> dict[str, Any]:
        rec = self

        class Mask:
            def detect(self, image: np.ndarray) -> Inst:
                i = rec._call("maskrcnn", image)
                box = np.array([[10.0 + i, 10.0, 60.0 + i, 50.0]])
                masks = np.zeros((1, *image.shape[:2]), bool)
                masks[0, 10:50, 10 + i : 60 + i] = True
                return Inst(box, np.array([0.9]), np.array([CLASS_IDS["Car"]]), masks)

        class Box3D:
            def detect(self, image: np.ndarray, K: np.ndarray) -> Det3:
                i = rec._call("dd3d", image)
                box = np.array([[0.5 * i, 1.5, 12.0, 1.5, 1.6, 3.9, 0.1]])
                return Det3(box, np.array([0.8]), np.array([CLASS_IDS["Car"]]))

        class Depth:
            def predict(self, image: np.ndarray, focal: float) -> np.ndarray:
                i = rec._call("bts", image)
                return np.full(image.shape[:2], 5.0 + i, np.float32)

        return {"maskrcnn": Mask(), "dd3d": Box3D(), "bts": Depth()}


def assert_same_frame(a: FrameInput, b: FrameInput) -> None:
    np.testing.assert_array_equal(a.image, b.image)
    assert (a.depth is None) == (b.depth is None)
    if a.depth is not None and b.depth is not None:
        assert a.depth.dtype == b.depth.dtype
        np.testing.assert_array_equal(a.depth, b.depth)
    for field in ("boxes", "scores", "labels", "masks", "boxes3d"):
        x, y = getattr(a.detections, field), getattr(b.detections, field)
        assert x.dtype == y.dtype and x.shape == y.shape, field
        np.testing.assert_array_equal(x, y, err_msg=field)
    assert a.timestamp == b.timestamp


# ---------------------------------------------------------------------- fake networks


def test_networks_run_ahead_by_prefetch_frames_and_side_by_side(sequence: Sequence) -> None:
    rec = Recorder(sequence, seconds=0.05)
    front = NeuralFrontend(sequence, prefetch=2, **rec.nets())
    first = front[0]
    # while the engine holds frame 0, frames 1 and 2 (and no later one) are worked on
    deadline = time.monotonic() + 30
    while set(rec.frames("bts")) != {0, 1, 2} and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)  # long enough for a fourth frame to start if the bound were wrong
    for name in ("maskrcnn", "dd3d", "bts"):
        assert rec.frames(name) == [0, 1, 2], name
    # the three networks of a frame overlap in time (each on its own thread)
    (a0, a1), (b0, b1) = rec.interval("maskrcnn", 1), rec.interval("bts", 1)
    assert a0 < b1 and b0 < a1
    np.testing.assert_array_equal(first.depth, 5.0)
    rest = [front[i] for i in range(1, FRAMES)]
    for name in ("maskrcnn", "dd3d", "bts"):
        assert rec.frames(name) == list(range(FRAMES)), name  # each frame once, in order
    sync = NeuralFrontend(sequence, prefetch=0, **Recorder(sequence).nets())
    for i, frame in enumerate([first, *rest]):
        assert_same_frame(frame, sync[i])
    assert not workers()  # the last frame handed out stops the workers
    assert len(front.timings_ms["bts"]) == FRAMES


def test_a_failing_network_fails_its_own_frame_only(sequence: Sequence) -> None:
    rec = Recorder(sequence, fail=frozenset({2}))
    front = NeuralFrontend(sequence, prefetch=2, **rec.nets())
    sync = NeuralFrontend(sequence, **Recorder(sequence, fail=frozenset({2})).nets())
    for i in range(FRAMES):
        if i == 2:
            for f in (front, sync):
                with pytest.raises(ValueError, match="bts: cannot run on frame 2"):
                    f.frame(i)
            continue
        assert_same_frame(front[i], sync[i])
    assert not workers()


def test_random_access_and_jumps_give_the_same_frames(sequence: Sequence) -> None:
    rec = Recorder(sequence)
    front = NeuralFrontend(sequence, prefetch=2, **rec.nets())
    sync = NeuralFrontend(sequence, **Recorder(sequence).nets())
    for i in (3, 1, 1, 2, 4, 0, 5):  # back (restart), same (cached), ahead within / beyond
        assert_same_frame(front[i], sync[i])
    front.close()
    assert not workers()


def test_workers_are_joined_however_the_frames_stop(sequence: Sequence, tmp_path: Path) -> None:
    rec = Recorder(sequence, seconds=0.02)
    front = NeuralFrontend(sequence, prefetch=2, **rec.nets())
    for _ in front:  # an iteration not exhausted
        assert workers()
        break
    assert not workers()
    with pytest.raises(RuntimeError, match="in the loop"):
        for _ in front:
            raise RuntimeError("in the loop")
    assert not workers()
    with front:
        front[2]  # (frame 0 is the cached last one)
        assert workers()
    assert not workers()

    def interrupt(i: int, *_: Any) -> None:
        if i == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):  # Ctrl-C during a run
        run_loader(front, tmp_path / "o", progress=False, evaluate=False, on_step=interrupt)
    assert not workers()
    # a run over part of the frames stops its workers as well
    run_loader(front, tmp_path / "o2", end=3, progress=False, evaluate=False)
    assert not workers()


def test_an_unreadable_image_is_skipped_at_its_frame(sequence: Sequence, tmp_path: Path) -> None:
    broken = tmp_path / "seq"
    motslam.sim.generate("urban", broken, frames=FRAMES, width=320, height=96)
    seq = Sequence(broken)
    nets = Recorder(seq).nets()
    (broken / "image_02" / seq.frame_name(3)).write_bytes(b"\x89PNG\r\n\x1a\n not a picture")
    runs = {}
    for prefetch in (0, 2):
        front = NeuralFrontend(SequenceLoader(broken), prefetch=prefetch, **nets)
        out = tmp_path / f"p{prefetch}"
        run_loader(front, out, progress=False, evaluate=False)
        runs[prefetch] = out
        assert not workers()
    states = (runs[2] / "states.txt").read_text()
    assert states == (runs[0] / "states.txt").read_text()
    assert f"3 {SKIPPED}" in states.splitlines()
    info = json.loads((runs[2] / "run.json").read_text())
    assert [s["frame"] for s in info["lenient"]["skipped_frames"]] == [3]
    for name in ("trajectory.txt", "tracks.txt"):
        assert (runs[2] / name).read_text() == (runs[0] / name).read_text()


def test_pipeline_raises_the_readers_failure_to_every_stage() -> None:
    def read(i: int) -> int:
        if i == 1:
            raise ValueError("image: frame 1 unreadable")
        return i

    pipe = FramePipeline(read, {"a": lambda x: 10 * x, "b": lambda x: -x}, 0, 4, prefetch=1)
    assert pipe.get(0) == {"a": 0, "b": 0}
    with pytest.raises(ValueError, match="frame 1 unreadable"):
        pipe.get(1)
    assert pipe.get(2) == {"a": 20, "b": -2}
    assert not pipe.accepts(1) and not pipe.accepts(5) and pipe.accepts(3)
    with pytest.raises(ValueError, match="pipeline is at frame 3, got 0"):
        pipe.get(0)
    pipe.close()
    assert not any(t.is_alive() for t in pipe.threads)
    with pytest.raises(ValueError, match="prefetch"):
        FramePipeline(read, {}, 0, 4, prefetch=0)


def test_options_are_checked(sequence: Sequence) -> None:
    nets = Recorder(sequence).nets()
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="prefetch"):
            NeuralFrontend(sequence, prefetch=bad, **nets)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="threads"):
        NeuralFrontend(sequence, prefetch=2, threads={"yolo": 2}, **nets)
    with pytest.raises(ValueError, match="threads"):
        NeuralFrontend(sequence, prefetch=2, threads=0, **nets)
    front = NeuralFrontend(sequence, prefetch=2, threads={"bts": 3}, **nets)
    assert front.threads == {"maskrcnn": 1, "dd3d": 1, "bts": 3}


def test_split_threads_follows_the_measured_costs() -> None:
    names = ["maskrcnn", "dd3d", "bts"]
    for total in (4, 8, 16, 64):
        split = split_threads(names, total)
        assert sum(split.values()) == total and min(split.values()) >= 1
        # each network's share of the threads within one thread of its share of the cost
        whole = sum(NETWORK_COST[n] for n in names)
        for n in names:
            assert abs(split[n] - total * NETWORK_COST[n] / whole) <= 1.0, (total, split)
    # No more cores than networks: each network may use them all while the others wait.
    assert split_threads(names, 3) == {n: 3 for n in names}
    assert split_threads(names, 2) == {n: 2 for n in names}
    assert split_threads(["maskrcnn", "bts"], 2) == {"maskrcnn": 2, "bts": 2}
    assert split_threads(["bts"], 1) == {"bts": 1}
    assert split_threads(["dd3d"], 6) == {"dd3d": 6}
    assert split_threads([], 4) == {}
    with pytest.raises(ValueError, match="threads"):
        split_threads(names, 0)


@pytest.mark.skipif(sys.platform != "linux", reason="per-thread nice values are Linux's")
def test_workers_off_the_critical_path_run_at_a_lower_priority(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def priority(_: int) -> tuple[int, int]:
        tid = threading.get_native_id()
        return tid, os.getpriority(os.PRIO_PROCESS, tid)

    base = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    pipe = FramePipeline(
        lambda i: i, {"a": priority, "b": priority}, 0, 2, prefetch=1, nice={"a": 3}
    )
    out = pipe.get(0)
    pipe.close()
    assert out["a"][1] == min(base + 3, 19) and out["b"][1] == base
    assert threading.get_native_id() not in (out["a"][0], out["b"][0])
    assert os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) == base  # caller untouched
    names = ["maskrcnn", "dd3d", "bts"]
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    assert lower_priorities(names, {n: 1 for n in names}) == {
        "maskrcnn": NICE_INCREMENT,
        "dd3d": NICE_INCREMENT,
    }  # BTS, the costliest, keeps its priority
    monkeypatch.setattr(os, "cpu_count", lambda: 16)
    assert lower_priorities(names, split_threads(names, 15)) == {}  # a core each: no need
    assert lower_priorities(names, split_threads(names, 16)) != {}  # the engine's core short


# ---------------------------------------------------------------------- real networks


@pytest.fixture(scope="module")
def random_nets() -> dict[str, Any]:
    torch = pytest.importorskip("torch")
    from motslam.nets.bts import BTS
    from motslam.nets.coco_kitti import COCO_CAR
    from motslam.nets.dd3d import DD3D
    from motslam.nets.maskrcnn import MaskRCNN

    torch.manual_seed(0)
    mask = MaskRCNN(random_init=True, score_threshold=0.0, proposals=10, max_detections=3)
    # Random weights call every box COCO class 32, which KITTI drops: steer the classifier to
    # "car" (and keep the boxes near their proposals) so that masks reach the merge.
    predictor = mask.roi_heads.box_predictor
    with torch.no_grad():
        predictor.cls_score.weight.mul_(0.01)
        predictor.cls_score.bias.zero_()
        predictor.cls_score.bias[COCO_CAR] = 8.0
        predictor.bbox_pred.weight.mul_(0.01)
    return {
        "maskrcnn": mask,
        "dd3d": DD3D(random_init=True, score_threshold=0.0),
        "bts": BTS(random_init=True),
    }


def test_random_weight_networks_same_inputs_and_steps(
    sequence: Sequence, random_nets: dict[str, Any], tmp_path: Path
) -> None:
    """Random-weight Mask R-CNN, DD3D and BTS: the same FrameInputs with prefetch 0 and 2,
    and a motslam run over them steps the same (trajectory, states, tracks)."""
    merge = MergeConfig(score_threshold=0.0, iou_threshold=0.0)
    fronts = {
        p: NeuralFrontend(sequence, merge=merge, prefetch=p, threads=1, **random_nets)
        for p in (0, 2)
    }
    frames = {p: [f[i] for i in range(FRAMES)] for p, f in fronts.items()}
    assert not workers()
    assert all(len(f.detections) > 0 for f in frames[0])
    assert sum(int(f.detections.masks.sum()) for f in frames[0]) > 0
    assert all(np.isfinite(f.detections.boxes3d).all() for f in frames[0])
    for a, b in zip(frames[0], frames[2], strict=True):
        assert_same_frame(a, b)
    outs = {}
    for p, front in fronts.items():
        outs[p] = tmp_path / f"p{p}"
        result = run_loader(front, outs[p], mode="motslam", progress=False, evaluate=False)
        assert len(result.states) == FRAMES
    assert not workers()
    for name in ("trajectory.txt", "states.txt", "tracks.txt", "map_points.txt"):
        assert (outs[2] / name).read_text() == (outs[0] / name).read_text(), name
    assert "ok" in (outs[0] / "states.txt").read_text()  # the engine tracked on these frames


def test_cuda_prefetch_matches_the_synchronous_run(sequence: Sequence) -> None:
    """On a GPU: the networks on ``cuda`` with prefetch give the synchronous frames (outputs
    back on the CPU). Not run where torch sees no GPU (this project's machines)."""
    torch = pytest.importorskip("torch")
    if not torch.cuda.is_available():
        pytest.skip("no CUDA device")
    from motslam.nets.bts import BTS
    from motslam.nets.dd3d import DD3D

    torch.manual_seed(0)
    nets = {
        "dd3d": DD3D(random_init=True, score_threshold=0.0, device="cuda"),
        "bts": BTS(random_init=True, device="cuda"),
    }
    merge = MergeConfig(score_threshold=0.0, iou_threshold=0.0)
    fronts = [
        NeuralFrontend(sequence, merge=merge, prefetch=p, device="cuda", **nets) for p in (0, 2)
    ]
    for i in range(FRAMES):
        a, b = fronts[0][i], fronts[1][i]
        assert isinstance(b.depth, np.ndarray) and len(b.detections) == len(a.detections)
        np.testing.assert_allclose(b.depth, a.depth, rtol=1e-4)
        np.testing.assert_allclose(b.detections.boxes3d, a.detections.boxes3d, rtol=1e-4)
    assert not workers()


def test_device_moves_every_network(sequence: Sequence) -> None:
    """``device`` moves the three networks (BTS included, which is not a torch module); the
    meta device stands in for a GPU, which no machine of this project has."""
    torch = pytest.importorskip("torch")
    from motslam.nets.bts import BTS
    from motslam.nets.dd3d import DD3D
    from motslam.nets.maskrcnn import MaskRCNN

    nets = {
        "maskrcnn": MaskRCNN(random_init=True),
        "dd3d": DD3D(random_init=True),
        "bts": BTS(random_init=True),
    }
    front = NeuralFrontend(sequence, device="meta", prefetch=2, **nets)
    for name, net in nets.items():
        devices = {p.device.type for p in net.parameters()}
        assert devices == {"meta"}, name
    assert front.bts is nets["bts"] and nets["bts"].device == torch.device("meta")
