"""Soak: resident memory and time per frame over a long synthetic run (issue 8's long-run check).

Usage:
    .venv/bin/python benchmarks/bench_soak.py [--frames 5000] [--block 500]
        [--scenario urban] [--width 621 --height 188] [--mode motslam] [--seq DIR]
        [--set max_keyframes=60 ...]

A ``--scenario`` sequence of ``--frames`` frames is rendered into a temporary folder (or
``--seq`` is read), and ``motslam.System`` runs over it with the oracle front-end. Every
``--block`` frames it prints the median and 95th percentile of the step time, the resident set
size (``/proc/self/statm``), and the map's keyframes, points and object points. The last line
compares the last block with the first: both ratios must stay near 1 for a bounded system (map
and keyframe culling; objects erased after ``delta`` frames free their points). An exploring
camera's map grows with the distance driven unless ``--set max_keyframes=N`` bounds it.
``--set`` changes a ``Config`` field (``name=value``, the value read as YAML; dotted names reach
the nested groups, e.g. ``sort.max_age=4``).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from motslam import _core
from motslam.config_file import config_from_dict, settings_from_pairs
from motslam.data import Sequence
from motslam.eval import evaluate_system
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.system import System


def resident_mib() -> float:
    """Resident set size of this process, MiB."""
    with open("/proc/self/statm", encoding="ascii") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def main() -> None:
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=5000)
    parser.add_argument("--block", type=int, default=500)
    parser.add_argument("--scenario", default="urban")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--width", type=int, default=621)
    parser.add_argument("--height", type=int, default=188)
    parser.add_argument("--mode", default="motslam", choices=["motslam", "rgbd", "mono"])
    parser.add_argument("--seq", type=Path, default=None)
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="K=V")
    args = parser.parse_args()
    try:  # unknown fields and bad values fail here, before any sequence is rendered
        settings = settings_from_pairs(args.settings)
        config_from_dict(settings)
    except ValueError as e:
        parser.error(str(e))

    with tempfile.TemporaryDirectory() as tmp:
        root = args.seq
        if root is None:
            t0 = time.perf_counter()
            root = generate(
                args.scenario,
                Path(tmp) / args.scenario,
                frames=args.frames,
                seed=args.seed,
                width=args.width,
                height=args.height,
            )
            print(f"rendered {args.frames} frames in {time.perf_counter() - t0:.0f} s")
        seq = Sequence(root)
        n = min(args.frames, len(seq))
        frontend = OracleFrontend(seq, seed=args.seed)
        config = config_from_dict(settings, base=_core.Config(camera=seq.camera, mode=args.mode))
        system = System(config)
        print(
            f"{root}: {n} frames {seq.image_size[0]}x{seq.image_size[1]}, mode {args.mode}, "
            f"settings {settings or 'defaults'}"
        )
        print(
            "| frames | step median (ms) | step p95 (ms) | RSS (MiB) | keyframes | points "
            "| object points | states |"
        )
        print("|---|---|---|---|---|---|---|---|")
        rows: list[tuple[float, float]] = []
        step_s: list[float] = []
        states: dict[str, int] = {}
        last_object_points = 0
        for i in range(n):
            frame = frontend[i]
            t0 = time.perf_counter()
            out = system.step(frame)
            step_s.append(time.perf_counter() - t0)
            states[out.tracking_state] = states.get(out.tracking_state, 0) + 1
            last_object_points = out.num_object_points
            if (i + 1) % args.block == 0 or i + 1 == n:
                ms = np.asarray(step_s) * 1000.0
                rss = resident_mib()
                rows.append((float(np.median(ms)), rss))
                print(
                    f"| {i + 1 - len(step_s)}-{i} | {np.median(ms):.1f} | "
                    f"{np.percentile(ms, 95):.1f} | {rss:.0f} | {system.num_keyframes} | "
                    f"{system._engine.num_map_points} | {last_object_points} | {states} |",
                    flush=True,
                )
                step_s, states = [], {}
        if len(rows) >= 2:
            (t_first, m_first), (t_last, m_last) = rows[0], rows[-1]
            print(
                f"last / first block: step median {t_last / t_first:.2f}x, "
                f"RSS {m_last / m_first:.2f}x ({m_first:.0f} -> {m_last:.0f} MiB)"
            )
        if len(rows) >= 3:
            # From the end of the second block on (the first one builds the map from nothing).
            growth = (rows[-1][1] - rows[1][1]) / ((len(rows) - 2) * args.block) * 1000.0
            print(f"RSS growth after the second block: {growth:.1f} MiB per 1000 frames")
        if seq.poses is not None:
            ape = evaluate_system(system, seq, n)
            print(
                f"camera APE over the run: SE3 {ape['se3']['ape_rmse_percent']:.2f} % / "
                f"Sim3 {ape['sim3']['ape_rmse_percent']:.2f} % of path "
                f"({ape['num_est']} of {n} frames with a pose)"
            )


if __name__ == "__main__":
    main()
