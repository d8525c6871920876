"""The C++ SORT tracker against an independent SORT written here with filterpy and scipy.

The reference follows abewley's sort.py (KalmanBoxTracker, associate_detections_to_trackers,
Sort.update) line by line, with the two documented differences of motslam's tracker (the
assignment always runs, without sort.py's one-to-one shortcut; new tracks are made in increasing
detection index) and its two options (class-aware gating, persistent confirmation). On the same
detection streams, synthetic and the real RRC detections of KITTI tracking, every frame's tracks
must agree: ids, labels, matched detections, counters, confirmation and boxes to 1e-6.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from filterpy.kalman import KalmanFilter
from scipy.optimize import linear_sum_assignment

import motslam.data as md
from motslam import _core

SHARED_DATA = Path(
    os.environ.get(
        "MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[2].parent / "shared" / "data"
    )
)
TRACKING = SHARED_DATA / "kitti_tracking_train"

FloatArray = npt.NDArray[np.float64]


def _iou_batch(a: FloatArray, b: FloatArray) -> FloatArray:
    """sort.py's iou_batch: (N, M) IoU of boxes a (N, 4) and b (M, 4)."""
    a = a[:, None, :]
    b = b[None, :, :]
    w = np.maximum(0.0, np.minimum(a[..., 2], b[..., 2]) - np.maximum(a[..., 0], b[..., 0]))
    h = np.maximum(0.0, np.minimum(a[..., 3], b[..., 3]) - np.maximum(a[..., 1], b[..., 1]))
    wh = w * h
    union = (
        (a[..., 2] - a[..., 0]) * (a[..., 3] - a[..., 1])
        + (b[..., 2] - b[..., 0]) * (b[..., 3] - b[..., 1])
        - wh
    )
    return np.where(union > 0, wh / np.where(union > 0, union, 1.0), 0.0)


def _box_to_z(box: FloatArray) -> FloatArray:
    w = box[2] - box[0]
    h = box[3] - box[1]
    return np.array([box[0] + w / 2.0, box[1] + h / 2.0, w * h, w / h]).reshape(4, 1)


def _x_to_box(x: FloatArray) -> FloatArray:
    w = np.sqrt(x[2, 0] * x[3, 0])
    h = x[2, 0] / w
    return np.array([x[0, 0] - w / 2.0, x[1, 0] - h / 2.0, x[0, 0] + w / 2.0, x[1, 0] + h / 2.0])


class RefTrack:
    """sort.py's KalmanBoxTracker on filterpy's KalmanFilter."""

    def __init__(self, box: FloatArray, label: int, score: float, track_id: int, det: int):
        kf = KalmanFilter(dim_x=7, dim_z=4)
        kf.F = np.eye(7)
        kf.F[0, 4] = kf.F[1, 5] = kf.F[2, 6] = 1.0  # constant velocity of u, v, s; r constant
        kf.H = np.eye(4, 7)
        kf.R[2:, 2:] *= 10.0
        kf.P[4:, 4:] *= 1000.0
        kf.P *= 10.0
        kf.Q[-1, -1] *= 0.01
        kf.Q[4:, 4:] *= 0.01
        kf.x[:4] = _box_to_z(box)
        self.kf = kf
        self.track_id = track_id
        self.label = label
        self.score = score
        self.detection_index = det
        self.hits = 0
        self.hit_streak = 0
        self.age = 0
        self.time_since_update = 0
        self.confirmed = False

    def predict(self) -> FloatArray:
        if self.kf.x[6, 0] + self.kf.x[2, 0] <= 0:
            self.kf.x[6] *= 0.0
        self.kf.predict()
        self.age += 1
        if self.time_since_update > 0:
            self.hit_streak = 0
        self.time_since_update += 1
        self.detection_index = -1
        return _x_to_box(self.kf.x)

    def update(self, box: FloatArray, score: float, det: int) -> None:
        self.time_since_update = 0
        self.hits += 1
        self.hit_streak += 1
        self.score = score
        self.detection_index = det
        self.kf.update(_box_to_z(box))

    @property
    def box(self) -> FloatArray:
        return _x_to_box(self.kf.x)


@dataclass
class RefSort:
    """sort.py's Sort.update (see the module docstring for the differences)."""

    max_age: int
    min_hits: int
    iou_threshold: float
    class_aware: bool
    persistent: bool
    high_score: float = 0.0  # ByteTrack's split: lower detections only extend tracks

    def __post_init__(self) -> None:
        self.tracks: list[RefTrack] = []
        self.frame_count = 0
        self.next_id = 1
        self.reported: list[int] = []  # ids sort.py itself would return this frame

    def tracks_of_detection(self, d: int) -> int:
        return sum(t.time_since_update == 0 and t.detection_index == d for t in self.tracks)

    def _associate(
        self,
        boxes: FloatArray,
        scores: FloatArray,
        labels: npt.NDArray[np.int64],
        dets: list[int],
        free: list[int],
    ) -> list[int]:
        """Hungarian + gate of detections ``dets`` and tracks ``free``; the tracks left."""
        if not dets or not free:
            return free
        trks = np.array([self.tracks[k].box for k in free]).reshape(-1, 4)
        iou = _iou_batch(boxes[dets], trks)
        if self.class_aware:
            same = labels[dets][:, None] == np.array([self.tracks[k].label for k in free])[None]
            iou = np.where(same, iou, 0.0)
        rows, cols = linear_sum_assignment(-iou)
        taken = set()
        for i, j in zip(rows, cols, strict=True):
            if iou[i, j] < self.iou_threshold:
                continue
            d = dets[i]
            self.tracks[free[j]].update(boxes[d], float(scores[d]), int(d))
            taken.add(free[j])
        return [k for k in free if k not in taken]

    def update(self, boxes: FloatArray, scores: FloatArray, labels: npt.NDArray[np.int64]) -> None:
        self.frame_count += 1
        predicted = [t.predict() for t in self.tracks]
        keep = [i for i, p in enumerate(predicted) if np.all(np.isfinite(p))]
        self.tracks = [self.tracks[i] for i in keep]
        high = [d for d in range(len(boxes)) if scores[d] >= self.high_score]
        low = [d for d in range(len(boxes)) if scores[d] < self.high_score]
        free = self._associate(boxes, scores, labels, high, list(range(len(self.tracks))))
        self._associate(boxes, scores, labels, low, free)
        unmatched = {d for d in high if self.tracks_of_detection(d) == 0}
        for d in sorted(unmatched):
            self.tracks.append(
                RefTrack(boxes[d], int(labels[d]), float(scores[d]), self.next_id, d)
            )
            self.next_id += 1
        self.reported = []
        for t in self.tracks:
            rule = t.hit_streak >= self.min_hits or self.frame_count <= self.min_hits
            if t.time_since_update < 1 and rule:  # sort.py's output condition
                self.reported.append(t.track_id)
            t.confirmed = rule or (self.persistent and t.confirmed)
        self.tracks = [t for t in self.tracks if t.time_since_update <= self.max_age]


def _compare(
    stream: list[tuple[FloatArray, FloatArray, npt.NDArray[np.int64]]],
    config: dict[str, Any],
) -> dict[str, int]:
    """Run both trackers over a stream; assert they agree frame by frame. Returns counts."""
    settings = {k: v for k, v in config.items() if k != "high_score"}
    cpp = _core.SortTracker(_core.SortConfig(**settings), float(config.get("high_score", 0.0)))
    ref = RefSort(
        max_age=int(config["max_age"]),
        min_hits=int(config["min_hits"]),
        iou_threshold=float(config["iou_threshold"]),
        class_aware=bool(config["class_aware"]),
        persistent=bool(config["persistent_confirmation"]),
        high_score=float(config.get("high_score", 0.0)),
    )
    counts = {"frames": 0, "matches": 0, "births": 0, "max_tracks": 0}
    for f, (boxes, scores, labels) in enumerate(stream):
        out = cpp.update(boxes, scores, labels)
        ref.update(boxes, scores, labels)
        got = [
            (t.track_id, t.label, t.detection_index, t.hits, t.hit_streak, t.age)
            + (t.time_since_update, t.confirmed)
            for t in out
        ]
        want = [
            (t.track_id, t.label, t.detection_index, t.hits, t.hit_streak, t.age)
            + (t.time_since_update, t.confirmed)
            for t in ref.tracks
        ]
        assert got == want, f"frame {f}"
        for a, b in zip(out, ref.tracks, strict=True):
            np.testing.assert_allclose(a.box, b.box, rtol=0, atol=1e-6, err_msg=f"frame {f}")
            assert a.score == b.score
        if not config["persistent_confirmation"]:
            # sort.py's own output = confirmed tracks matched or born in this frame
            assert [t.track_id for t in out if t.confirmed and t.time_since_update == 0] == sorted(
                ref.reported
            )
        counts["frames"] += 1
        counts["matches"] += sum(t.time_since_update == 0 and t.hits > 0 for t in out)
        counts["max_tracks"] = max(counts["max_tracks"], len(out))
    counts["births"] = ref.next_id - 1
    return counts


def _synthetic_stream(
    seed: int, frames: int = 120
) -> list[tuple[FloatArray, FloatArray, npt.NDArray[np.int64]]]:
    """Boxes moving at constant velocity with pixel noise, misses in runs, crossings, births
    and deaths, false positives, two classes."""
    rng = np.random.default_rng(seed)
    objs: list[dict[str, Any]] = []
    for _ in range(14):
        start = int(rng.integers(0, frames - 10))
        objs.append(
            {
                "start": start,
                "end": min(frames, start + int(rng.integers(10, 80))),
                "c": rng.uniform([100, 100], [1100, 300]),
                "v": rng.normal(0, 6, 2),
                "wh": rng.uniform([30, 25], [150, 110]),
                "dwh": rng.normal(0, 0.01, 2),
                "label": int(rng.integers(1, 3)),
                "miss": 0,
            }
        )
    # Two objects that cross head-on mid-stream.
    for x, vx, size in ((200.0, 8.0, (80.0, 60.0)), (1100.0, -8.0, (90.0, 70.0))):
        objs.append(
            {"start": 0, "end": frames, "c": np.array([x, 200.0]), "v": np.array([vx, 0.0]),
             "wh": np.array(size), "dwh": np.zeros(2), "label": 1, "miss": 0}
        )  # fmt: skip
    stream = []
    for f in range(frames):
        rows, scores, labels = [], [], []
        for o in objs:
            if not o["start"] <= f < o["end"]:
                continue
            if o["miss"] > 0:
                o["miss"] -= 1
                continue
            if rng.random() < 0.05:
                o["miss"] = int(rng.integers(0, 5))  # a run of misses
                continue
            t = f - o["start"]
            c = o["c"] + o["v"] * t + rng.normal(0, 1.5, 2)
            wh = o["wh"] * (1 + o["dwh"]) ** t * (1 + rng.normal(0, 0.03, 2))
            rows.append(np.r_[c - wh / 2, c + wh / 2])
            scores.append(rng.uniform(0.9, 1.0))
            labels.append(o["label"])
        for _ in range(rng.poisson(0.3)):  # false positives
            c = rng.uniform([0, 0], [1242, 375])
            wh = rng.uniform([20, 20], [80, 80])
            rows.append(np.r_[c - wh / 2, c + wh / 2])
            scores.append(rng.uniform(0.9, 1.0))
            labels.append(int(rng.integers(1, 3)))
        order = rng.permutation(len(rows))  # detectors list boxes in no fixed order
        stream.append(
            (
                np.array(rows, dtype=np.float64).reshape(-1, 4)[order],
                np.array(scores, dtype=np.float64)[order],
                np.array(labels, dtype=np.int64)[order],
            )
        )
    return stream


CONFIGS: list[dict[str, Any]] = [
    # sort.py's defaults
    {"iou_threshold": 0.3, "max_age": 1, "min_hits": 3, "class_aware": False,
     "persistent_confirmation": False},
    # motslam's defaults
    {k: getattr(_core.SortConfig(), k) for k in
     ("iou_threshold", "max_age", "min_hits", "class_aware", "persistent_confirmation")},
    {"iou_threshold": 0.1, "max_age": 0, "min_hits": 0, "class_aware": True,
     "persistent_confirmation": True},
    {"iou_threshold": 0.5, "max_age": 8, "min_hits": 5, "class_aware": True,
     "persistent_confirmation": False},
]  # fmt: skip


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("config", CONFIGS, ids=["sortpy", "motslam", "loose", "strict"])
def test_sort_matches_reference_on_synthetic_streams(seed: int, config: dict[str, Any]) -> None:
    counts = _compare(_synthetic_stream(seed), config)
    # the streams exercise the tracker: many matches, births beyond the first frame
    assert counts["matches"] > 300
    assert counts["births"] > 16
    assert counts["max_tracks"] >= 6


def _rrc_stream(
    seq: str, min_score: float = 0.9
) -> list[tuple[FloatArray, FloatArray, npt.NDArray[np.int64]]]:
    parts = []
    for cid, name in ((1, "Car"), (2, "Pedestrian")):
        d = md.read_rrc_detections(TRACKING / "rrc_2d_dets" / name / f"{seq}.txt", name)
        keep = d.score >= min_score
        parts.append((d.frame[keep], d.bbox[keep], d.score[keep], np.full(keep.sum(), cid)))
    frame = np.concatenate([p[0] for p in parts])
    box = np.concatenate([p[1] for p in parts])
    score = np.concatenate([p[2] for p in parts])
    label = np.concatenate([p[3] for p in parts]).astype(np.int64)
    ok = (box[:, 2] > box[:, 0]) & (box[:, 3] > box[:, 1])
    gt = md.read_tracking_labels(TRACKING / "label_02" / f"{seq}.txt")
    n_frames = int(max(gt.frame.max(), frame.max())) + 1
    return [
        (box[ok & (frame == f)], score[ok & (frame == f)], label[ok & (frame == f)])
        for f in range(n_frames)
    ]


@pytest.mark.parametrize("seq", ["0000", "0003", "0005"])
def test_sort_matches_reference_on_rrc_detections(seq: str) -> None:
    if not (TRACKING / "rrc_2d_dets").is_dir():
        pytest.skip(f"shared KITTI tracking detections not found at {TRACKING}")
    stream = _rrc_stream(seq)
    for config in CONFIGS[:2]:
        counts = _compare(stream, config)
        assert counts["frames"] == len(stream)
        assert counts["matches"] > len(stream)  # more than one matched track per frame


@pytest.mark.parametrize("seq", ["0000", "0005"])
def test_low_score_stage_matches_reference_on_rrc_detections(seq: str) -> None:
    """ByteTrack's second stage (SortConfig.high_score) on RRC's boxes from score 0.5: the
    engine agrees with the reference frame by frame, and low boxes extend tracks."""
    if not (TRACKING / "rrc_2d_dets").is_dir():
        pytest.skip(f"shared KITTI tracking detections not found at {TRACKING}")
    stream = _rrc_stream(seq, min_score=0.5)
    config = dict(CONFIGS[1], high_score=0.9)
    _compare(stream, config)
    tracker = _core.SortTracker(_core.SortConfig(**CONFIGS[1]), 0.9)
    extended = born_low = 0
    for boxes, scores, labels in stream:
        ids_before = {t.track_id for t in tracker.tracks()}
        for t in tracker.update(boxes, scores, labels):
            if t.detection_index >= 0 and scores[t.detection_index] < 0.9:
                extended += t.track_id in ids_before
                born_low += t.track_id not in ids_before
    assert born_low == 0
    assert extended > 10  # 0000: many, 0005: 17


def test_linear_assignment_matches_scipy() -> None:
    rng = np.random.default_rng(5)
    for trial in range(300):
        n, m = rng.integers(0, 12, 2)
        cost = rng.normal(size=(n, m)) if trial % 2 else rng.integers(0, 4, (n, m)).astype(float)
        rows, cols = _core.linear_assignment(cost)
        r_ref, c_ref = linear_sum_assignment(cost)
        assert rows.dtype == np.int64 and len(rows) == len(r_ref) == min(n, m)
        assert len(set(cols.tolist())) == len(cols)
        np.testing.assert_allclose(cost[rows, cols].sum(), cost[r_ref, c_ref].sum(), atol=1e-9)
        if trial % 2:  # continuous costs: the optimum is unique
            assert rows.tolist() == r_ref.tolist() and cols.tolist() == c_ref.tolist()


def test_linear_assignment_forbidden_and_errors() -> None:
    inf = np.inf
    cost = np.array([[5.0, inf], [1.0, inf], [inf, inf]])
    rows, cols = _core.linear_assignment(cost)
    assert rows.tolist() == [1] and cols.tolist() == [0]
    # where scipy finds a complete assignment avoiding inf, the same optimum
    rng = np.random.default_rng(9)
    for _ in range(100):
        c = rng.uniform(0, 1, (6, 8))
        c[rng.uniform(size=c.shape) < 0.3] = inf
        try:
            r_ref, c_ref = linear_sum_assignment(c)
        except ValueError:  # infeasible for scipy: motslam returns fewer pairs
            assert len(_core.linear_assignment(c)[0]) < 6
            continue
        rows, cols = _core.linear_assignment(c)
        assert len(rows) == 6
        np.testing.assert_allclose(c[rows, cols].sum(), c[r_ref, c_ref].sum(), atol=1e-12)
    with pytest.raises(ValueError, match="cost"):
        _core.linear_assignment(np.array([[np.nan]]))
    with pytest.raises(ValueError, match="cost"):
        _core.linear_assignment(np.array([[-inf, 0.0]]))
    with pytest.raises(ValueError, match="cost"):
        _core.linear_assignment(np.zeros(3))


def test_tracker_errors_name_the_argument_and_leave_state() -> None:
    t = _core.SortTracker(_core.SortConfig(min_hits=0))
    t.update(np.array([[0.0, 0, 10, 10]]), np.array([0.9]), np.array([1]))
    bad = [
        ((np.zeros((1, 3)), np.zeros(1), np.ones(1, np.int64)), "boxes"),
        ((np.array([[0.0, 0, np.nan, 10]]), np.zeros(1), np.ones(1, np.int64)), "boxes"),
        ((np.array([[5.0, 0, 5, 10]]), np.zeros(1), np.ones(1, np.int64)), "boxes"),
        ((np.array([[0.0, 0, 10, 10]]), np.zeros(2), np.ones(1, np.int64)), "scores"),
        ((np.array([[0.0, 0, 10, 10]]), np.array([np.inf]), np.ones(1, np.int64)), "scores"),
        ((np.array([[0.0, 0, 10, 10]]), np.zeros(1), np.ones(1)), "labels"),
        ((np.array([[0.0, 0, 10, 10]]), np.zeros(1), np.ones(2, np.int64)), "labels"),
    ]
    for args, name in bad:
        with pytest.raises(ValueError, match=name):
            t.update(*args)
    assert t.frame_count == 1 and [x.age for x in t.tracks()] == [0]
    # empty frames are fine, also as plain lists
    assert len(t.update(np.zeros((0, 4)), np.zeros(0), np.zeros(0, np.int64))) == 1
    assert len(t.update([], [], [])) == 1
    with pytest.raises(ValueError, match="max_age"):
        _core.SortConfig(max_age=-1)
    with pytest.raises(ValueError, match="iou_threshold"):
        _core.SortConfig(iou_threshold=2.0)
