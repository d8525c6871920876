"""box3d_breakdown: the 3D boxes of 2D-matched rows, on a frame written by hand."""

from __future__ import annotations

import numpy as np
import pytest

from motslam.data import TrackingLabels
from motslam.eval.box3d_breakdown import (
    Box3dBreakdown,
    ReportedBoxes,
    box3d_breakdown,
    range_buckets,
)

DIMS = [1.5, 1.6, 4.0]  # h w l
NAN7 = [np.nan] * 7


def _gt() -> TrackingLabels:
    """Car 0 at 20 m, car 1 at about 45 m, car 2 at 30 m but occluded (not counted)."""
    return TrackingLabels(
        frame=np.zeros(3, int),
        track_id=np.arange(1, 4),
        type="Car",
        truncated=0.0,
        occluded=np.asarray([0, 1, 3]),
        alpha=0.0,
        bbox=np.asarray([[100.0, 100, 200, 150], [400, 100, 450, 130], [700, 100, 760, 140]]),
        dims=np.tile(DIMS, (3, 1)),
        location=np.asarray([[0.0, 1.6, 20.0], [5.0, 1.6, 45.0], [-3.0, 1.6, 30.0]]),
        ry=0.0,
        score=1.0,
    )


def _box3d(location: list[float]) -> list[float]:
    return [*location, *DIMS, 0.0]


def _moved_along_ray(location: list[float], metres: float) -> list[float]:
    """The box moved `metres` along the ray from the camera to its geometric centre."""
    centre = np.asarray(location) - [0.0, DIMS[0] / 2.0, 0.0]
    return _box3d(list(np.asarray(location) + metres * centre / np.linalg.norm(centre)))


def test_rows_by_source_range_and_pass() -> None:
    gt = _gt()
    rows = ReportedBoxes(
        # car 0, car 1, car 2 (occluded: not counted), and a row on nothing
        boxes=np.asarray(
            [[101.0, 100, 201, 150], [400, 101, 450, 131], [700, 100, 760, 140], [900, 50, 990, 99]]
        ),
        boxes3d=np.asarray(
            [
                _box3d([0.0, 1.6, 20.0]),  # exact
                _moved_along_ray([5.0, 1.6, 45.0], 2.0),  # 2 m too far: across its 1.6 m width
                _box3d([-3.0, 1.6, 30.0]),
                _box3d([9.0, 1.6, 60.0]),
            ]
        ),
        raw3d=np.asarray(
            [
                _moved_along_ray([0.0, 1.6, 20.0], 3.0),
                _box3d([5.0, 1.6, 45.0]),
                NAN7,
                NAN7,
            ]
        ),
        sources=["points", "detection", "points", "detection"],
    )
    out = box3d_breakdown(gt, {0: rows})
    assert out.sources == ["points", "detection"]
    assert out.ranges == pytest.approx([20.0, np.hypot(5.0, 45.0)])
    assert out.passed == [True, False]
    assert out.raw_passed == [0.0, 1.0]
    assert out.along == pytest.approx([0.0, 2.0], abs=1e-9)
    assert out.raw_along == pytest.approx([3.0, 0.0], abs=1e-9)

    table = out.table()
    assert "| detection | 1 | 0.000 | 1.000 | 2.00 / 0.00 |" in table
    assert "| points | 1 | 1.000 | 0.000 | 0.00 / 3.00 |" in table
    assert "| all | 2 | 0.500 | 0.500 | 1.00 / 1.50 |" in table
    assert "| 20-30 | 1 |" in table and "| 40-50 | 1 |" in table and "| 0-10 |" not in table


def test_a_row_without_a_raw_box_and_pooling() -> None:
    gt = _gt()
    rows = ReportedBoxes(
        boxes=np.asarray([[100.0, 100, 200, 150]]),
        boxes3d=np.asarray([_box3d([0.0, 1.6, 20.0])]),
        raw3d=np.asarray([NAN7]),
        sources=["predicted"],
    )
    one = box3d_breakdown(gt, {0: rows})
    assert np.isnan(one.raw_passed[0]) and np.isnan(one.raw_along[0])
    assert "| predicted | 1 | 1.000 | - | 0.00 / - |" in one.table()
    pooled = Box3dBreakdown()
    pooled.add(one)
    pooled.add(one)
    assert pooled.passed == [True, True] and len(pooled.ranges) == 2
    assert range_buckets() == ["0-10", "10-20", "20-30", "30-40", "40-50", "50-60", ">= 60"]
