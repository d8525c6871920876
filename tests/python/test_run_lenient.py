"""A run never dies on one bad detection: the lenient layer before the strict ``System.step``.

A hypothesis property drives ``motslam run`` (:func:`motslam.run.run_loader`) over detection
streams with random defects added to exact ground-truth detections: NaN rows, flipped boxes,
boxes outside the image, masks outside their boxes, empty masks, masks and depth maps of the
wrong size, 3D boxes of zero size, and unreadable image files. Every run completes, the
trajectory has no gap, and the drop counts equal the defects injected.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import motslam.sim
from motslam.data import read_tum_trajectory
from motslam.frame import Detections
from motslam.frontends import OracleFrontend, RawDetections, repair_detections
from motslam.frontends.base import Frontend
from motslam.frontends.noise import OracleNoise
from motslam.loaders import SequenceLoader
from motslam.run import constant_velocity_pose, run_loader
from motslam.system import Config, System

N, W, H = 6, 320, 96

#: Each defect and the drop it must be counted as.
DEFECTS = {
    "nan_row": "box_not_finite",
    "flipped_box": "box_empty",
    "box_outside_image": "box_outside_image",
    "mask_outside_box": "mask_outside_box",
    "empty_mask": "mask_empty",
    "mask_wrong_size": "mask_wrong_size",
    "box3d_zero_size": "box3d_non_positive_size",
    "depth_wrong_size": "depth_wrong_size",
}


@pytest.fixture(scope="module")
def seq_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return motslam.sim.generate(
        "urban", tmp_path_factory.mktemp("lenient") / "seq", frames=N, width=W, height=H, seed=5
    )


class CorruptImages(SequenceLoader):
    """A sequence whose frames in ``bad`` read an unreadable image file instead."""

    def __init__(self, root: Path, bad: set[int], corrupt: Path) -> None:
        super().__init__(root)
        self.bad, self.corrupt = bad, corrupt

    def image(self, i: int) -> np.ndarray:
        if self._index(i) in self.bad:
            from motslam.data import read_image

            return read_image(self.corrupt)
        return super().image(i)


class Defective(Frontend):
    """Exact oracle detections with the planned defects added, one extra row (or a bad depth
    map) per defect."""

    def __init__(self, inner: OracleFrontend, plan: list[list[str]]) -> None:
        super().__init__(inner.source)
        self.inner, self.plan = inner, plan

    def depth(self, i: int) -> np.ndarray | None:
        if "depth_wrong_size" in self.plan[i]:
            return np.ones((H + 1, W), np.float32)
        return self.inner.depth(i)

    def raw_detections(self, i: int) -> RawDetections:
        raw = self.inner.raw_detections(i)
        boxes = list(np.asarray(raw.boxes))
        scores = list(np.asarray(raw.scores))
        labels = list(np.asarray(raw.labels))
        masks = list(raw.masks) if raw.masks is not None else [None] * len(boxes)
        boxes3d = list(np.asarray(raw.boxes3d))
        good = np.array([10.0, 10.0, 60.0, 50.0])
        for defect in self.plan[i]:
            box, mask, box3d = good.copy(), np.zeros((H, W), bool), np.full(7, np.nan)
            mask[20:40, 20:40] = True
            if defect == "nan_row":
                box[1] = np.nan
            elif defect == "flipped_box":
                box = box[[2, 1, 0, 3]]
            elif defect == "box_outside_image":
                box = np.array([W + 5.0, 10.0, W + 40.0, 50.0])
            elif defect == "mask_outside_box":
                mask[:] = False
                mask[60:90, 200:300] = True
            elif defect == "empty_mask":
                mask[:] = False
            elif defect == "mask_wrong_size":
                mask = np.ones((H, W + 3), bool)
            elif defect == "box3d_zero_size":
                box3d = np.array([1.0, 1.5, 12.0, 0.0, 1.6, 3.9, 0.1])
            else:
                continue
            boxes.append(box)
            scores.append(0.97)
            labels.append(1)
            masks.append(mask)
            boxes3d.append(box3d)
        n = len(boxes)
        return RawDetections(
            np.reshape(boxes, (n, 4)), np.reshape(scores, n), np.reshape(labels, n),
            masks, np.reshape(boxes3d, (n, 7)),
        )  # fmt: skip


def test_repair_crops_clips_and_drops() -> None:
    """Exact numbers on one frame: what is repaired, what goes, what stays."""
    mask = np.zeros((H, W), bool)
    mask[10:30, 10:50] = True  # half of it right of the box [10, 30] x [10, 40]
    stray = np.zeros((H, W), bool)
    stray[80:90, 100:110] = True
    none = [np.nan] * 7
    raw = RawDetections(
        boxes=[[10, 10, 30, 40], [-5, 5, 40, 200], [np.inf, 0, 1, 1], [5, 5, 5, 9], [50, 5, 90, 9]],
        scores=[1.2, 0.5, 0.9, 0.9, 0.8],
        labels=[1, 2, 1, 1, 7],
        masks=[mask, stray, None, None, None],
        boxes3d=[[0, 1, 10, 1.5, 1.6, 3.9, 0], [0, 1, 10, -1, 1, 1, 0], none, none, none],
    )
    dets, report = repair_detections(raw, W, H)
    assert isinstance(dets, Detections) and len(dets) == 2
    np.testing.assert_array_equal(dets.boxes, [[10, 10, 30, 40], [0, 5, 40, H]])
    np.testing.assert_array_equal(dets.scores, [1.0, 0.5])
    assert dets.masks[0].sum() == 20 * 20 and not dets.masks[0][:, 30:].any()
    assert not dets.masks[1].any()  # its pixels all lay outside its box
    assert np.isnan(dets.boxes3d[1]).all() and np.isfinite(dets.boxes3d[0]).all()
    assert {k: v for k, v in report.dropped.items() if v} == {
        "box_not_finite": 1, "box_empty": 1, "label_unknown": 1,
        "mask_outside_box": 1, "box3d_non_positive_size": 1,
    }  # fmt: skip
    assert {k: v for k, v in report.repaired.items() if v} == {
        "box_clipped": 1, "mask_cropped": 1, "score_clipped": 1,
    }  # fmt: skip
    # the repaired frame passes the strict step
    system = System(Config(camera=motslam.PinholeCamera(300, 300, W / 2, H / 2, W, H)))
    frame = motslam.FrameInput(np.zeros((H, W, 3), np.uint8), detections=dets, timestamp=0.0)
    system.step(frame)


def test_constant_velocity_prediction() -> None:
    times = np.array([0.0, 0.1])
    poses = np.tile(np.eye(4), (2, 1, 1))
    poses[1, :3, 3] = [0.0, 0.0, 1.0]
    pred = constant_velocity_pose(times, poses, 0.3)
    assert pred is not None
    np.testing.assert_allclose(pred[:3, 3], [0.0, 0.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(constant_velocity_pose(times[:1], poses[:1], 0.2), np.eye(4))
    assert constant_velocity_pose(times, poses, -1.0) is None


plans = st.lists(
    st.lists(st.sampled_from([*DEFECTS, "corrupt_image"]), max_size=3), min_size=N, max_size=N
)


@settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(plan=plans)
def test_runs_complete_without_gaps_and_count_every_defect(
    seq_dir: Path, tmp_path_factory: pytest.TempPathFactory, plan: list[list[str]]
) -> None:
    tmp = tmp_path_factory.mktemp("run")
    corrupt = tmp / "broken.png"
    corrupt.write_bytes(b"\x89PNG\r\n\x1a\n not a picture")
    bad = {i for i, defects in enumerate(plan) if "corrupt_image" in defects and i >= 1}
    loader = CorruptImages(seq_dir, bad, corrupt)
    oracle = OracleFrontend(loader, noise=OracleNoise.off())
    clean = Defective(oracle, [[] for _ in range(N)])
    base = sum((clean.frame(i)[1].dropped for i in range(N) if i not in bad), start=_counter())
    front = Defective(oracle, plan)
    result = run_loader(front, tmp / "out", mode="motslam", progress=False, evaluate=False)

    states = (tmp / "out" / "states.txt").read_text().split()
    assert states[0::2] == [str(i) for i in range(N)]
    assert [i for i in range(N) if states[2 * i + 1] == "skipped"] == sorted(bad)
    info = json.loads((tmp / "out" / "run.json").read_text())
    assert [s["frame"] for s in info["lenient"]["skipped_frames"]] == sorted(bad)
    assert all(str(corrupt) in s["reason"] for s in info["lenient"]["skipped_frames"])

    expected = _counter()
    for i, defects in enumerate(plan):
        if i in bad:
            continue
        for d in defects:
            if d in DEFECTS and d != "depth_wrong_size":
                expected[DEFECTS[d]] += 1
        expected["depth_wrong_size"] += "depth_wrong_size" in defects  # one depth map a frame
    expected.update(base)
    dropped = {k: v for k, v in info["lenient"]["dropped"].items() if v}
    assert dropped == {k: v for k, v in expected.items() if v}

    # no gap: every frame from the first tracked one on has a pose, skipped ones predicted
    times, _ = read_tum_trajectory(tmp / "out" / "trajectory.txt")
    first = int(np.argmin(np.abs(loader.times - times[0])))
    np.testing.assert_allclose(times, loader.times[first:], atol=1e-6)
    assert len(result.T_wc) == N - first


def _counter():  # type: ignore[no-untyped-def]
    from collections import Counter

    return Counter()
