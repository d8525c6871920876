"""Time ORB extraction per frame at KITTI size with the bound extractor (motslam._core).

Usage:
    .venv/bin/python benchmarks/bench_orb.py [--frames 30] [--source auto|kitti|sim|noise]
        [--seq DIR] [--repeat 1]

Sources: ``kitti`` the grey KITTI odometry snippet in the shared data (1226x370), ``sim`` the
``image_02/`` frames of a motslam sequence folder given by ``--seq`` (e.g. made by
``motslam synth --scenario static --frames 30 --out /tmp/orb_seq``; 1242x375), ``noise`` a
procedural textured 1242x375 image per frame. ``auto`` takes kitti when present, else noise.
Prints the median, 95th percentile and mean time per frame, the keypoint counts, and the time
of matching two frames' descriptors by brute force (``match_descriptors``).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from motslam import _core

SHARED_DATA = Path(
    os.environ.get(
        "MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[1].parent / "shared" / "data"
    )
)
KITTI_SNIPPET = SHARED_DATA / "kitti_odom_snippets" / "seq06_f000-050" / "image_0"


def noise_frames(n: int, width: int = 1242, height: int = 375) -> list[np.ndarray]:
    """Blocky noise under random rectangles, one image per frame."""
    frames = []
    for seed in range(n):
        rng = np.random.default_rng(seed)
        coarse = rng.integers(0, 256, (height // 8 + 1, width // 8 + 1))
        img = np.kron(coarse, np.ones((8, 8)))[:height, :width]
        for _ in range(2500):
            x, y = rng.integers(0, width), rng.integers(0, height)
            w, h = rng.integers(3, 40, size=2)
            img[y : y + h, x : x + w] = rng.integers(0, 256)
        frames.append(img.astype(np.uint8))
    return frames


def folder_frames(folder: Path, n: int) -> list[np.ndarray]:
    """The first n PNG images of a folder, read with motslam.data.read_image."""
    from motslam.data import read_image

    files = sorted(folder.glob("*.png"))[:n]
    if not files:
        raise SystemExit(f"no PNG images in {folder}")
    return [read_image(f) for f in files]


def main() -> None:
    """Parse the arguments, time the extraction and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--source", choices=["auto", "kitti", "sim", "noise"], default="auto")
    parser.add_argument("--seq", type=Path, help="sequence folder for --source sim")
    parser.add_argument("--repeat", type=int, default=1, help="passes over the frames")
    args = parser.parse_args()

    source = args.source
    if source == "auto":
        source = "kitti" if KITTI_SNIPPET.is_dir() else "noise"
    if source == "kitti":
        frames = folder_frames(KITTI_SNIPPET, args.frames)
    elif source == "sim":
        if args.seq is None:
            raise SystemExit("--source sim needs --seq DIR (a folder holding image_02/)")
        frames = folder_frames(args.seq / "image_02", args.frames)
    else:
        frames = noise_frames(args.frames)

    orb = _core.OrbExtractor()
    for img in frames[:2]:  # warm-up: page faults, OpenCV's first calls
        orb.extract(img)
    times, counts = [], []
    for _ in range(args.repeat):
        for img in frames:
            t0 = time.perf_counter()
            f = orb.extract(img)
            times.append(time.perf_counter() - t0)
            counts.append(len(f))
    ms = 1e3 * np.asarray(times)
    h, w = frames[0].shape[:2]
    kind = "RGB" if frames[0].ndim == 3 else "grey"
    cpu = platform.processor() or platform.machine()
    print(
        f"ORB extraction ({source}, {w}x{h} {kind}, {len(times)} frames, n_features=2000, "
        f"8 levels, scale 1.2) on {cpu}, {os.cpu_count()} cores"
    )
    print(
        f"  time per frame: median {np.median(ms):.1f} ms, p95 {np.percentile(ms, 95):.1f} ms, "
        f"mean {ms.mean():.1f} ms, min {ms.min():.1f} ms"
    )
    print(
        f"  keypoints per frame: median {int(np.median(counts))}, min {min(counts)}, "
        f"max {max(counts)}"
    )
    # Brute-force matching of two frames' descriptors: every Hamming distance, each direction.
    a, b = orb.extract(frames[0]).descriptors, orb.extract(frames[-1]).descriptors
    best = min(_timed(lambda: _core.match_descriptors(a, b)) for _ in range(5))
    print(f"  match_descriptors {len(a)} x {len(b)}: {1e3 * best:.1f} ms (best of 5)")


def _timed(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


if __name__ == "__main__":
    main()
