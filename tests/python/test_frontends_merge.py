"""Score filtering and 2D/3D merging of detections, on hand-made cases with exact outcomes."""

from __future__ import annotations

import numpy as np
import pytest
from net_outputs import Det3, Inst

from motslam._core import PinholeCamera
from motslam.frontends.merge import MergeConfig, match_by_iou, merge_detections, projected_boxes

W, H = 320, 96
CAMERA = PinholeCamera(100.0, 100.0, 160.0, 48.0, W, H)
# a 2 m cube 10 m ahead, bottom 1 m below the camera: corners x, y in [-1, 1], z in [9, 11];
# its projection spans 160 +- 100/9 by 48 +- 100/9 (the near face)
CUBE = np.array([0.0, 1.0, 10.0, 2.0, 2.0, 2.0, 0.0])
CUBE_2D = np.array([160 - 100 / 9, 48 - 100 / 9, 160 + 100 / 9, 48 + 100 / 9])
# the same cube 2 m to the right: x in [1, 3] -> u in [160 + 100/11, 160 + 300/9]
RIGHT = np.array([2.0, 1.0, 10.0, 2.0, 2.0, 2.0, 0.0])
RIGHT_2D = np.array([160 + 100 / 11, 48 - 100 / 9, 160 + 300 / 9, 48 + 100 / 9])


def _masks(boxes: np.ndarray) -> np.ndarray:
    m = np.zeros((len(boxes), H, W), dtype=bool)
    for k, (x1, y1, x2, y2) in enumerate(np.round(boxes).astype(int)):
        m[k, y1:y2, x1:x2] = True
    return m


def _shift_to_iou(box: np.ndarray, iou: float) -> np.ndarray:
    """The box moved right so that its IoU with itself is ``iou``: (w-d)/(w+d) = iou."""
    w = box[2] - box[0]
    d = w * (1 - iou) / (1 + iou)
    return box + np.array([d, 0, d, 0])


def test_projected_boxes_of_hand_made_cubes() -> None:
    got = projected_boxes(np.stack([CUBE, RIGHT, np.full(7, np.nan)]), CAMERA)
    np.testing.assert_allclose(got[0], CUBE_2D, atol=1e-9)
    np.testing.assert_allclose(got[1], RIGHT_2D, atol=1e-9)
    assert np.all(np.isnan(got[2]))
    behind = CUBE.copy()
    behind[2] = -10.0
    assert np.all(np.isnan(projected_boxes(behind[None], CAMERA)[0]))


def test_merge_scores_iou_and_nan_rows() -> None:
    boxes = np.stack(
        [
            _shift_to_iou(RIGHT_2D, 0.75),  # 0: overlaps RIGHT only at 0.75 -> no 3D box
            CUBE_2D + 0.5,  # 1: IoU with CUBE > 0.9 -> merged
            CUBE_2D,  # 2: score 0.85 -> dropped
        ]
    )
    inst = Inst(boxes, np.array([0.93, 0.97, 0.85]), np.array([1, 1, 2]), _masks(boxes))
    d3 = Det3(
        np.stack([RIGHT, CUBE, CUBE]),
        np.array([0.95, 0.92, 0.5]),  # the third is below 0.9
        np.array([1, 4, 1]),
    )
    out = merge_detections(inst, d3, CAMERA)
    assert len(out) == 2
    np.testing.assert_array_equal(out.scores, [0.97, 0.93])  # descending score
    np.testing.assert_array_equal(out.boxes, boxes[[1, 0]])
    np.testing.assert_array_equal(out.labels, [1, 1])  # the 2D detector's class
    assert out.labels.dtype == np.int32
    np.testing.assert_array_equal(out.masks, inst.masks[[1, 0]])
    np.testing.assert_array_equal(out.boxes3d[0], CUBE)
    assert np.all(np.isnan(out.boxes3d[1]))

    # with a looser IoU threshold detection 0 takes RIGHT's box
    out = merge_detections(inst, d3, CAMERA, MergeConfig(iou_threshold=0.7))
    np.testing.assert_array_equal(out.boxes3d, np.stack([CUBE, RIGHT]))
    # 3D threshold of its own: the 0.5 cube becomes eligible, yet one-to-one keeps one CUBE
    out = merge_detections(inst, d3, CAMERA, MergeConfig(score_threshold_3d=0.4))
    np.testing.assert_array_equal(out.boxes3d[0], CUBE)
    # score threshold lowered: detection 2 is kept and takes the other cube (IoU 1)
    out = merge_detections(
        inst, d3, CAMERA, MergeConfig(score_threshold=0.8, score_threshold_3d=0.4)
    )
    np.testing.assert_array_equal(out.scores, [0.97, 0.93, 0.85])
    np.testing.assert_array_equal(out.boxes3d[[0, 2]], np.stack([CUBE, CUBE]))
    assert np.all(np.isnan(out.boxes3d[1]))


def test_iou_threshold_is_strict() -> None:
    box = _shift_to_iou(CUBE_2D, 0.8)
    inst = Inst(box[None], np.array([0.95]), np.array([1]), _masks(box[None]))
    d3 = Det3(CUBE[None], np.array([0.95]), np.array([1]))
    out = merge_detections(inst, d3, CAMERA, MergeConfig(iou_threshold=0.8 + 1e-9))
    assert np.all(np.isnan(out.boxes3d))
    out = merge_detections(inst, d3, CAMERA, MergeConfig(iou_threshold=0.8 - 1e-9))
    np.testing.assert_array_equal(out.boxes3d[0], CUBE)


def test_hungarian_and_greedy_matching() -> None:
    iou = np.array([[0.90, 0.85], [0.88, 0.00]])
    assert match_by_iou(iou, 0.8, "greedy") == [(0, 0)]
    assert match_by_iou(iou, 0.8, "hungarian") == [(0, 1), (1, 0)]
    assert match_by_iou(iou, 0.89, "hungarian") == [(0, 0)]
    assert match_by_iou(np.zeros((0, 3)), 0.8) == []
    # ties in greedy: lower row, then lower column
    assert match_by_iou(np.array([[0.9, 0.9], [0.9, 0.9]]), 0.8, "greedy") == [(0, 0), (1, 1)]
    with pytest.raises(ValueError, match="method"):
        MergeConfig(method="best")


def test_unmatched_3d_kept_on_request_and_3d_only() -> None:
    boxes = CUBE_2D[None]
    inst = Inst(boxes, np.array([0.95]), np.array([1]), _masks(boxes))
    d3 = Det3(np.stack([CUBE, RIGHT]), np.array([0.91, 0.96]), np.array([1, 5]))
    out = merge_detections(inst, d3, CAMERA, MergeConfig(keep_unmatched_3d=True))
    assert len(out) == 2
    np.testing.assert_allclose(out.boxes[1], RIGHT_2D, atol=1e-9)
    np.testing.assert_array_equal(out.scores, [0.95, 0.96])
    np.testing.assert_array_equal(out.labels, [1, 5])
    assert out.masks.shape == (2, H, W) and not out.masks[1].any()
    np.testing.assert_array_equal(out.boxes3d, np.stack([CUBE, RIGHT]))

    only3d = merge_detections(None, d3, CAMERA)
    np.testing.assert_array_equal(only3d.scores, [0.96, 0.91])
    np.testing.assert_allclose(only3d.boxes, np.stack([RIGHT_2D, CUBE_2D]), atol=1e-9)
    np.testing.assert_array_equal(only3d.boxes3d, np.stack([RIGHT, CUBE]))
    assert only3d.masks.size == 0

    only2d = merge_detections(inst, None, CAMERA)
    assert len(only2d) == 1 and np.all(np.isnan(only2d.boxes3d))
    empty = merge_detections(None, None, CAMERA)
    assert len(empty) == 0 and empty.boxes3d.shape == (0, 7)


def test_mask_size_must_match_camera() -> None:
    inst = Inst(CUBE_2D[None], np.array([0.95]), np.array([1]), np.zeros((1, 10, 10), bool))
    with pytest.raises(ValueError, match="masks"):
        merge_detections(inst, None, CAMERA)
