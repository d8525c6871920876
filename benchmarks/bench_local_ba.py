"""Local mapping per keyframe (the local BA with the object BA) and the camera APE it gives.

Usage:
    .venv/bin/python benchmarks/bench_local_ba.py SEQ_DIR [--frames 150] [--oracle --seed 0]
        [--set FIELD=VALUE ...] [--jsonl OUT.jsonl]

Runs ``SEQ_DIR`` (a sequence folder: a synthetic scenario from ``motslam.sim.generate``, or a
KITTI replay) through ``motslam`` mode, inline mapping, with the ``precomputed`` front-end (or
``--oracle``), and after every keyframe reads ``System.last_mapping_stats()``. Prints one JSON
line: the keyframe count, the median and p95 of ``timings['mapping']`` over the keyframe
steps (``mapping_ms``; ``mapping_cpu_ms`` scales it by the step's share of its thread's CPU
time, which discounts a busy machine's preemption), the BA's own wall time (``ba_ms``), the
window's sizes (median local / fixed keyframes and points, the object BA's points and
observations) and the camera APE RMSE (m) against ``poses.txt``, SE(3) and Sim(3) aligned.
``--set`` changes ``Config`` fields (values read as YAML: ``ba_iterations_refine=0``);
``--jsonl`` appends the line to a file, so that runs of several settings make one table.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from motslam import _core
from motslam.config_file import config_from_dict, settings_from_pairs
from motslam.data import Sequence
from motslam.eval.trajectory import evaluate_system
from motslam.frontends import OracleFrontend, PrecomputedFrontend
from motslam.system import System

MEDIANS = (
    "local_keyframes",
    "fixed_keyframes",
    "local_points",
    "object_ba_points",
    "object_ba_observations",
    "triangulated_points",
)


def run(seq: Sequence, frames: int, oracle: bool, seed: int, settings: dict[str, Any]) -> dict:
    """Step ``frames`` frames of ``seq``; the figures of the module docstring."""
    frontend = OracleFrontend(seq, seed=seed) if oracle else PrecomputedFrontend(seq)
    n = min(frames, len(seq))
    inputs = [frontend[i] for i in range(n)]  # loaded before the clock starts
    config = _core.Config(camera=seq.camera, mode="motslam", mapping="inline")
    system = System(config_from_dict(settings, base=config) if settings else config)
    rows: list[dict[str, Any]] = []
    start = time.perf_counter()
    for frame in inputs:
        cpu0, wall0 = time.thread_time(), time.perf_counter()
        result = system.step(frame)
        cpu, wall = time.thread_time() - cpu0, time.perf_counter() - wall0
        if result.is_keyframe:
            stats = dict(system.last_mapping_stats())
            stats["mapping_ms"] = float(result.timings["mapping"])
            stats["mapping_cpu_ms"] = stats["mapping_ms"] * min(1.0, cpu / max(wall, 1e-9))
            rows.append(stats)
    out: dict[str, Any] = {"keyframes": len(rows), "wall_s": time.perf_counter() - start}
    if seq.poses is not None:
        ape = evaluate_system(system, seq, n)
        out["ape_se3_m"] = ape["se3"]["ape_m"]["rmse"]
        out["ape_sim3_m"] = ape["sim3"]["ape_m"]["rmse"]
    if rows:
        mapping = [r["mapping_ms"] for r in rows]
        out["mapping_ms"] = float(np.median(mapping))
        out["mapping_p95_ms"] = float(np.percentile(mapping, 95))
        out["mapping_cpu_ms"] = float(np.median([r["mapping_cpu_ms"] for r in rows]))
        out["ba_ms"] = 1e3 * float(np.median([r["ba_seconds"] for r in rows]))
        for key in MEDIANS:
            out[key] = float(np.median([r[key] for r in rows]))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("seq", type=Path, help="a sequence folder (synthetic or a KITTI replay)")
    p.add_argument("--frames", type=int, default=150)
    p.add_argument("--oracle", action="store_true", help="the oracle front-end (else precomputed)")
    p.add_argument("--seed", type=int, default=0, help="the oracle's noise seed")
    p.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE")
    p.add_argument("--jsonl", type=Path, default=None, help="append the result line here")
    args = p.parse_args()
    try:
        settings = settings_from_pairs(args.set)
    except ValueError as err:
        p.error(str(err))
    out = {"seq": args.seq.name, "seed": args.seed, "set": args.set}
    out |= run(Sequence(args.seq), args.frames, args.oracle, args.seed, settings)
    line = json.dumps(out)
    print(line)
    if args.jsonl is not None:
        with args.jsonl.open("a") as f:
            f.write(line + "\n")


if __name__ == "__main__":
    main()
