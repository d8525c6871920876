"""Keypoint labels (_core.label_keypoints) against scipy's binary dilation and a brute-force
nearest-mask search, and the chain SortTracker -> detection_track_ids -> labels."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest
from scipy import ndimage

from motslam import _core


def _disc(radius: int) -> npt.NDArray[np.bool_]:
    r = np.arange(-radius, radius + 1)
    return (r[:, None] ** 2 + r[None, :] ** 2) <= radius**2


def _random_map(rng: np.random.Generator, h: int, w: int, k: int) -> npt.NDArray[np.int32]:
    """k blobs (ellipses) painted in order; later ones cover earlier ones."""
    m = np.zeros((h, w), np.int32)
    yy, xx = np.mgrid[0:h, 0:w]
    for i in range(k):
        cy, cx = rng.uniform(0, h), rng.uniform(0, w)
        ay, ax = rng.uniform(2, h / 4), rng.uniform(2, w / 4)
        m[((yy - cy) / ay) ** 2 + ((xx - cx) / ax) ** 2 <= 1] = i + 1
    return m


def _brute_force(
    uv: npt.NDArray[np.float64], m: npt.NDArray[np.int32], ids: npt.NDArray[np.int64], margin: int
) -> npt.NDArray[np.int64]:
    h, w = m.shape
    ys, xs = np.nonzero(m)
    vals = m[ys, xs]
    out = np.zeros(len(uv), np.int64)
    for i, (u, v) in enumerate(uv):
        c, r = int(np.floor(u + 0.5)), int(np.floor(v + 0.5))  # lround for u, v >= -0.5
        if 0 <= r < h and 0 <= c < w and m[r, c] > 0:
            out[i] = ids[m[r, c] - 1]
            continue
        d2 = (ys - r) ** 2 + (xs - c) ** 2
        ok = d2 <= margin**2
        if ok.any():
            best = np.lexsort((vals[ok], d2[ok]))[0]  # nearest, then lower detection index
            out[i] = ids[vals[ok][best] - 1]
    return out


@pytest.mark.parametrize("margin", [0, 1, 3, 6])
def test_labels_match_brute_force_nearest_mask(margin: int) -> None:
    rng = np.random.default_rng(margin)
    for _ in range(5):
        m = _random_map(rng, 60, 90, 5)
        ids = rng.choice([-1, 3, 8, 12, 20, 41], size=5, replace=False)
        uv = rng.uniform([-5, -5], [95, 65], (400, 2))
        got = _core.label_keypoints(uv, m, ids, margin)
        assert got.dtype == np.int32
        np.testing.assert_array_equal(got, _brute_force(uv, m, ids, margin))
        assert (got == 0).any() and (got != 0).any()


@pytest.mark.parametrize("margin", [0, 2, 5])
def test_single_mask_label_is_scipy_disc_dilation(margin: int) -> None:
    rng = np.random.default_rng(10 + margin)
    m = _random_map(rng, 50, 70, 1)
    dilated = ndimage.binary_dilation(m > 0, structure=_disc(margin)) if margin else m > 0
    yy, xx = np.mgrid[0:50, 0:70]
    uv = np.stack([xx.ravel(), yy.ravel()], axis=1).astype(np.float64)
    got = _core.label_keypoints(uv, m.astype(np.uint16), np.array([7]), margin)
    np.testing.assert_array_equal(got.reshape(50, 70) == 7, dilated)
    assert set(np.unique(got)) <= {0, 7}


def test_tracker_to_labels_chain() -> None:
    """A confirmed object's keypoints carry its id; a new object's are -1; the rest 0."""
    tracker = _core.SortTracker(_core.SortConfig(min_hits=2, max_age=2))
    h, w = 100, 200
    a = np.array([20.0, 30, 60, 70])
    for f in range(6):
        boxes = a[None] + np.array([2.0 * f, 0, 2.0 * f, 0])
        if f == 5:  # a second object appears
            boxes = np.vstack([boxes, [[120.0, 20, 160, 60]]])
        tracks = tracker.update(boxes, np.full(len(boxes), 0.95), np.ones(len(boxes), np.int64))
    ids = _core.detection_track_ids(tracks, len(boxes))
    assert ids.tolist() == [1, -1]
    m = np.zeros((h, w), np.int32)
    for k, b in enumerate(boxes.astype(int)):
        m[b[1] : b[3], b[0] : b[2]] = k + 1
    uv = np.array([[40.0, 50], [140, 40], [100, 90], [29.0, 50]])  # last: 1 px left of mask 1
    assert _core.label_keypoints(uv, m, ids, 0).tolist() == [1, -1, 0, 0]
    assert _core.label_keypoints(uv, m, ids, 1).tolist() == [1, -1, 0, 1]
    in_boxes = _core.label_keypoints_in_boxes(uv, boxes, ids, 0.0)
    assert in_boxes.tolist() == [1, -1, 0, 0]


def test_label_errors_name_the_argument() -> None:
    m = np.zeros((10, 10), np.int32)
    m[2:4, 2:4] = 2
    uv = np.array([[3.0, 3.0]])
    with pytest.raises(ValueError, match="instance_map"):
        _core.label_keypoints(uv, m, np.array([5]), 0)  # value 2 but one detection
    with pytest.raises(ValueError, match="instance_map"):
        _core.label_keypoints(uv, m.astype(np.float32), np.array([5, 6]), 0)
    for dtype in (np.int32, np.int64):  # int32 is viewed in place, int64 converted
        with pytest.raises(ValueError, match="instance_map"):
            _core.label_keypoints(uv, np.where(m > 0, -3, 0).astype(dtype), np.array([5, 6]), 0)
    assert _core.label_keypoints(uv, m.T.copy().T, np.array([5, 6]), 0).tolist() == [6]
    with pytest.raises(ValueError, match="keypoints"):
        _core.label_keypoints(np.zeros((3, 3)), m, np.array([5, 6]), 0)
    with pytest.raises(ValueError, match="keypoints"):
        _core.label_keypoints(np.array([[np.nan, 1.0]]), m, np.array([5, 6]), 0)
    with pytest.raises(ValueError, match="detection_track_ids"):
        _core.label_keypoints(uv, m, np.array([5, 0]), 0)
    with pytest.raises(ValueError, match="margin_px"):
        _core.label_keypoints(uv, m, np.array([5, 6]), -1)
    with pytest.raises(ValueError, match="detection_track_ids"):
        _core.label_keypoints_in_boxes(uv, np.array([[0.0, 0, 5, 5]]), np.array([1, 2]), 0.0)
