"""Time the MOT step through the bindings: SortTracker.update and keypoint labelling.

Usage:
    .venv/bin/python benchmarks/bench_mot.py [--objects 0 10 50] [--frames 500]
        [--keypoints 2000] [--margin 3]

A synthetic KITTI-size (1242x375) scene per object count: objects moving at constant velocity
with 1.5 px box noise, 5 % misses, a few false positives; one tracker runs over --frames frames
(the first 20 are warm-up and not timed). Per frame it times ``SortTracker.update`` and
``label_keypoints`` of --keypoints keypoints against the frame's instance map (each object's
box painted as its mask) with the given dilation margin, and prints the median and 95th
percentile in microseconds around the bound call (Python overhead included), plus the live
track count. ``--clock wall`` (default) is time.perf_counter; ``--clock cpu`` is the thread's
CPU time (time.thread_time), which leaves out preemption on a loaded machine.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import numpy.typing as npt

from motslam import _core

WIDTH, HEIGHT = 1242, 375
WARMUP = 20


def scene(
    n_objects: int, frames: int, seed: int = 0
) -> list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.int64]]]:
    """Per frame (boxes, scores, labels) of n_objects boxes bouncing inside the image."""
    rng = np.random.default_rng(seed)
    c = rng.uniform([50, 100], [WIDTH - 50, HEIGHT - 60], (n_objects, 2))
    v = rng.normal(0, 3, (n_objects, 2))
    wh = rng.uniform([25, 20], [120, 90], (n_objects, 2))
    labels = rng.integers(1, 3, n_objects)
    out = []
    for _ in range(frames):
        c = c + v
        lo, hi = wh / 2, np.array([WIDTH, HEIGHT]) - wh / 2
        v = np.where((c < lo) | (c > hi), -v, v)
        c = np.clip(c, lo, hi)
        seen = rng.random(n_objects) >= 0.05
        noisy = c[seen] + rng.normal(0, 1.5, (int(seen.sum()), 2))
        boxes = np.hstack([noisy - wh[seen] / 2, noisy + wh[seen] / 2])
        lab = labels[seen]
        n_fp = rng.poisson(0.3)
        if n_fp:
            fc = rng.uniform([0, 0], [WIDTH, HEIGHT], (n_fp, 2))
            boxes = np.vstack([boxes, np.hstack([fc - 15, fc + 15])])
            lab = np.concatenate([lab, rng.integers(1, 3, n_fp)])
        out.append((boxes, rng.uniform(0.9, 1.0, len(boxes)), lab.astype(np.int64)))
    return out


def instance_map(boxes: npt.NDArray[np.float64]) -> npt.NDArray[np.int32]:
    """The boxes painted in order as masks, k + 1 = detection k."""
    m = np.zeros((HEIGHT, WIDTH), np.int32)
    for k, b in enumerate(np.clip(boxes, 0, [WIDTH, HEIGHT, WIDTH, HEIGHT]).astype(int)):
        m[b[1] : b[3], b[0] : b[2]] = k + 1
    return m


def stats(us: list[float]) -> str:
    """Median and 95th percentile text."""
    return f"{np.median(us):8.1f} {np.percentile(us, 95):8.1f}"


def main() -> None:
    """Parse the arguments, run the scenes and print the table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--objects", type=int, nargs="*", default=[0, 10, 50])
    ap.add_argument("--frames", type=int, default=500)
    ap.add_argument("--keypoints", type=int, default=2000)
    ap.add_argument("--margin", type=int, default=3)
    ap.add_argument("--clock", choices=["wall", "cpu"], default="wall")
    args = ap.parse_args()
    clock = time.perf_counter if args.clock == "wall" else time.thread_time
    rng = np.random.default_rng(1)
    print(
        f"# {platform.processor() or platform.machine()}, {args.frames} frames per row, "
        f"{args.clock} clock, {args.keypoints} keypoints, margin {args.margin} px"
    )
    print("objects  tracks | update us: median      p95 | label_keypoints us: median      p95")
    for n in args.objects:
        frames = scene(n, args.frames + WARMUP)
        maps = [instance_map(b) for b, _, _ in frames]
        tracker = _core.SortTracker(_core.SortConfig())
        t_update: list[float] = []
        t_label: list[float] = []
        live = []
        for i, ((boxes, scores, labels), m) in enumerate(zip(frames, maps, strict=True)):
            uv = rng.uniform([0, 0], [WIDTH, HEIGHT], (args.keypoints, 2))
            t0 = clock()
            tracks = tracker.update(boxes, scores, labels)
            t1 = clock()
            ids = _core.detection_track_ids(tracks, len(boxes))
            t2 = clock()
            _core.label_keypoints(uv, m, ids, args.margin)
            t3 = clock()
            if i >= WARMUP:
                t_update.append((t1 - t0) * 1e6)
                t_label.append((t3 - t2) * 1e6)
                live.append(len(tracks))
        print(
            f"{n:7d} {np.mean(live):7.1f} |            {stats(t_update)} |"
            f"                    {stats(t_label)}"
        )


if __name__ == "__main__":
    main()
