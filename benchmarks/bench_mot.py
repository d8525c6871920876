"""Time the MOT step through the bindings: SortTracker.update and keypoint labelling, and the
association cost per frame of both Config.association modes.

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

The second table is the association per frame of each mode on a 3D scene: --objects cars on a
road (10 to 70 m ahead, inside the field of view) driving with a camera that drives forward at
10 m/s, each at its speed +- 0.5 m/s; detections are their 3D boxes with 0.2 m / 0.05 rad noise,
projected for the 2D boxes, 5 % missed, 10 % scoring under the 0.9 filter. ``sort2d`` times
``SortTracker.update`` on the 2D boxes scoring 0.9 or more (what the engine passes it);
``world3d`` times ``World3dTracker.update`` plus ``fuse`` on all of them with their 3D boxes
(the low-score stage on, from 0.5).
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


def scene3d(
    n_objects: int, frames: int, seed: int = 0
) -> list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]]:
    """Per frame (boxes3d (N, 7) camera frame, scores, camera z) of cars driving with the
    camera (module docstring)."""
    rng = np.random.default_rng(seed)
    z0 = rng.uniform(10, 70, n_objects)
    pos = np.c_[rng.uniform(-0.6, 0.6, n_objects) * z0, np.full(n_objects, 1.6), z0]
    # Along the road (+z is yaw -pi/2 under rot_y), the camera's 1 m per frame give or take.
    yaw = -np.pi / 2 + rng.normal(0, 0.05, n_objects)
    speed = 1.0 + rng.uniform(-0.05, 0.05, n_objects)
    dims = np.c_[
        rng.uniform(1.4, 1.7, n_objects),
        rng.uniform(1.6, 1.9, n_objects),
        rng.uniform(3.5, 4.8, n_objects),
    ]
    out = []
    for f in range(frames):
        cam_z = 1.0 * f
        heading = np.c_[np.cos(yaw), np.zeros(n_objects), -np.sin(yaw)]
        world = pos + heading * speed[:, None] * f
        seen = rng.random(n_objects) >= 0.05
        m = int(seen.sum())
        c = world[seen] - [0.0, 0.0, cam_z] + rng.normal(0, [0.2, 0.02, 0.2], (m, 3))
        ry = yaw[seen] + rng.normal(0, 0.05, m)
        boxes3d = np.c_[c, dims[seen], ry]
        boxes3d = boxes3d[boxes3d[:, 2] > 3.0]
        scores = np.where(rng.random(len(boxes3d)) < 0.1, 0.7, 0.95)
        out.append((boxes3d, scores, np.array([cam_z])))
    return out


def association_table(objects: list[int], frames: int, clock: object) -> None:
    """The association cost per frame of both modes (module docstring)."""
    timer = clock if callable(clock) else time.perf_counter
    camera = _core.PinholeCamera(721.5377, 721.5377, 609.5593, 172.854, WIDTH, HEIGHT)
    print("objects  mode     tracks | association us per frame: median      p95")
    for n in objects:
        data = []
        for boxes3d, scores, cam_z in scene3d(n, frames + WARMUP):
            boxes = (
                np.asarray(_core.project_box3d(boxes3d, camera))
                if len(boxes3d)
                else np.zeros((0, 4))
            )
            ok = np.all(np.isfinite(boxes), axis=1)
            ok[ok] &= (boxes[ok, 2] > boxes[ok, 0]) & (boxes[ok, 3] > boxes[ok, 1])
            T_wc = _core.SE3.exp(np.array([0.0, 0.0, float(cam_z[0]), 0.0, 0.0, 0.0]))
            data.append(
                (boxes[ok], scores[ok], np.ones(int(ok.sum()), np.int64), boxes3d[ok], T_wc)
            )
        for mode in ("sort2d", "world3d"):
            sort = _core.SortTracker(_core.SortConfig())
            world = _core.World3dTracker(_core.World3dOptions(low_score=0.5))
            times: list[float] = []
            live = []
            for i, (boxes, scores, labels, boxes3d, T_wc) in enumerate(data):
                high = scores >= 0.9
                t0 = timer()
                if mode == "sort2d":
                    tracks = sort.update(boxes[high], scores[high], labels[high])
                else:
                    tracks = world.update(boxes, scores, labels, boxes3d, T_wc)
                    world.fuse(T_wc)
                t1 = timer()
                if i >= WARMUP:
                    times.append((t1 - t0) * 1e6)
                    live.append(len(tracks))
            print(f"{n:7d}  {mode:7s} {np.mean(live):7.1f} |                       {stats(times)}")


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
    print()
    association_table(args.objects, args.frames, clock)


if __name__ == "__main__":
    main()
