"""Camera APE of ``motslam`` mode against the ``rgbd`` baseline, per scenario and seed, in one run.

The MOT issue's measurement: on synthetic scenarios with oracle inputs (oracle detections and
the oracle's degraded depth, AbsRel about 0.06), the same frames go through the baseline
(``rgbd``: dynamic handling off, every point from depth) and through ``motslam`` mode, and the
table gives both APEs (SE(3)- and Sim(3)-aligned, % of path) and their ratio.

Usage:
    .venv/bin/python examples/eval_motslam_vs_rgbd.py [--scenarios dense highway static parked]
        [--seeds 0 1] [--frames 60] [--width 1242 --height 375] [--workdir DIR]
        [--set object_states=false ...]

``--set`` changes a ``Config`` field of the motslam runs (``name=value``, the value read as YAML;
dotted names reach the nested groups, e.g. ``sort.max_age=4``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from motslam import _core
from motslam.config_file import config_from_dict, settings_from_pairs
from motslam.data import Sequence
from motslam.eval import evaluate_system
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.system import System


def ape_percent(seq: Sequence, frontend: OracleFrontend, n: int, config: _core.Config) -> dict:
    """Runs one mode over the first n frames; SE3/Sim3 APE in % of path and the wall time."""
    system = System(config)
    t0 = time.perf_counter()
    for i in range(n):
        system.step(frontend[i])
    wall = time.perf_counter() - t0
    m = evaluate_system(system, seq, n)
    return {
        "se3": m["se3"]["ape_rmse_percent"],
        "sim3": m["sim3"]["ape_rmse_percent"],
        "wall": wall,
    }


def main() -> None:
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenarios", nargs="+", default=["dense", "highway", "urban", "static", "parked"]
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--width", type=int, default=1242)
    parser.add_argument("--height", type=int, default=375)
    parser.add_argument("--workdir", type=Path, default=Path("/tmp/motslam_eval_modes"))
    parser.add_argument("--set", dest="settings", nargs="*", default=[])
    args = parser.parse_args()
    try:  # unknown fields and bad values fail here, before any sequence is rendered
        settings = settings_from_pairs(args.settings)
        config_from_dict(settings)
    except ValueError as e:
        parser.error(str(e))

    print(f"motslam settings: {args.settings or 'defaults'}; {args.frames} frames, oracle inputs")
    print()
    print("| scenario | seed | rgbd SE3 / Sim3 (% path) | motslam SE3 / Sim3 | ratio SE3 / Sim3 |")
    print("|---|---|---|---|---|")
    for scenario in args.scenarios:
        for seed in args.seeds:
            root = args.workdir / f"{scenario}_s{seed}_{args.frames}_{args.width}x{args.height}"
            if not (root / "times.txt").exists():
                generate(
                    scenario,
                    root,
                    frames=args.frames,
                    seed=seed,
                    width=args.width,
                    height=args.height,
                )
            seq = Sequence(root)
            n = min(args.frames, len(seq))
            frontend = OracleFrontend(seq, seed=seed)
            base = ape_percent(seq, frontend, n, _core.Config(camera=seq.camera, mode="rgbd"))
            config = config_from_dict(
                settings, base=_core.Config(camera=seq.camera, mode="motslam")
            )
            ours = ape_percent(seq, frontend, n, config)
            print(
                f"| {scenario} | {seed} | {base['se3']:.2f} / {base['sim3']:.2f} "
                f"| {ours['se3']:.2f} / {ours['sim3']:.2f} "
                f"| {ours['se3'] / max(base['se3'], 1e-12):.3f} "
                f"/ {ours['sim3'] / max(base['sim3'], 1e-12):.3f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
