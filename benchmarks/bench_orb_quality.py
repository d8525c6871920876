"""Feature quality of the bound ORB extractor against OpenCV's ORB, on real KITTI frames.

Usage:
    .venv/bin/python benchmarks/bench_orb_quality.py [--frames 20] [--seq DIR]

``DIR`` is a KITTI odometry folder with ``image_0/``, ``calib.txt`` and ``poses.txt`` (default:
the shared snippet of sequence 06). Both extractors get 2000 features; OpenCV's is
``cv2.ORB_create(nfeatures=2000)``. Prints, averaged over the frames:

- per level, the keypoint count of motslam's extractor;
- under known warps of each frame (a rotation and a downscaling about the centre, so the true
  position of every pixel is known): repeatability (the share of the warped image's keypoints
  with a keypoint of the original within 2.5 px of their true position, among those whose true
  position lies inside the original) and the correct cross-checked brute-force matches
  (Hamming <= 50, true position within 2.5 px) and their share of all matches;
- between consecutive frames: cross-checked brute-force matches and the share consistent with
  the ground-truth relative pose (symmetric epipolar distance under 1.5 px).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from motslam import _core
from motslam.data import read_image

SHARED_DATA = Path(
    os.environ.get(
        "MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[1].parent / "shared" / "data"
    )
)
SNIPPET = SHARED_DATA / "kitti_odom_snippets" / "seq06_f000-050"

Array = npt.NDArray[np.float64]
Features = tuple[Array, npt.NDArray[np.uint8]]


def motslam_features(orb: _core.OrbExtractor, img: npt.NDArray[np.uint8]) -> Features:
    """Level-0 keypoint positions and descriptors of the bound extractor."""
    f = orb.extract(img)
    return np.asarray(f.keypoints, np.float64), np.asarray(f.descriptors, np.uint8)


def opencv_features(orb: cv2.ORB, img: npt.NDArray[np.uint8]) -> Features:
    """The same from OpenCV's ORB."""
    kps, desc = orb.detectAndCompute(img, None)
    pts = np.asarray([k.pt for k in kps], np.float64).reshape(-1, 2)
    return pts, np.asarray(desc if desc is not None else np.zeros((0, 32)), np.uint8)


def cross_matches(d0: npt.NDArray[np.uint8], d1: npt.NDArray[np.uint8]) -> npt.NDArray[np.intp]:
    """Cross-checked brute-force Hamming matches with distance <= 50, as (i0, i1) rows."""
    m = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(d0, d1)
    return np.asarray([(x.queryIdx, x.trainIdx) for x in m if x.distance <= 50], np.intp).reshape(
        -1, 2
    )


def warp_scores(a: Features, b: Features, inv: Array, size: tuple[int, int]) -> Array:
    """Repeatability, correct matches and match precision of b (the warped image) against a;
    ``inv`` maps b's pixels to a's (2x3 affine)."""
    w, h = size
    true = b[0] @ inv[:, :2].T + inv[:, 2]
    inside = (true[:, 0] >= 0) & (true[:, 0] < w) & (true[:, 1] >= 0) & (true[:, 1] < h)
    dist = np.linalg.norm(true[inside, None, :] - a[0][None, :, :], axis=2)
    repeat = float(np.mean(dist.min(axis=1) < 2.5)) if inside.any() else 0.0
    m = cross_matches(a[1], b[1])
    ok = np.linalg.norm(true[m[:, 1]] - a[0][m[:, 0]], axis=1) < 2.5
    return np.array([repeat, ok.sum(), ok.mean() if len(m) else 0.0])


def epipolar_scores(a: Features, b: Features, F: Array) -> Array:
    """Matches between two frames and the share within 1.5 px of the true epipolar lines."""
    m = cross_matches(a[1], b[1])
    x0 = np.c_[a[0][m[:, 0]], np.ones(len(m))]
    x1 = np.c_[b[0][m[:, 1]], np.ones(len(m))]
    l1, l0 = x0 @ F.T, x1 @ F  # lines in image 1 and in image 0
    r = np.abs(np.sum(x1 * l1, axis=1))
    d = 0.5 * (r / np.hypot(l1[:, 0], l1[:, 1]) + r / np.hypot(l0[:, 0], l0[:, 1]))
    return np.array([len(m), np.mean(d < 1.5) if len(m) else 0.0])


def fundamental(K: Array, T_w0: Array, T_w1: Array) -> Array:
    """F with x1^T F x0 = 0 from two camera-to-world poses."""
    T_10 = np.linalg.inv(T_w1) @ T_w0
    R, t = T_10[:3, :3], T_10[:3, 3]
    tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    Ki = np.linalg.inv(K)
    return np.asarray(Ki.T @ tx @ R @ Ki, np.float64)


def main() -> None:
    """Parse the arguments, extract, score and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--seq", type=Path, default=SNIPPET)
    args = parser.parse_args()
    files = sorted((args.seq / "image_0").glob("*.png"))[: args.frames + 1]
    images = [read_image(f) for f in files]
    calib = np.loadtxt(args.seq / "calib.txt", max_rows=1).reshape(3, 4)  # P0
    K = calib[:, :3]
    poses = np.loadtxt(args.seq / "poses.txt").reshape(-1, 3, 4)
    T_wc = [np.vstack([p, [0, 0, 0, 1]]) for p in poses]

    ours, theirs = _core.OrbExtractor(), cv2.ORB_create(nfeatures=2000)
    extractors = {
        "motslam": lambda im: motslam_features(ours, im),
        "OpenCV": lambda im: opencv_features(theirs, im),
    }
    h, w = images[0].shape[:2]
    centre = (0.5 * (w - 1), 0.5 * (h - 1))
    warps = {"rotation 10 deg": (10.0, 1.0), "scale 0.8": (0.0, 0.8)}
    levels = np.mean(
        [np.bincount(ours.extract(im).octaves, minlength=ours.n_levels) for im in images[:-1]],
        axis=0,
    )
    print(f"{len(images) - 1} frames of {args.seq.name}, {w}x{h}")
    print("motslam keypoints per level (mean): " + " ".join(f"{v:.1f}" for v in levels))
    print("\n| extractor | warp | repeatability | correct matches | match precision |")
    print("|---|---|---|---|---|")
    for name, extract in extractors.items():
        for warp, (angle, scale) in warps.items():
            A = cv2.getRotationMatrix2D(centre, angle, scale)
            inv = np.asarray(cv2.invertAffineTransform(A), np.float64)
            s = np.mean(
                [
                    warp_scores(extract(im), extract(cv2.warpAffine(im, A, (w, h))), inv, (w, h))
                    for im in images[:-1]
                ],
                axis=0,
            )
            print(f"| {name} | {warp} | {s[0]:.3f} | {s[1]:.0f} | {s[2]:.3f} |")
    print("\n| extractor | matches t, t+1 | epipolar inliers (1.5 px) |")
    print("|---|---|---|")
    for name, extract in extractors.items():
        feats = [extract(im) for im in images]
        s = np.mean(
            [
                epipolar_scores(feats[i], feats[i + 1], fundamental(K, T_wc[i], T_wc[i + 1]))
                for i in range(len(images) - 1)
            ],
            axis=0,
        )
        print(f"| {name} | {s[0]:.0f} | {s[1]:.3f} |")


if __name__ == "__main__":
    main()
