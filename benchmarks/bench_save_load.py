"""Save / load: file size and time of ``motslam.System.save`` and ``System.load`` after a run.

Usage:
    .venv/bin/python benchmarks/bench_save_load.py [--frames 100] [--scenario highway]
        [--width 621 --height 188] [--mode motslam] [--repeat 3]

A ``--scenario`` sequence is rendered into a temporary folder and ``motslam.System`` runs over
it with the oracle front-end; the system is then saved and loaded ``--repeat`` times. Prints
the file size, the map's keyframes and points, the size per map keyframe, the best save and
load times, and checks that the loaded system continues identically for one more frame (the
last frame again, a second later).
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from motslam import _core
from motslam.data import Sequence
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.system import System


def main() -> None:
    """Runs the benchmark and prints its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--scenario", default="highway")
    parser.add_argument("--width", type=int, default=621)
    parser.add_argument("--height", type=int, default=188)
    parser.add_argument("--mode", default="motslam")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        seq = Sequence(
            generate(
                args.scenario,
                root / "seq",
                frames=args.frames,
                seed=0,
                width=args.width,
                height=args.height,
            )
        )
        oracle = OracleFrontend(seq)
        system = System(_core.Config(camera=seq.camera, mode=args.mode))
        start = time.perf_counter()
        for i in range(len(seq)):
            system.step(oracle[i])
        run_s = time.perf_counter() - start
        path = root / "state.motslam"
        save_s, load_s = [], []
        loaded = system
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            system.save(path)
            t1 = time.perf_counter()
            loaded = System.load(path)
            t2 = time.perf_counter()
            save_s.append(t1 - t0)
            load_s.append(t2 - t1)
        size = path.stat().st_size
        keyframes = system.num_keyframes
        points = len(system.map_points())
        last = oracle[len(seq) - 1]
        extra = dataclasses.replace(last, timestamp=last.timestamp + 1.0)
        same = np.array_equal(system.step(extra).T_wc, loaded.step(extra).T_wc)
    print(
        f"{args.scenario} {args.mode} {args.frames} frames {args.width}x{args.height}: "
        f"run {run_s:.1f} s"
    )
    print(f"map: {keyframes} keyframes, {points} points")
    print(
        f"file {size / 2**20:.2f} MiB, {size / max(keyframes, 1) / 2**10:.0f} KiB per map keyframe"
    )
    print(
        f"save {1e3 * min(save_s):.0f} ms, load {1e3 * min(load_s):.0f} ms (best of {args.repeat})"
    )
    print(f"continues identically: {same}")


if __name__ == "__main__":
    main()
