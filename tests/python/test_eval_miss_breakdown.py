"""miss_breakdown: each cause of a miss on a frame written by hand, and the ignore rules."""

from __future__ import annotations

import numpy as np

from motslam.data import TrackingLabels
from motslam.eval.miss_breakdown import FrameTrace, MissBreakdown, height_buckets, miss_breakdown

CAR, PED = 1, 2


def _box(x: float, h: float = 50.0) -> list[float]:
    return [x, 100.0, x + 2 * h, 100.0 + h]


def _gt(n: int, occluded: list[int] | None = None, small: int | None = None) -> TrackingLabels:
    boxes = [_box(150.0 * k, 20.0 if k == small else 50.0) for k in range(n)]
    return TrackingLabels(
        frame=np.zeros(n, int),
        track_id=np.arange(1, n + 1),
        type="Car",
        truncated=0.0,
        occluded=np.asarray(occluded if occluded else [0] * n),
        alpha=0.0,
        bbox=np.asarray(boxes),
        dims=np.tile([1.5, 1.6, 4.0], (n, 1)),
        location=np.tile([0.0, 1.6, 20.0], (n, 1)),
        ry=0.0,
        score=1.0,
    )


def test_each_cause_once() -> None:
    """Objects 0..6: matched; no detection; under the score filter; another class;
    an unconfirmed track; a detection no track took; a reported box far off."""
    gt = _gt(7, small=1)
    b = [_box(150.0 * k) for k in range(7)]
    # detections: 0 (object 0), 1 (object 2, low), 2 (object 3, pedestrian), 3 (object 4),
    # 4 (object 5), 5 (object 6)
    trace = FrameTrace(
        boxes=np.asarray([b[0], b[2], b[3], b[4], b[5], b[6]]),
        scores=np.asarray([0.95, 0.5, 0.95, 0.95, 0.95, 0.95]),
        labels=np.asarray([CAR, CAR, PED, CAR, CAR, CAR]),
        object_detection=[0, 3, 5],
        object_confirmed=[True, False, True],
        reported=np.asarray([b[0], [b[6][0] + 60.0, *b[6][1:]]]),
    )
    out = miss_breakdown(gt, {0: trace}, CAR)
    assert (out.counted, out.matched) == (7, 1)
    assert dict(out.causes) == {
        "no detection": 1,
        "score filter": 1,
        "class": 1,
        "unconfirmed": 1,
        "not reported": 1,
        "box": 1,
    }
    # object 1 is 20 px high: the first bucket; the others 50 px: the last
    assert out.by_height[("no detection", height_buckets()[0])] == 1
    assert out.by_height[("box", height_buckets()[-1])] == 1
    table = out.table()
    assert "| score filter | 1 | 16.7% |" in table


def test_ignored_objects_and_pooling() -> None:
    """Occlusion level 3 is not counted; a higher score threshold moves a miss to the filter."""
    gt = _gt(2, occluded=[0, 3])
    trace = FrameTrace(
        boxes=np.asarray([_box(0.0)]),
        scores=np.asarray([0.85]),
        labels=np.asarray([CAR]),
    )
    low = miss_breakdown(gt, {0: trace}, CAR, min_score=0.8)
    high = miss_breakdown(gt, {0: trace}, CAR, min_score=0.9)
    assert low.counted == 1 and dict(low.causes) == {"not reported": 1}
    assert dict(high.causes) == {"score filter": 1}
    pooled = MissBreakdown()
    pooled.add(low)
    pooled.add(high)
    assert pooled.counted == 2 and sum(pooled.causes.values()) == 2
