"""``motslam run --frontend precomputed`` on replays of real KITTI tracking sequences.

Usage:
    .venv/bin/python benchmarks/bench_replays.py --kitti-root ../shared/data/kitti_tracking_train \\
        --work /tmp/replays [--seqs 0000 0003] [--table-only] [--replays DIR]
        [--config cfg.yaml] [--keep-unmatched-3d]

For each sequence: its replay ``WORK/seqs/replayNNNN`` (``motslam synth --scenario replay``,
made when missing), then the run ``WORK/runs/NNNN`` (the precomputed front-end: the sequence's
real RRC 2D and PointRCNN 3D detections, the replay's rendered masks, the oracle's depth), made
when missing. ``--table-only`` makes nothing and scores the runs there. Prints, per sequence,
whether the run completed, what the lenient layer dropped, repaired and skipped, the Car and
Pedestrian 2D/3D MOTA and the camera APE (RMSE, % of the path, Sim(3) and SE(3)).

``--replays DIR`` takes (and makes) the replays there instead of ``WORK/seqs``, so that runs of
several settings share them; ``--config`` is a settings file for the runs (``motslam run
--config``), ``--keep-unmatched-3d`` the precomputed front-end's option of that name (the
PointRCNN boxes no RRC box took become detections of their own).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from motslam.eval import evaluate_results


def run_one(
    kitti_root: Path,
    work: Path,
    seq: str,
    replays: Path | None = None,
    config: Path | None = None,
    keep_unmatched_3d: bool = False,
) -> str | None:
    """Make the replay and the run when missing; the error of a run that failed, or None."""
    from motslam.config_file import load_config
    from motslam.run import run_sequence
    from motslam.sim import generate

    replay = (replays if replays is not None else work / "seqs") / f"replay{seq}"
    if not (replay / "calib.txt").is_file():
        generate("replay", replay, kitti_root=kitti_root, kitti_seq=seq)
    out = work / "runs" / seq
    if (out / "run.json").is_file():
        return None
    try:
        cfg = None if config is None else load_config(config)
        options = {"keep_unmatched_3d": True} if keep_unmatched_3d else {}
        run_sequence(replay, out, frontend="precomputed", progress=False, config=cfg, **options)
    except Exception as err:  # a run that dies is what this measures
        return f"{type(err).__name__}: {err}"
    return None


def _mota(metrics: dict[str, Any], cls: str, mode: str) -> str:
    row = metrics.get("tracking", {}).get(cls, {}).get(mode)
    return "-" if not row else f"{row['mota']:.3f}"


def row_of(work: Path, seq: str, error: str | None) -> str:
    out = work / "runs" / seq
    if error is not None or not (out / "run.json").is_file():
        return f"| {seq} | no ({error or 'not run'}) |" + " |" * 8
    info = json.loads((out / "run.json").read_text())
    states = (out / "states.txt").read_text().split()[1::2]
    frames = info["frames"][1] - info["frames"][0]
    completed = "yes" if len(states) == frames else f"no ({len(states)} of {frames})"
    lenient = info["lenient"]
    dropped = ", ".join(f"{k} {v}" for k, v in lenient["dropped"].items() if v) or "none"
    repaired = ", ".join(f"{k} {v}" for k, v in lenient["repaired"].items() if v) or "none"
    metrics = evaluate_results(out, info["gt_dir"])
    traj = metrics["trajectory"]
    ape = (
        f"{traj['sim3']['ape_m']['rmse']:.3f} / {traj['sim3']['ape_rmse_percent']:.2f} % | "
        f"{traj['se3']['ape_m']['rmse']:.3f} / {traj['se3']['ape_rmse_percent']:.2f} %"
    )
    mota = " | ".join(
        f"{_mota(metrics, c, '2d')} / {_mota(metrics, c, '3d')}" for c in ("Car", "Pedestrian")
    )
    skipped = len(lenient["skipped_frames"])
    return (
        f"| {seq} | {completed} | {frames} | {dropped} | {repaired} | {skipped} | {mota} | "
        f"{ape} | {traj['path_length_m']:.0f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--kitti-root", type=Path, required=True)
    parser.add_argument("--work", type=Path, required=True)
    parser.add_argument("--seqs", nargs="*", default=None)
    parser.add_argument("--table-only", action="store_true")
    parser.add_argument("--replays", type=Path, default=None)
    parser.add_argument("--config", type=Path, default=None)
    parser.add_argument("--keep-unmatched-3d", action="store_true")
    args = parser.parse_args()
    seqs = args.seqs or sorted(p.stem for p in (args.kitti_root / "label_02").glob("*.txt"))
    print(
        "| seq | completed | frames | dropped | repaired | skipped | Car MOTA 2D / 3D | "
        "Ped MOTA 2D / 3D | APE Sim(3) m / % | APE SE(3) m / % | path m |"
    )
    print("|---" * 11 + "|")
    for seq in seqs:
        error = (
            None
            if args.table_only
            else run_one(
                args.kitti_root, args.work, seq, args.replays, args.config, args.keep_unmatched_3d
            )
        )
        print(row_of(args.work, seq, error), flush=True)


if __name__ == "__main__":
    main()
