"""``System.step`` against OpenCV's ORB on the same frames: the real-time engine's figures.

Usage:
    .venv/bin/python benchmarks/bench_realtime.py [--urban-frames 120] [--seed 0]
        [--replay DIR | --kitti-root ../shared/data/kitti_tracking_train --kitti-seq 0005]
        [--replay-frames 150] [--mode motslam] [--mapping inline thread] [--cv-threads 1]
        [--pace-fps 10] [--set FIELD=VALUE ...]

Inputs, at the size they are rendered (KITTI's 1242x375 by default): the synthetic ``urban``
scenario with the oracle front-end, and a replay of a real KITTI tracking sequence with the
``precomputed`` front-end (its RRC and PointRCNN detections; made from ``--kitti-root`` when
``--replay`` is not given). Every frame is loaded before the clock starts. For each frame,
OpenCV's ``ORB_create(nfeatures=2000).detectAndCompute`` on its grey image is timed just
before the step, so both see the same machine load; the machine is shared and noisy, so the
figures are ratios to the median OpenCV ORB time of the same run.

Prints, per input and mapping (``Config.mapping``, each given one run back to back on the same
frames): the step's median, p95 and mean as multiples of the ORB median; the same for frames
that made no keyframe; mapping per keyframe (local mapping with the local BA and the object BA:
``StepResult.timings['mapping']`` inline, the mapping thread's own wall time per keyframe with
``thread``, where the step only hands the keyframe over); and the median milliseconds of each
stage. With ``thread`` the wall time of the whole run includes waiting for the mapper to finish.

``--pace-fps F`` feeds the frames at F per second, as a camera would (ORB-SLAM3's examples sleep
the same way): each frame waits until its slot after the previous one's ORB timing and step.
Without it the frames come as fast as the step returns, faster than the camera rate, and a
mapping thread that cannot keep up skips or cuts its BAs. So each run also prints its camera APE
against ``poses.txt`` (the RMSE, SE(3) aligned; the BA's corrections included).

``--set`` changes ``Config`` fields in every run (values read as YAML: ``ba_use_ceres=true``).
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from motslam.config_file import config_from_dict, settings_from_pairs
from motslam.data import Sequence
from motslam.eval.trajectory import evaluate_system
from motslam.frame import FrameInput
from motslam.frontends import OracleFrontend, PrecomputedFrontend
from motslam.sim import generate
from motslam.step_timings import STAGES, StepTimingLog
from motslam.system import System


def measure(
    name: str,
    seq: Sequence,
    inputs: list[FrameInput],
    mode: str,
    mapping: str,
    pace_fps: float = 0.0,
    settings: dict[str, Any] | None = None,
) -> None:
    """Step every input after timing OpenCV's ORB on its image (at ``pace_fps`` frames per
    second when positive); print the ratios and the camera APE."""
    orb = cv2.ORB_create(nfeatures=2000)
    config = config_from_dict({**(settings or {}), "mode": mode, "mapping": mapping})
    config.camera = seq.camera
    system = System(config)
    run_start = time.perf_counter()
    log = StepTimingLog()
    orb_ms: list[float] = []
    step_ms: list[float] = []
    for i, frame in enumerate(inputs):
        slot_start = time.perf_counter()
        grey = cv2.cvtColor(np.ascontiguousarray(frame.image), cv2.COLOR_RGB2GRAY)
        t0 = time.perf_counter()
        orb.detectAndCompute(grey, None)
        orb_ms.append(1e3 * (time.perf_counter() - t0))
        t0 = time.perf_counter()
        result = system.step(frame)
        step_ms.append(1e3 * (time.perf_counter() - t0))
        log.add(i, result)
        if pace_fps > 0:
            time.sleep(max(0.0, 1.0 / pace_fps - (time.perf_counter() - slot_start)))
    _ = system.num_keyframes  # waits for the mapping thread to go idle
    run_s = time.perf_counter() - run_start
    ape = (
        evaluate_system(system, seq, len(inputs))["se3"]["ape_m"]["rmse"]
        if seq.poses is not None
        else None
    )
    floor = float(np.median(orb_ms))
    steps = np.asarray(step_ms)
    keyframe = np.asarray([r["keyframe"] for r in log.rows])
    thread = system._engine.mapping_thread_stats()
    if mapping == "thread":
        per_keyframe = 1e3 * np.asarray(thread["seconds"], np.float64)
    else:
        per_keyframe = log.column("mapping", keyframes=True)
    w, h = seq.image_size
    pace = f"at {pace_fps:g} frames/s" if pace_fps > 0 else "as fast as they run"
    print(
        f"\n## {name}: {len(inputs)} frames at {w}x{h} {pace}, {mode} mode, mapping {mapping}, "
        f"{keyframe.sum()} keyframes"
    )
    if ape is not None:
        print(f"camera APE (SE(3) RMSE): {ape:.3f} m")
    if mapping == "thread":
        print(
            f"mapping thread: {thread['keyframes']} keyframes, {thread['aborted_bas']} BAs "
            f"aborted, {thread['skipped_bas']} skipped, at most {thread['max_queued']} queued"
        )
    print(f"whole run {run_s:.2f} s ({len(inputs) / run_s:.1f} frames/s, ORB timing included)")
    print(f"OpenCV ORB (2000 features) median {floor:.2f} ms, p95 {np.percentile(orb_ms, 95):.2f}")
    print("| figure | ms | x OpenCV ORB median |")
    print("|---|---|---|")
    rows = [
        ("step median", float(np.median(steps))),
        ("step p95", float(np.percentile(steps, 95))),
        ("step mean", float(np.mean(steps))),
    ]
    if (~keyframe).any():
        rows.append(("step median, no keyframe", float(np.median(steps[~keyframe]))))
    if per_keyframe.size:
        rows.append(("mapping per keyframe, median", float(np.median(per_keyframe))))
        rows.append(("mapping per keyframe, p95", float(np.percentile(per_keyframe, 95))))
    for label, value in rows:
        print(f"| {label} | {value:.2f} | {value / floor:.2f} |")
    print("stage medians (ms): " + ", ".join(f"{s} {np.median(log.column(s)):.2f}" for s in STAGES))
    print(
        "stage p95 (ms): "
        + ", ".join(f"{s} {np.percentile(log.column(s), 95):.2f}" for s in STAGES)
    )


def main() -> None:
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--urban-frames", type=int, default=120, help="0 skips urban")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--width", type=int, default=1242)
    parser.add_argument("--height", type=int, default=375)
    parser.add_argument("--replay", type=Path, default=None, help="an existing replay folder")
    parser.add_argument("--kitti-root", type=Path, default=None)
    parser.add_argument("--kitti-seq", default="0005")
    parser.add_argument("--replay-frames", type=int, default=150)
    parser.add_argument("--mode", default="motslam", choices=["motslam", "rgbd", "mono"])
    parser.add_argument(
        "--mapping",
        nargs="+",
        default=["inline", "thread"],
        choices=["inline", "thread"],
        help="Config.mapping of the runs, one after the other on each input",
    )
    parser.add_argument(
        "--cv-threads", type=int, default=1, help="OpenCV's threads (1: as the engine's ORB)"
    )
    parser.add_argument(
        "--pace-fps",
        type=float,
        default=0.0,
        help="feed the frames at this rate, as a camera (KITTI: 10); 0: as fast as they run",
    )
    parser.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE")
    args = parser.parse_args()
    try:
        settings = settings_from_pairs(args.set)
    except ValueError as err:
        parser.error(str(err))
    cv2.setNumThreads(args.cv_threads)
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.1f}; OpenCV {cv2.__version__}, "
        f"{cv2.getNumThreads()} thread(s)"
    )

    with tempfile.TemporaryDirectory() as tmp:
        if args.urban_frames > 0:
            root = generate(
                "urban",
                Path(tmp) / "urban",
                frames=args.urban_frames,
                seed=args.seed,
                width=args.width,
                height=args.height,
            )
            seq = Sequence(root)
            frontend = OracleFrontend(seq, seed=args.seed)
            inputs = [frontend[i] for i in range(len(seq))]
            for mapping in args.mapping:
                measure(
                    f"urban seed {args.seed}, oracle",
                    seq,
                    inputs,
                    args.mode,
                    mapping,
                    args.pace_fps,
                    settings,
                )
        replay = args.replay
        if replay is None and args.kitti_root is not None:
            replay = generate(
                "replay",
                Path(tmp) / "replay",
                frames=args.replay_frames,
                kitti_root=args.kitti_root,
                kitti_seq=args.kitti_seq,
            )
        if replay is not None:
            seq = Sequence(replay)
            frontend = PrecomputedFrontend(seq)
            n = min(args.replay_frames, len(seq))
            inputs = [frontend[i] for i in range(n)]
            for mapping in args.mapping:
                measure(
                    f"replay {Path(replay).name}, precomputed",
                    seq,
                    inputs,
                    args.mode,
                    mapping,
                    args.pace_fps,
                    settings,
                )


if __name__ == "__main__":
    main()
