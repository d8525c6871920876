"""Time the object local BA per keyframe against the number of objects it optimises.

Usage:
    .venv/bin/python benchmarks/bench_object_ba.py [--scenario dense parked ...] [--frames 80]
        [--seed 0] [--width 1242 --height 375]

Each ``--scenario`` sequence is generated into a temporary folder and run through
``motslam.System`` in ``motslam`` mode on the oracle front-end (its detections and degraded
depth) twice: with the object local BA (``Config.object_ba``, the default) and without it (the
background-only local BA). After every keyframe the local mapper's statistics
(``System._engine.last_mapping_stats()``) give the BA's wall time (``ba_seconds``, the whole
local BA: background and foreground parts, both rounds) and what the foreground part held
(``object_ba_objects``, poses, points, observations). The keyframes of all sequences are pooled
and binned by the number of objects in the object BA (0, 1-2, 3-4, 5-9, 10 and more); each bin
prints the keyframe count, the median and 95th percentile of ba_seconds, the mean sizes of
the foreground problem (object poses, points, e_fg observations, outliers erased) and of the
background one (free keyframes, points), which the time also depends on. The background-only
run's BA times are printed alongside for scale (not the same keyframes: the two runs diverge).
A benchmark, not a test: it prints figures.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
from pathlib import Path

import numpy as np

from motslam import _core
from motslam.data import Sequence
from motslam.frame import FrameInput
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.system import System

BINS: tuple[tuple[int, int], ...] = ((0, 0), (1, 2), (3, 4), (5, 9), (10, 10**6))


def run(seq: Sequence, inputs: list[FrameInput], object_ba: bool) -> list[dict[str, float]]:
    """Runs motslam mode over the inputs; returns the mapping statistics of every keyframe."""
    config = _core.Config(camera=seq.camera, mode="motslam", object_ba=object_ba)
    system = System(config)
    stats: list[dict[str, float]] = []
    for frame in inputs:
        out = system.step(frame)
        if out.is_keyframe:
            stats.append(dict(system._engine.last_mapping_stats()))
    return stats


def _ms(values: list[float]) -> str:
    if not values:
        return "        n/a          n/a"
    a = np.asarray(values) * 1000.0
    return f"{np.median(a):8.1f} ms  {np.percentile(a, 95):8.1f} ms"


def report(stats: list[dict[str, float]], baseline: list[dict[str, float]]) -> None:
    """Prints the table of BA time by object count."""
    print(
        f"{'objects':>9} {'keyframes':>9} {'median':>11} {'p95':>11} "
        f"{'poses':>7} {'points':>7} {'obs':>7} {'outliers':>8} {'bg kfs':>7} {'bg pts':>7}"
    )
    for lo, hi in BINS:
        rows = [s for s in stats if lo <= s["object_ba_objects"] <= hi]
        label = f"{lo}" if lo == hi else (f"{lo}-{hi}" if hi < 10**6 else f"{lo}+")
        if not rows:
            print(f"{label:>9} {0:>9}")
            continue

        def mean(key: str, rows: list[dict[str, float]] = rows) -> float:
            return float(np.mean([r[key] for r in rows]))

        print(
            f"{label:>9} {len(rows):>9} {_ms([r['ba_seconds'] for r in rows])} "
            f"{mean('object_ba_object_poses'):7.1f} {mean('object_ba_points'):7.1f} "
            f"{mean('object_ba_observations'):7.1f} {mean('object_ba_outliers'):8.1f} "
            f"{mean('local_keyframes'):7.1f} {mean('local_points'):7.0f}"
        )
    print(f"{'all':>9} {len(stats):>9} {_ms([s['ba_seconds'] for s in stats])}   (object BA on)")
    print(
        f"{'all':>9} {len(baseline):>9} {_ms([s['ba_seconds'] for s in baseline])}"
        "   (object BA off: background-only local BA)"
    )


def main() -> None:
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", nargs="+", default=["dense", "parked"])
    parser.add_argument("--frames", type=int, default=80)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--width", type=int, default=1242)
    parser.add_argument("--height", type=int, default=375)
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    on: list[dict[str, float]] = []
    off: list[dict[str, float]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for scenario in args.scenario:
            root = generate(
                scenario,
                Path(tmp) / scenario,
                frames=args.frames,
                seed=args.seed,
                width=args.width,
                height=args.height,
            )
            seq = Sequence(root)
            n = min(args.frames, len(seq))
            frontend = OracleFrontend(seq, seed=args.seed)
            inputs = [frontend[i] for i in range(n)]
            stats = run(seq, inputs, object_ba=True)
            baseline = run(seq, inputs, object_ba=False)
            objects = [int(s["object_ba_objects"]) for s in stats]
            print(
                f"{scenario}: {n} frames, {len(stats)} keyframes, objects in the object BA "
                f"per keyframe: max {max(objects, default=0)}, mean "
                f"{np.mean(objects) if objects else 0.0:.1f}"
            )
            on += stats
            off += baseline
    report(on, off)


if __name__ == "__main__":
    main()
