"""SORT on the real RRC 2D detections of KITTI tracking, scored with 2D CLEAR MOT.

    python examples/eval_sort_rrc.py                      # the sweep and the per-sequence table
    python examples/eval_sort_rrc.py --max-age 3 --min-hits 3 --per-sequence

For every KITTI tracking training sequence in ``../shared/data/kitti_tracking_train`` (0000-0010)
the RRC Car and Pedestrian detections with score >= 0.9 go, frame by frame, through one
class-aware ``motslam._core.SortTracker``. Each frame's output is what sort.py reports: the
confirmed tracks matched (or born) in that frame, with the filter's box. The tracks are scored
against ``label_02`` with :func:`motslam.eval.tracking.clear_mot_sequences` (KITTI devkit
ignore rules, IoU 0.5, class Car; Pedestrian with ``--class Pedestrian``).

The sweep over max_age (the paper's delta), min_hits and persistent confirmation chooses the
defaults of ``SortConfig``: selected on sequences 0000-0005 by MOTA, then checked on 0006-0010.
``--low-score S`` adds ByteTrack's second stage as the engine's ``Config.sort_low_score`` does
(detections from S up to ``--min-score`` only extend tracks); ``--report-missed N`` also reports
a confirmed track, matched at least twice, in its first N missed frames, as
``Config.report_missed_frames`` does.
"""

from __future__ import annotations

import argparse
import itertools
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

import motslam.data as md
from motslam import _core
from motslam.eval.tracking import clear_mot_sequences

SHARED_DATA = Path(
    os.environ.get(
        "MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[1].parent / "shared" / "data"
    )
)
TRACKING = SHARED_DATA / "kitti_tracking_train"
CLASSES = {1: "Car", 2: "Pedestrian"}
SELECT = [f"{i:04d}" for i in range(0, 6)]
CHECK = [f"{i:04d}" for i in range(6, 11)]


def sequence_lengths() -> dict[str, int]:
    """Frame count per sequence from the devkit seqmap (last frame index + 1)."""
    out = {}
    for line in (TRACKING / "evaluate_tracking.seqmap.training").read_text().splitlines():
        name, _, _, last = line.split()
        out[name] = int(last) + 1
    return out


def rrc_stream(seq: str, frames: int, min_score: float) -> list[tuple[Any, Any, Any]]:
    """Per frame (boxes (N, 4), scores (N,), labels (N,)) of the RRC detections kept."""
    frame, box, score, label = [], [], [], []
    for cid, name in CLASSES.items():
        d = md.read_rrc_detections(TRACKING / "rrc_2d_dets" / name / f"{seq}.txt", name)
        keep = (
            (d.score >= min_score) & (d.bbox[:, 2] > d.bbox[:, 0]) & (d.bbox[:, 3] > d.bbox[:, 1])
        )
        frame.append(d.frame[keep])
        box.append(d.bbox[keep])
        score.append(d.score[keep])
        label.append(np.full(int(keep.sum()), cid, dtype=np.int64))
    f_all = np.concatenate(frame)
    b_all, s_all, l_all = np.concatenate(box), np.concatenate(score), np.concatenate(label)
    return [(b_all[f_all == f], s_all[f_all == f], l_all[f_all == f]) for f in range(frames)]


def reported(t: _core.Track, report_missed: int) -> bool:
    """The engine's reporting rule: matched and confirmed, or in its first missed frames."""
    if not t.confirmed:
        return False
    return t.time_since_update == 0 or (t.hits >= 2 and t.time_since_update <= report_missed)


def track(
    stream: Iterable[tuple[Any, Any, Any]],
    config: _core.SortConfig,
    report_missed: int = 0,
    high_score: float = 0.0,
) -> md.TrackingLabels:
    """Run SORT over a stream; the reported tracks as KITTI tracking rows."""
    tracker = _core.SortTracker(config, high_score)
    rows: dict[str, list[Any]] = {"frame": [], "id": [], "type": [], "box": [], "score": []}
    for f, (boxes, scores, labels) in enumerate(stream):
        for t in tracker.update(boxes, scores, labels):
            if not reported(t, report_missed):
                continue
            rows["frame"].append(f)
            rows["id"].append(t.track_id)
            rows["type"].append(CLASSES[t.label])
            rows["box"].append(t.box)
            rows["score"].append(t.score)
    n = len(rows["frame"])
    if n == 0:
        return md.TrackingLabels.empty()
    return md.TrackingLabels(
        frame=np.array(rows["frame"]),
        track_id=np.array(rows["id"]),
        type=np.array(rows["type"]),
        truncated=0.0,
        occluded=0,
        alpha=-10.0,
        bbox=np.array(rows["box"]).reshape(n, 4),
        dims=np.full((n, 3), np.nan),
        location=np.full((n, 3), np.nan),
        ry=np.nan,
        score=np.array(rows["score"]),
    )


def evaluate(
    seqs: list[str],
    config: _core.SortConfig,
    gts: dict[str, md.TrackingLabels],
    streams: dict[str, list[tuple[Any, Any, Any]]],
    class_name: str,
    report_missed: int = 0,
    high_score: float = 0.0,
) -> dict[str, Any]:
    """clear_mot_sequences of SORT with `config` over `seqs`."""
    pairs = {s: (gts[s], track(streams[s], config, report_missed, high_score)) for s in seqs}
    return clear_mot_sequences(pairs, mode="2d", iou_threshold=0.5, class_name=class_name)


def subset(res: dict[str, Any], seqs: list[str]) -> dict[str, Any]:
    """MOTA and ID switches over some of the sequences, from their per-sequence counts
    (MOTA = 1 - (FN + FP + IDSW) / GT over the union, as clear_mot_sequences' overall)."""
    ms = [res["sequences"][s] for s in seqs]
    errors = sum(m["fn"] + m["fp"] + m["id_switches"] for m in ms)
    gt = sum(m["num_gt"] for m in ms)
    return {"mota": 1.0 - errors / gt, "id_switches": sum(m["id_switches"] for m in ms)}


def row(name: str, m: dict[str, Any]) -> str:
    """One table line of a metrics dict."""
    return (
        f"| {name} | {m['mota']:.4f} | {m['motp_iou']:.4f} | {m['id_switches']} | {m['fp']} | "
        f"{m['fn']} | {m['tp']} | {m['num_gt']} | {m['idf1']:.4f} |"
    )


HEADER = (
    "| {} | MOTA | MOTP (IoU) | IDSW | FP | FN | TP | GT | IDF1 |\n"
    "|---|---|---|---|---|---|---|---|---|"
)


def main() -> None:
    """Parse the arguments, run the sweep or one configuration, print markdown tables."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--max-age", type=int, nargs="*", default=[0, 1, 2, 3, 5, 8, 12])
    ap.add_argument("--min-hits", type=int, nargs="*", default=[0, 1, 2, 3, 5])
    ap.add_argument("--persistent", choices=["both", "yes", "no"], default="both")
    ap.add_argument("--iou-threshold", type=float, default=0.3)
    ap.add_argument("--min-score", type=float, default=0.9)
    ap.add_argument("--class", dest="class_name", default="Car")
    ap.add_argument("--per-sequence", action="store_true", help="per-sequence table per delta")
    ap.add_argument("--low-score", type=float, default=None, help="ByteTrack's low stage from")
    ap.add_argument("--report-missed", type=int, default=0, help="missed frames still reported")
    args = ap.parse_args()
    if not (TRACKING / "rrc_2d_dets").is_dir():
        raise SystemExit(f"no KITTI tracking detections at {TRACKING}")

    lengths = sequence_lengths()
    seqs = SELECT + CHECK
    gts = {s: md.read_tracking_labels(TRACKING / "label_02" / f"{s}.txt") for s in seqs}
    low = args.min_score if args.low_score is None else min(args.low_score, args.min_score)
    streams = {s: rrc_stream(s, lengths[s], low) for s in seqs}
    persist = {"both": [False, True], "yes": [True], "no": [False]}[args.persistent]

    results = []
    print(
        f"## Sweep ({args.class_name}, RRC score >= {args.min_score}, low stage from {low}, "
        f"missed frames reported {args.report_missed}, IoU 0.5)\n"
    )
    print(
        "| max_age | min_hits | persistent | MOTA 0000-0005 | IDSW | MOTA 0006-0010 | IDSW "
        "| MOTA all | MOTP all | IDSW all | IDF1 all |\n" + "|---" * 11 + "|"
    )
    for max_age, min_hits, persistent in itertools.product(args.max_age, args.min_hits, persist):
        if min_hits == 0 and persistent and False in persist:
            continue  # with min_hits 0 every track is confirmed: persistence changes nothing
        cfg = _core.SortConfig(
            iou_threshold=args.iou_threshold,
            max_age=max_age,
            min_hits=min_hits,
            persistent_confirmation=persistent,
        )
        high = args.min_score if low < args.min_score else 0.0
        res = evaluate(seqs, cfg, gts, streams, args.class_name, args.report_missed, high)
        sel = subset(res, SELECT)
        chk = subset(res, CHECK)
        o = res["overall"]
        results.append((sel["mota"], max_age, min_hits, persistent, res))
        print(
            f"| {max_age} | {min_hits} | {persistent} | {sel['mota']:.4f} | {sel['id_switches']} "
            f"| {chk['mota']:.4f} | {chk['id_switches']} | {o['mota']:.4f} | {o['motp_iou']:.4f} "
            f"| {o['id_switches']} | {o['idf1']:.4f} |",
            flush=True,
        )
    best = max(results, key=lambda r: r[0])
    print(
        f"\nbest on 0000-0005: max_age={best[1]} min_hits={best[2]} persistent={best[3]} "
        f"(MOTA {best[0]:.4f})"
    )
    if args.per_sequence:
        for _, max_age, min_hits, persistent, res in results:
            print(f"\n### max_age={max_age} min_hits={min_hits} persistent={persistent}\n")
            print(HEADER.format("sequence"))
            for s in seqs:
                print(row(s, res["sequences"][s]))
            print(row("overall", res["overall"]))


if __name__ == "__main__":
    main()
