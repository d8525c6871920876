"""Fuzzing the ORB extractor, the descriptor matchers and the pose optimiser.

Property: a clean result or ValueError / TypeError, never a crash or another exception.
Images are small (up to 48 x 64, tiny and empty ones included: pyramid levels smaller than
the FAST border are the interesting case); sizes that would only cost time (millions of
features) are not drawn.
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
    crash_fixed,
    finite_or_special,
    fuzz_summary,  # noqa: F401  (the case count)
    mostly,
    outcome,
    scalars,
)

from motslam import _core


@st.composite
def images(draw: st.DrawFn) -> Any:
    """uint8 noise / flat / checker images of a random small size, or anything else."""
    if draw(st.integers(0, 3)) == 0:
        return draw(arrays((-1, -1, 3), [np.uint8], max_side=12))
    h, w = draw(st.integers(0, 48)), draw(st.integers(0, 64))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kind = draw(st.sampled_from(["noise", "flat", "checker"]))
    if kind == "noise":
        image = rng.integers(0, 256, size=(h, w), dtype=np.uint8)
    elif kind == "flat":
        image = np.full((h, w), draw(st.integers(0, 255)), np.uint8)
    else:
        yy, xx = np.mgrid[0:h, 0:w]
        image = (((yy // 4 + xx // 4) % 2) * 255).astype(np.uint8)
    if draw(st.booleans()):
        image = np.repeat(image[..., None], 3, axis=2)
    if draw(st.booleans()) and w > 1:
        image = np.repeat(image, 2, axis=1)[:, ::2]  # not contiguous
    return image


@FUZZ
@given(
    n_features=mostly(300, st.integers(-5, 3000)),
    scale_factor=mostly(1.2, st.one_of(finite_or_special(), st.floats(0.5, 4.0))),
    n_levels=mostly(4, st.integers(-2, 24)),
    ini_fast=mostly(20, st.integers(-5, 300)),
    min_fast=mostly(7, st.integers(-5, 300)),
)
def test_orb_extractor_settings(
    n_features: int, scale_factor: float, n_levels: int, ini_fast: int, min_fast: int
) -> None:
    orb = outcome(
        "OrbExtractor(...)",
        lambda: _core.OrbExtractor(n_features, scale_factor, n_levels, ini_fast, min_fast),
    )
    if orb is None:
        return
    assert orb.n_features >= 1 and orb.scale_factor > 1 and orb.n_levels >= 1
    image = np.random.default_rng(0).integers(0, 256, size=(40, 56), dtype=np.uint8)
    feats = outcome("OrbExtractor.extract (settings)", lambda: orb.extract(image))
    assert feats is not None
    assert len(feats) <= n_features
    kp = np.asarray(feats.keypoints)
    assert np.all((kp >= -0.5) & (kp <= [56, 40])), "a keypoint outside the image"


ORB = _core.OrbExtractor(n_features=200, n_levels=4)


@FUZZ
@given(image=images(), mask=st.one_of(st.none(), arrays((-1, -1), [np.uint8, np.bool_])))
def test_orb_extract(image: Any, mask: Any) -> None:
    if isinstance(mask, np.ndarray) and isinstance(image, np.ndarray) and image.ndim >= 2:
        if mask.ndim == 2 and mask.size and mask.shape != image.shape[:2]:
            mask = np.resize(mask, image.shape[:2])  # often the right size
    feats = outcome("OrbExtractor.extract", lambda: ORB.extract(image, mask))
    if feats is None:
        return
    n = len(feats)
    assert np.asarray(feats.keypoints).shape == (n, 2)
    assert np.asarray(feats.descriptors).shape == (n, 32)
    kp = np.asarray(feats.keypoints)
    h, w = np.asarray(image).shape[:2]
    assert np.all((kp >= -0.5) & (kp <= [w, h])), "a keypoint outside the image"


@st.composite
def descriptors(draw: st.DrawFn) -> Any:
    """Valid (N, 32) uint8 descriptors 2/3 of the time (N up to 40), else anything."""
    if draw(st.integers(0, 2)) == 0:
        return draw(arrays((-1, 32), [np.uint8]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    out = rng.integers(0, 256, size=(draw(st.integers(0, 40)), 32), dtype=np.uint8)
    return out[::-1] if draw(st.booleans()) else out


def _angles(data: st.DataObject, descriptors: Any, choice: int) -> Any:
    """None (choice 0), anything (1), or degrees of each descriptor with NaN / inf / huge."""
    if choice == 0:
        return None
    if choice == 1 or not isinstance(descriptors, np.ndarray) or descriptors.ndim < 1:
        return data.draw(arrays((-1,), FLOAT_DTYPES))
    draw = data.draw
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    out = rng.uniform(-10.0, 370.0, len(descriptors))
    if len(out) and draw(st.booleans()):
        out[rng.integers(len(out))] = draw(finite_or_special())
    return out


# Regression (fixed): match_descriptors segfaulted on a non-finite or huge angle in its
# rotation histogram (filter_by_rotation). Run in a child: a crash would kill this interpreter.
ROTATION_CRASH = """
import numpy as np
from motslam import _core
d = np.random.default_rng(0).integers(0, 256, (10, 32), dtype=np.uint8)
angles = np.zeros(10)
angles[3] = np.nan
try:
    _core.match_descriptors(d, d, angles, np.zeros(10))
except ValueError:
    pass
"""


def test_rotation_histogram_crash_stays_fixed() -> None:
    assert crash_fixed(ROTATION_CRASH)


@FUZZ
@given(
    a=descriptors(),
    b=descriptors(),
    data=st.data(),
    max_distance=mostly(50, st.one_of(st.integers(-(2**40), 2**40), scalars())),
    ratio=mostly(0.8, scalars()),
)
def test_matchers(a: Any, b: Any, data: st.DataObject, max_distance: Any, ratio: Any) -> None:
    choice = data.draw(st.sampled_from([0, 0, 2, 2, 1]))  # both None, both degrees, any
    angles1 = _angles(data, a, choice)
    angles2 = _angles(data, b, data.draw(st.sampled_from([choice, choice, choice, 0, 1])))
    d = outcome("hamming_distance", lambda: _core.hamming_distance(a, b))
    if d is not None:
        d = np.asarray(d)
        assert d.shape == (np.asarray(a).shape[0], np.asarray(b).shape[0])
        assert np.all((d >= 0) & (d <= 256))
    m = outcome(
        "match_descriptors",
        lambda: _core.match_descriptors(a, b, angles1, angles2, max_distance, ratio),
    )
    if m is not None:
        m = np.asarray(m)
        assert m.ndim == 2 and m.shape[1] == 3
        if len(m):
            assert np.all(m[:, 0] < np.asarray(a).shape[0]) and np.all(m[:, 1] < len(b))
            assert np.all(m >= 0)


CAMERA = _core.PinholeCamera(50.0, 50.0, 16.0, 12.0, 32, 24)


@FUZZ
@given(
    n=st.integers(0, 30),
    seed=st.integers(0, 2**32 - 1),
    corrupt=st.sampled_from(["none", "uv", "points", "weights", "shape"]),
    bad=finite_or_special(),
    passes=mostly(4, st.integers(-3, 12)),
    iterations=mostly(10, st.integers(-3, 50)),
    chi2=mostly(5.991, scalars()),
    huber=mostly(2.45, scalars()),
    robust=mostly(3, st.integers(-3, 12)),
    min_inliers=mostly(10, st.integers(-3, 100)),
    octave=mostly(2, st.integers(-(2**40), 2**40)),
)
def test_optimize_pose(
    n: int,
    seed: int,
    corrupt: str,
    bad: float,
    passes: int,
    iterations: int,
    chi2: Any,
    huber: Any,
    robust: int,
    min_inliers: int,
    octave: int,
) -> None:
    rng = np.random.default_rng(seed)
    points = np.c_[rng.uniform(-2, 2, (n, 2)), rng.uniform(2, 10, n)]
    uv = np.asarray(CAMERA.project(points)) + rng.normal(0, 1, (n, 2))
    weights = np.ones(n)
    if n and corrupt == "uv":
        uv[rng.integers(n)] = bad
    elif n and corrupt == "points":
        points[rng.integers(n), rng.integers(3)] = bad
    elif corrupt == "weights":
        weights = rng.choice([bad, -1.0, 0.0, 1.0], n)
    elif corrupt == "shape":
        uv = uv[: max(n - 1, 0)]
    T = _core.SE3.exp(rng.normal(0, 0.1, 6))
    result = outcome(
        "optimize_pose",
        lambda: _core.optimize_pose(
            CAMERA,
            T,
            uv,
            points,
            weights,
            passes=passes,
            iterations_per_pass=iterations,
            chi2_threshold=chi2,
            huber_delta=huber,
            robust_passes=robust,
            min_inliers=min_inliers,
        ),
    )
    if result is not None:
        assert np.asarray(result.inliers).shape == (n,)
        if result.success:
            assert np.all(np.isfinite(np.asarray(result.T_cw.matrix())))
    outcome("octave_inv_sigma2", lambda: _core.octave_inv_sigma2(octave, huber))
