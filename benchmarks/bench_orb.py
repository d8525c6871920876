"""Time ORB extraction per frame at KITTI size with the bound extractor (motslam._core).

Usage:
    .venv/bin/python benchmarks/bench_orb.py [--frames 30] [--source auto|kitti|sim|noise]
        [--seq DIR] [--repeat 1] [--engine-threads N]

Sources: ``kitti`` the grey KITTI odometry snippet in the shared data (1226x370), ``sim`` the
``image_02/`` frames of a motslam sequence folder given by ``--seq`` (e.g. made by
``motslam synth --scenario static --frames 30 --out /tmp/orb_seq``; 1242x375), ``noise`` a
procedural textured 1242x375 image per frame. ``auto`` takes kitti when present, else noise.
Prints the median, 95th percentile and mean time per frame, the same as multiples of the
median of OpenCV's ``ORB_create(nfeatures=2000).detectAndCompute`` (one thread, timed on each
frame just before the extractor, so both see the same load), the keypoint counts per level, and
the time of matching two frames' descriptors by brute force (``match_descriptors``).
``--engine-threads`` sets the engine's OpenCV threads (``_core.set_num_threads``; the levels
of the pyramid are extracted in parallel on them).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import cv2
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
    parser.add_argument(
        "--engine-threads", type=int, default=None, help="the engine's OpenCV threads"
    )
    args = parser.parse_args()
    cv2.setNumThreads(1)
    if args.engine_threads is not None:
        _core.set_num_threads(args.engine_threads)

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
    reference = cv2.ORB_create(nfeatures=2000)
    greys = [cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if img.ndim == 3 else img for img in frames]
    for img, grey in zip(frames[:2], greys[:2], strict=False):  # warm-up: page faults
        orb.extract(img)
        reference.detectAndCompute(grey, None)
    times, cv_times, counts, levels = [], [], [], []
    for _ in range(args.repeat):
        for img, grey in zip(frames, greys, strict=True):
            t0 = time.perf_counter()
            reference.detectAndCompute(grey, None)
            cv_times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            f = orb.extract(img)
            times.append(time.perf_counter() - t0)
            counts.append(len(f))
            levels.append(np.bincount(f.octaves, minlength=orb.n_levels))
    ms, cv_ms = 1e3 * np.asarray(times), 1e3 * np.asarray(cv_times)
    floor = float(np.median(cv_ms))
    h, w = frames[0].shape[:2]
    kind = "RGB" if frames[0].ndim == 3 else "grey"
    cpu = platform.processor() or platform.machine()
    print(
        f"ORB extraction ({source}, {w}x{h} {kind}, {len(times)} frames, n_features=2000, "
        f"8 levels, scale 1.2) on {cpu}, {os.cpu_count()} cores, load average "
        f"{os.getloadavg()[0]:.1f}, engine OpenCV threads {_core.get_num_threads()}"
    )
    print(f"  OpenCV ORB (1 thread): median {floor:.2f} ms, p95 {np.percentile(cv_ms, 95):.2f} ms")
    print(
        f"  time per frame: median {np.median(ms):.2f} ms ({np.median(ms) / floor:.2f}x OpenCV), "
        f"p95 {np.percentile(ms, 95):.2f} ms ({np.percentile(ms, 95) / floor:.2f}x), "
        f"mean {ms.mean():.2f} ms, min {ms.min():.2f} ms"
    )
    print(
        f"  keypoints per frame: median {int(np.median(counts))}, min {min(counts)}, "
        f"max {max(counts)}; per level (median): "
        + " ".join(str(int(v)) for v in np.median(np.asarray(levels), axis=0))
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
