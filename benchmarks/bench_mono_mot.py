"""The monocular path's Car tracking (issue 18, part 4): synthetic scenarios x seeds with the
oracle front-end (the fitted RRC/FCOS3D-like noise), pooled, with where the misses come from.

Usage:
    .venv/bin/python benchmarks/bench_mono_mot.py [--scenarios urban parked highway]
        [--seeds 0 1 2 3 4] [--frames 100] [--workdir /tmp/motslam_mono_mot]
        [--set FIELD=VALUE ...]

Each scenario x seed is rendered once into ``--workdir`` (sequence seed = oracle seed) and run
frame by frame in ``motslam`` mode with the default :class:`motslam.Config` and any ``--set``
fields (``--set min_detection_score=0.8``). Printed, pooled over every run: the paper's CLEAR MOT
(motmetrics after TrackEval's KITTI preprocessing; 2D IoU 0.5, 3D IoU 0.25), the KITTI rules as
AB3DMOT's evaluator counts them (:mod:`motslam.eval.kitti_mot`), and
:func:`motslam.eval.miss_breakdown.miss_breakdown` of the 2D misses, and
:func:`motslam.eval.box3d_breakdown.box3d_breakdown` of the 3D boxes of the 2D-matched rows (by
pose source and range, beside the raw detections). The reported rows are the
confirmed tracks, as ``motslam run`` writes them; the engine runs with
``report_tentative_objects`` on only so that the breakdown sees the tentative tracks.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from motslam.config_file import config_from_dict, settings_from_pairs
from motslam.data import Sequence, TrackingLabels
from motslam.eval.box3d_breakdown import Box3dBreakdown, ReportedBoxes, box3d_breakdown
from motslam.eval.kitti_mot import KittiMot
from motslam.eval.miss_breakdown import FrameTrace, MissBreakdown, miss_breakdown
from motslam.eval.tracking import clear_mot_sequences
from motslam.frontends import OracleFrontend
from motslam.labels import CLASS_IDS
from motslam.sim import generate
from motslam.system import Config, System
from motslam.tracks import TrackLog, object_box3d


def run_one(seq_dir: Path, seed: int, overrides: dict[str, Any]) -> tuple[TrackingLabels, dict]:
    """Step the system over one sequence; its confirmed rows and the per-frame traces."""
    seq = Sequence(seq_dir)
    frontend = OracleFrontend(seq, seed=seed)
    config = config_from_dict(overrides, base=Config(camera=seq.camera))
    config.report_tentative_objects = True  # the breakdown's "unconfirmed" cause
    system = System(config)
    log = TrackLog()
    traces: dict[int, FrameTrace] = {}
    boxes3d: dict[int, ReportedBoxes] = {}
    for i in range(len(frontend)):
        frame = frontend[i]
        result = system.step(frame)
        confirmed = [o for o in result.objects if o.confirmed]
        log.add(i, confirmed, result.T_wc)
        d = frame.detections
        traces[i] = FrameTrace(
            boxes=np.asarray(d.boxes, np.float64).reshape(-1, 4),
            scores=np.asarray(d.scores, np.float64),
            labels=np.asarray(d.labels, np.int64),
            object_detection=[int(o.detection_index) for o in result.objects],
            object_confirmed=[bool(o.confirmed) for o in result.objects],
            reported=np.asarray([o.box for o in confirmed], np.float64).reshape(-1, 4),
        )
        cars = [o for o in confirmed if o.label == CLASS_IDS["Car"]]
        raw = np.asarray(d.boxes3d, np.float64).reshape(-1, 7)
        none = np.full(7, np.nan)
        boxes3d[i] = ReportedBoxes(
            boxes=np.asarray([o.box for o in cars], np.float64).reshape(-1, 4),
            boxes3d=np.asarray([_box3d_or_nan(o, result.T_wc) for o in cars], np.float64).reshape(
                -1, 7
            ),
            raw3d=np.asarray(
                [raw[o.detection_index] if o.detection_index >= 0 else none for o in cars],
                np.float64,
            ).reshape(-1, 7),
            sources=[str(o.pose_source) for o in cars],
        )
    info = {"traces": traces, "boxes3d": boxes3d, "min_score": config.min_detection_score}
    return log.labels(), info


def _box3d_or_nan(obj: Any, T_wc: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """The object's reported KITTI box in the frame's camera, NaN when it has none."""
    box = object_box3d(obj, T_wc)
    return np.full(7, np.nan) if box is None else box


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--scenarios", nargs="+", default=["urban", "parked", "highway"])
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    p.add_argument("--frames", type=int, default=100)
    p.add_argument("--workdir", type=Path, default=Path("/tmp/motslam_mono_mot"))
    p.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE")
    args = p.parse_args()
    try:
        overrides = settings_from_pairs(args.set)
    except ValueError as err:
        p.error(str(err))
    pairs: dict[str, tuple[TrackingLabels, TrackingLabels]] = {}
    breakdown = MissBreakdown()
    breakdown3d = Box3dBreakdown()
    start = time.perf_counter()
    for scenario in args.scenarios:
        for seed in args.seeds:
            name = f"{scenario}-{seed}"
            seq_dir = args.workdir / f"{name}-{args.frames}"
            if not (seq_dir / "label_02.txt").is_file():
                generate(scenario, seq_dir, frames=args.frames, seed=seed)
            hyp, info = run_one(seq_dir, seed, overrides)
            gt = Sequence(seq_dir).labels
            assert gt is not None
            pairs[name] = (gt, hyp)
            breakdown.add(
                miss_breakdown(gt, info["traces"], CLASS_IDS["Car"], min_score=info["min_score"])
            )
            breakdown3d.add(box3d_breakdown(gt, info["boxes3d"]))
            print(f"{name}: {len(hyp)} rows ({time.perf_counter() - start:.0f} s)", flush=True)
    print(f"\n{len(pairs)} runs, {args.frames} frames each, --set {' '.join(args.set) or '(none)'}")
    print("\n| metric (Car, pooled) | MOTA 2D | MOTA 3D | FP 2D | FN 2D | FP 3D | FN 3D | IDS 2D |")
    print("|---|---|---|---|---|---|---|---|")
    c2 = clear_mot_sequences(pairs, "2d")["overall"]
    c3 = clear_mot_sequences(pairs, "3d")["overall"]
    print(
        f"| CLEAR MOT (the paper's) | {c2['mota']:.4f} | {c3['mota']:.4f} | {c2['fp']} | "
        f"{c2['fn']} | {c3['fp']} | {c3['fn']} | {c2['id_switches']} |"
    )
    k2 = KittiMot(pairs, "2d").evaluate()["overall"]
    k3 = KittiMot(pairs, "3d").evaluate()["overall"]
    print(
        f"| KITTI rules (AB3DMOT's evaluator) | {k2['mota']:.4f} | {k3['mota']:.4f} | "
        f"{k2['fp']} | {k2['fn']} | {k3['fp']} | {k3['fn']} | {k2['id_switches']} |"
    )
    print("\n2D misses by cause (miss_breakdown, IoU 0.5):\n")
    print(breakdown.table())
    print("\n3D boxes of the 2D-matched rows (box3d_breakdown, 3D IoU 0.25):\n")
    print(breakdown3d.table())


if __name__ == "__main__":
    main()
