"""Fuzzing the multi-object tracking entry points of motslam._core: linear_assignment,
SortConfig / SortTracker.update, detection_track_ids, label_keypoints(_in_boxes).

Property: a clean result or ValueError / TypeError, never a crash or another exception.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from test_fuzz_arrays import (
    FLOAT_DTYPES,
    FUZZ,
    arrays,
    finite_or_special,
    fuzz_summary,  # noqa: F401  (the case count)
    mostly,
    outcome,
    scalars,
)

from motslam import _core


@st.composite
def costs(draw: st.DrawFn) -> Any:
    """Cost matrices: random with +inf (forbidden) / NaN / -inf / huge entries, or anything."""
    if draw(st.integers(0, 2)) == 0:
        return draw(arrays((-1, -1), FLOAT_DTYPES))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    cost = rng.uniform(0, 1, (draw(st.integers(0, 8)), draw(st.integers(0, 8))))
    if cost.size:
        holes = rng.random(cost.shape) < draw(st.sampled_from([0.0, 0.3, 1.0]))
        cost[holes] = draw(st.sampled_from([np.inf, np.inf, np.nan, -np.inf, 1e308]))
    return cost


@FUZZ
@given(cost=costs())
def test_linear_assignment(cost: Any) -> None:
    out = outcome("linear_assignment", lambda: _core.linear_assignment(cost))
    if out is None:
        return
    rows, cols = (np.asarray(a) for a in out)
    c = np.asarray(cost, dtype=np.float64)
    assert rows.shape == cols.shape and len(set(rows.tolist())) == len(rows)
    assert len(set(cols.tolist())) == len(cols)
    if len(rows):
        assert np.all(np.isfinite(c[rows, cols])), "a forbidden (+inf) pair was assigned"


@st.composite
def frame_boxes(draw: st.DrawFn) -> tuple[Any, Any, Any]:
    """One frame's boxes, scores, labels: plausible ones, some fields hostile."""
    n = draw(st.integers(0, 6))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    x = rng.uniform(0, 100, n)
    y = rng.uniform(0, 50, n)
    boxes: Any = np.c_[x, y, x + rng.uniform(1, 30, n), y + rng.uniform(1, 30, n)]
    scores: Any = rng.uniform(0, 1, n)
    labels: Any = rng.integers(1, 3, n)
    if n and draw(st.booleans()):
        boxes[rng.integers(n), rng.integers(4)] = draw(finite_or_special())
    which = draw(st.sampled_from(["none", "none", "boxes", "scores", "labels"]))
    if which == "boxes":
        boxes = draw(arrays((n, 4)))
    elif which == "scores":
        scores = draw(arrays((n,)))
    elif which == "labels":
        labels = draw(arrays((n,)))
    return boxes, scores, labels


@FUZZ
@given(
    iou=mostly(0.3, scalars()),
    max_age=mostly(2, st.integers(-3, 5)),
    min_hits=mostly(1, st.integers(-3, 5)),
    frames=st.lists(frame_boxes(), min_size=1, max_size=5),
    num_detections=mostly(-1, st.integers(-(2**40), 2**40)),
)
def test_sort_tracker(
    iou: Any,
    max_age: int,
    min_hits: int,
    frames: list[tuple[Any, Any, Any]],
    num_detections: int,
) -> None:
    config = outcome("SortConfig(...)", lambda: _core.SortConfig(iou, max_age, min_hits))
    if config is None:
        config = _core.SortConfig()
    tracker = _core.SortTracker(config)
    for boxes, scores, labels in frames:
        tracks = outcome("SortTracker.update", lambda: tracker.update(boxes, scores, labels))  # noqa: B023
        if tracks is None:
            continue
        for t in tracks:
            assert np.asarray(t.box).shape == (4,)
        n = len(boxes) if num_detections == -1 and hasattr(boxes, "__len__") else num_detections
        if abs(n) < 10**6:  # a huge count only costs memory
            ids = outcome("detection_track_ids", lambda: _core.detection_track_ids(tracks, n))  # noqa: B023
            if ids is not None:
                assert np.asarray(ids).shape == (n,)


H, W = 12, 16


@FUZZ
@given(
    n=st.integers(0, 20),
    k=st.integers(0, 4),
    seed=st.integers(0, 2**32 - 1),
    wild=st.sampled_from(["none", "keypoint", "map", "ids", "shape"]),
    value=finite_or_special(),
    margin=mostly(1, st.one_of(st.integers(-5, 40), st.integers(-(2**40), 2**40))),
    margin_f=mostly(1.5, scalars()),
    hostile=st.one_of(st.none(), arrays((-1, 2))),
)
def test_label_keypoints(
    n: int,
    k: int,
    seed: int,
    wild: str,
    value: float,
    margin: int,
    margin_f: Any,
    hostile: Any,
) -> None:
    rng = np.random.default_rng(seed)
    keypoints: Any = np.c_[rng.uniform(-2, W + 2, n), rng.uniform(-2, H + 2, n)]
    instance_map: Any = rng.integers(0, k + 1, (H, W)).astype(np.int32)
    ids: Any = rng.choice([-1, 1, 2, 7], k)
    boxes: Any = np.c_[rng.uniform(0, W, k), rng.uniform(0, H, k), rng.uniform(0, W, k)]
    boxes = np.c_[boxes, rng.uniform(0, H, k)]
    if wild == "keypoint" and n:
        keypoints[rng.integers(n), rng.integers(2)] = value
    elif wild == "map":
        instance_map[rng.integers(H), rng.integers(W)] = rng.choice([k + 1, -1, 2**31 - 1])
    elif wild == "ids" and k:
        ids[rng.integers(k)] = rng.choice([0, -5, 2**31 - 1])
    elif wild == "shape":
        keypoints = hostile
    if margin > 10**3:  # a disc of that radius only costs time
        margin = 10**3
    out = outcome(
        "label_keypoints",
        lambda: _core.label_keypoints(keypoints, instance_map, ids, margin),
    )
    if out is not None:
        assert np.asarray(out).shape == (np.asarray(keypoints).shape[0],)
    out = outcome(
        "label_keypoints_in_boxes",
        lambda: _core.label_keypoints_in_boxes(keypoints, boxes, ids, margin_f),
    )
    if out is not None:
        assert np.asarray(out).shape == (np.asarray(keypoints).shape[0],)
