"""Time ``System.step`` per frame and local mapping per keyframe on a synthetic sequence, and
score the trajectory against its ground truth.

Usage:
    .venv/bin/python benchmarks/bench_step.py [--seq DIR | --scenario static] [--frames 100]
        [--seed 0] [--depth gt|oracle|both] [--mode rgbd|motslam|mono|all ...]
        [--width 1242 --height 375]

Without ``--seq`` a ``--scenario`` sequence (``static`` by default) of ``--frames`` frames is
generated (KITTI size unless ``--width/--height``) into a temporary folder. Every mode runs on
the same inputs from the oracle front-end: its detections (used by ``motslam`` mode's SORT and
keypoint labels) and either the ground-truth depth (``gt``) or the oracle's degraded depth
(``oracle``, AbsRel about 0.06); ``mono`` ignores depth and detections. Prints, per depth source
and mode: the median and 95th percentile of the step time (the whole engine: ORB extraction,
tracking, object tracking and, on keyframes, local mapping), the local-BA time per keyframe,
the tracking states, the keyframe count, and the SE(3)- and Sim(3)-aligned APE RMSE as a
percentage of the path length and in metres (evo, via motslam.eval).
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

from motslam import _core
from motslam.data import Sequence
from motslam.eval import evaluate_system
from motslam.frame import FrameInput
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.system import System

MODES = ("rgbd", "motslam", "mono")


def _percentiles(values: list[float]) -> str:
    if not values:
        return "n/a"
    a = np.asarray(values) * 1000.0
    med, p95 = np.median(a), np.percentile(a, 95)
    return f"median {med:7.1f} ms   p95 {p95:7.1f} ms   max {a.max():7.1f} ms"


def run(seq: Sequence, inputs: list[FrameInput], mode: str) -> dict[str, float]:
    """Runs the system over the inputs, prints timings and APE, returns the APE figures."""
    config = _core.Config(camera=seq.camera, mode=mode)
    system = System(config)
    step_s: list[float] = []
    ba_s: list[float] = []
    states: Counter[str] = Counter()
    objects = 0
    for frame in inputs:
        t0 = time.perf_counter()
        out = system.step(frame)
        step_s.append(time.perf_counter() - t0)
        states[out.tracking_state] += 1
        objects += len(out.objects)
        if out.is_keyframe:
            ba_s.append(float(system._engine.last_mapping_stats()["ba_seconds"]))
    m = evaluate_system(system, seq, len(inputs))
    print(f"  [{mode}]")
    print(f"  step per frame:      {_percentiles(step_s)}")
    print(f"  local BA per KF:     {_percentiles(ba_s)}   ({len(ba_s)} keyframes made)")
    print(
        f"  states:              {dict(states)}   tracked objects per frame "
        f"{objects / max(1, len(inputs)):.1f}"
    )
    print(
        f"  keyframes in map:    {system.num_keyframes}   "
        f"map points: {system._engine.num_map_points}"
    )
    print(
        f"  APE RMSE:            SE3 {m['se3']['ape_rmse_percent']:.3f} % "
        f"({m['se3']['ape_m']['rmse']:.3f} m)   Sim3 {m['sim3']['ape_rmse_percent']:.3f} % "
        f"({m['sim3']['ape_m']['rmse']:.3f} m, scale {m['sim3']['scale']:.4f})   "
        f"of {m['path_length_m']:.1f} m, {m['num_matched']} poses"
    )
    return {"se3": m["se3"]["ape_m"]["rmse"], "sim3": m["sim3"]["ape_m"]["rmse"]}


def main() -> None:
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seq", type=Path, default=None)
    parser.add_argument("--scenario", default="static")
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--width", type=int, default=1242)
    parser.add_argument("--height", type=int, default=375)
    parser.add_argument("--depth", choices=["gt", "oracle", "both"], default="both")
    parser.add_argument("--mode", nargs="+", choices=[*MODES, "all"], default=["rgbd"])
    args = parser.parse_args()
    modes = list(MODES) if "all" in args.mode else args.mode

    with tempfile.TemporaryDirectory() as tmp:
        root = args.seq
        if root is None:
            root = generate(
                args.scenario,
                Path(tmp) / args.scenario,
                frames=args.frames,
                seed=args.seed,
                width=args.width,
                height=args.height,
            )
        seq = Sequence(root)
        n = min(args.frames, len(seq))
        w, h = seq.image_size
        print(f"sequence {root} ({n} frames, {w}x{h}), modes {modes}")
        print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores")
        frontend = OracleFrontend(seq, seed=args.seed)
        oracle = [frontend[i] for i in range(n)]
        sources = ["gt", "oracle"] if args.depth == "both" else [args.depth]
        for source in sources:
            if source == "gt":
                inputs = [
                    FrameInput(f.image, seq.depth(i), f.detections, f.timestamp)
                    for i, f in enumerate(oracle)
                ]
            else:
                inputs = oracle
            print(f"depth: {source}")
            ape = {mode: run(seq, inputs, mode) for mode in modes}
            if "rgbd" in ape and "motslam" in ape:
                ratio = ape["motslam"]["se3"] / max(ape["rgbd"]["se3"], 1e-12)
                ratio_sim3 = ape["motslam"]["sim3"] / max(ape["rgbd"]["sim3"], 1e-12)
                print(f"  motslam / rgbd APE:  SE3 {ratio:.3f}   Sim3 {ratio_sim3:.3f}")


if __name__ == "__main__":
    main()
