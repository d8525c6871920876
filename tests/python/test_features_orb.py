"""The bound ORB extractor: budget, spread, levels, determinism, masks and argument checks."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from motslam import _core

SHARED_DATA = Path(
    os.environ.get(
        "MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[2].parent / "shared" / "data"
    )
)
KITTI_SNIPPET = SHARED_DATA / "kitti_odom_snippets" / "seq06_f000-050" / "image_0"
# OpenCV's ORB keeps the strongest corners wherever they cluster; the quadtree spreads the
# budget over the image, which tracking needs, and costs correct matches under a warp: on frame
# 10 the bound extractor finds 0.71x (rotation) and 0.69x (scale) OpenCV's.
MATCH_RATIO_FLOOR = 0.6


def textured_image(width: int, height: int, seed: int, n_shapes: int = 2500) -> np.ndarray:
    """Blocky noise under random filled rectangles: corners at every pyramid scale."""
    rng = np.random.default_rng(seed)
    coarse = rng.integers(0, 256, (height // 8 + 1, width // 8 + 1))
    img = np.kron(coarse, np.ones((8, 8)))[:height, :width]
    for _ in range(n_shapes):
        x, y = rng.integers(0, width), rng.integers(0, height)
        w, h = rng.integers(3, 40, size=2)
        img[y : y + h, x : x + w] = rng.integers(0, 256)
    return img.astype(np.uint8)


@pytest.fixture(scope="module")
def orb() -> _core.OrbExtractor:
    """The default extractor (2000 features, 8 levels, scale 1.2, FAST 20/7)."""
    return _core.OrbExtractor()


@pytest.fixture(scope="module")
def kitti_sized() -> np.ndarray:
    """A uniformly textured 1242x375 image."""
    return textured_image(1242, 375, seed=1)


def test_defaults_and_geometric_budget(orb: _core.OrbExtractor) -> None:
    assert (orb.n_features, orb.n_levels, orb.ini_fast, orb.min_fast) == (2000, 8, 20, 7)
    assert orb.scale_factor == pytest.approx(1.2)
    budget = orb.features_per_level
    assert budget.dtype == np.int32 and budget.sum() == 2000
    # n_l = n_0 / 1.2**l with n_0 = 2000 (1 - 1/1.2) / (1 - 1.2**-8)
    n0 = 2000 * (1 - 1 / 1.2) / (1 - 1.2**-8)
    np.testing.assert_allclose(budget[:7], n0 / 1.2 ** np.arange(7), atol=0.5)
    np.testing.assert_allclose(orb.scale_factors, 1.2 ** np.arange(8))
    np.testing.assert_allclose(orb.level_sigma2, 1.44 ** np.arange(8))


def test_count_levels_and_spread(orb: _core.OrbExtractor, kitti_sized: np.ndarray) -> None:
    f = orb.extract(kitti_sized)
    n = len(f)
    assert 1900 <= n <= 2000
    assert f.keypoints.shape == (n, 2) and f.keypoints.dtype == np.float64
    assert f.octaves.dtype == np.int32 and f.angles.dtype == np.float32
    assert f.responses.dtype == np.float32 and f.sizes.dtype == np.float32
    assert f.descriptors.shape == (n, 32) and f.descriptors.dtype == np.uint8
    # Per-level counts follow the geometric budget.
    counts = np.bincount(f.octaves, minlength=8)
    assert np.all(counts <= orb.features_per_level)
    assert np.all(counts >= 0.9 * orb.features_per_level)
    # Every cell of an 8x4 grid is occupied, none holds more than 3x its share.
    col = np.minimum((f.keypoints[:, 0] * 8 / 1242).astype(int), 7)
    row = np.minimum((f.keypoints[:, 1] * 4 / 375).astype(int), 3)
    cells = np.bincount(row * 8 + col, minlength=32)
    assert np.all(cells > 0)
    assert cells.max() < 3 * n / 32
    # Attributes: sizes follow the level, angles in range, keypoints inside the image.
    np.testing.assert_allclose(f.sizes, 31 * 1.2 ** f.octaves.astype(np.float64), rtol=1e-5)
    assert np.all((f.angles >= 0) & (f.angles < 360))
    assert np.all(f.keypoints >= 19) and np.all(f.keypoints[:, 0] < 1242 - 19)


def test_deterministic_and_thread_safe(orb: _core.OrbExtractor) -> None:
    img = textured_image(640, 240, seed=2)
    ref = orb.extract(img)
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(orb.extract, [img, img.copy(), img, img.copy()]))
    for r in results:
        np.testing.assert_array_equal(r.keypoints, ref.keypoints)
        np.testing.assert_array_equal(r.angles, ref.angles)
        np.testing.assert_array_equal(r.descriptors, ref.descriptors)


def test_rgb_and_non_contiguous_input(orb: _core.OrbExtractor) -> None:
    grey = textured_image(400, 200, seed=3)
    rgb = np.repeat(grey[:, :, None], 3, axis=2)
    a, b = orb.extract(grey), orb.extract(rgb)
    np.testing.assert_array_equal(a.descriptors, b.descriptors)
    wide = np.zeros((200, 800), np.uint8)
    wide[:, ::2] = grey
    c = orb.extract(wide[:, ::2])  # a strided view is copied, not misread
    np.testing.assert_array_equal(a.keypoints, c.keypoints)


def test_mask_moves_the_budget(orb: _core.OrbExtractor, kitti_sized: np.ndarray) -> None:
    mask = np.ones(kitti_sized.shape, bool)
    mask[:, :621] = False
    f = orb.extract(kitti_sized, mask=mask)
    assert len(f) >= 1800
    assert np.all(np.floor(f.keypoints[:, 0] + 0.5) >= 621)  # the pixel it rounds to
    g = orb.extract(kitti_sized, mask=mask.astype(np.uint8) * 255)
    np.testing.assert_array_equal(f.keypoints, g.keypoints)


def test_fallback_threshold_in_low_contrast_cells() -> None:
    img = textured_image(800, 300, seed=5).astype(np.float64)
    img[:, 400:] = 120 + img[:, 400:] * (16 / 255)  # right half within 16 grey levels
    img = np.rint(img).astype(np.uint8)

    def right(f: _core.OrbFeatures) -> np.ndarray:
        return (f.keypoints[:, 0] >= 420) & (f.octaves == 0)

    with_fallback = _core.OrbExtractor().extract(img)
    without = _core.OrbExtractor(min_fast=20).extract(img)
    assert right(without).sum() == 0
    assert right(with_fallback).sum() > 20
    assert with_fallback.responses[right(with_fallback)].max() < 20


def test_flat_and_tiny_images(orb: _core.OrbExtractor) -> None:
    for img in (np.full((200, 300), 90, np.uint8), np.zeros((30, 30), np.uint8)):
        f = orb.extract(img)
        assert len(f) == 0 and f.descriptors.shape == (0, 32) and f.keypoints.shape == (0, 2)


@pytest.mark.parametrize(
    ("image", "message"),
    [
        (np.zeros((50, 50), np.float32), "image: .*dtype float32"),
        (np.zeros((50, 50, 4), np.uint8), r"image: .*shape \(50, 50, 4\)"),
        (np.zeros((0, 50), np.uint8), "image: .*shape"),
        ([[1, 2], [3, 4]], "image: .*type list"),
    ],
)
def test_bad_image(orb: _core.OrbExtractor, image: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        orb.extract(image)  # type: ignore[arg-type]


def test_bad_mask_and_settings(orb: _core.OrbExtractor) -> None:
    img = np.zeros((60, 80), np.uint8)
    with pytest.raises(ValueError, match=r"mask: .*\(60, 80\)"):
        orb.extract(img, mask=np.ones((60, 81), bool))
    with pytest.raises(ValueError, match="mask: .*dtype float64"):
        orb.extract(img, mask=np.ones((60, 80)))
    for kwargs, name in [
        ({"n_features": 0}, "n_features"),
        ({"scale_factor": 1.0}, "scale_factor"),
        ({"n_levels": 0}, "n_levels"),
        ({"ini_fast": 300}, "ini_fast"),
        ({"min_fast": 25}, "min_fast"),
    ]:
        with pytest.raises(ValueError, match=name):
            _core.OrbExtractor(**kwargs)  # type: ignore[arg-type]


def test_real_kitti_frame(orb: _core.OrbExtractor) -> None:
    if not KITTI_SNIPPET.is_dir():
        pytest.skip(f"shared KITTI snippet not found at {KITTI_SNIPPET}")
    from motslam.data import read_image

    f0 = orb.extract(read_image(KITTI_SNIPPET / "000000.png"))
    f1 = orb.extract(read_image(KITTI_SNIPPET / "000001.png"))
    assert len(f0) >= 1950 and len(f1) >= 1950
    m = _core.match_descriptors(f0.descriptors, f1.descriptors, f0.angles, f1.angles)
    # Consecutive frames of a forward drive: many matches, mostly small image motion.
    assert len(m) > 300
    motion = np.linalg.norm(f1.keypoints[m[:, 1]] - f0.keypoints[m[:, 0]], axis=1)
    assert np.median(motion) < 20.0


def _correct_matches(
    pts0: np.ndarray, d0: np.ndarray, pts1: np.ndarray, d1: np.ndarray, inv: np.ndarray
) -> tuple[int, float]:
    """Cross-checked brute-force matches (Hamming <= 50) of image 1 against image 0 whose
    partner lies within 2.5 px of the true position (inv maps image 1 to image 0); their
    count and their share of the matches."""
    import cv2

    m = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(d0, d1)
    pairs = np.asarray([(x.queryIdx, x.trainIdx) for x in m if x.distance <= 50]).reshape(-1, 2)
    true = pts1[pairs[:, 1]] @ inv[:, :2].T + inv[:, 2]
    ok = np.linalg.norm(true - pts0[pairs[:, 0]], axis=1) < 2.5
    return int(ok.sum()), float(ok.mean())


@pytest.mark.parametrize(("angle", "scale"), [(10.0, 1.0), (0.0, 0.8)])
def test_matches_under_a_known_warp_as_well_as_opencv(
    orb: _core.OrbExtractor, angle: float, scale: float
) -> None:
    """A real KITTI frame against itself rotated or downscaled about its centre: the bound
    extractor finds about as many correct matches as OpenCV's ORB with the same budget."""
    if not KITTI_SNIPPET.is_dir():
        pytest.skip(f"shared KITTI snippet not found at {KITTI_SNIPPET}")
    import cv2

    from motslam.data import read_image

    img = read_image(KITTI_SNIPPET / "000010.png")
    h, w = img.shape
    A = cv2.getRotationMatrix2D((0.5 * (w - 1), 0.5 * (h - 1)), angle, scale)
    inv = cv2.invertAffineTransform(A)
    warped = cv2.warpAffine(img, A, (w, h))
    a, b = orb.extract(img), orb.extract(warped)
    ours = _correct_matches(a.keypoints, a.descriptors, b.keypoints, b.descriptors, inv)
    cv_orb = cv2.ORB_create(nfeatures=2000)
    k0, e0 = cv_orb.detectAndCompute(img, None)
    k1, e1 = cv_orb.detectAndCompute(warped, None)
    theirs = _correct_matches(
        np.asarray([k.pt for k in k0]), e0, np.asarray([k.pt for k in k1]), e1, inv
    )
    assert ours[0] >= MATCH_RATIO_FLOOR * theirs[0], (ours, theirs)
    assert ours[1] >= theirs[1] - 0.05, (ours, theirs)
