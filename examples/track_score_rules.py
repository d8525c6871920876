"""Compare rules for the score column of ``tracks.txt`` on a run's tracks.

``tracks.txt`` holds each track's running mean detection score
(:func:`motslam.tracks.track_confidence`); the frame's own detection score is recovered from two
consecutive means of a track, and the mean over the track's whole life from those. The three
rules are then scored against the sequence's labels with AB3DMOT's sweep (sAMOTA, AMOTA, AMOTP,
best MOTA; 3D IoU 0.25; it averages a track's rows itself) and KITTI AP_3D, which ranks the rows
by the score (docs/experiments.md, "KITTI 3D MOT evaluation (issue 18)")::

    python examples/track_score_rules.py RUN_DIR SEQ_DIR
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from motslam.data import TrackingLabels, read_tracking_labels
from motslam.eval import kitti_ap
from motslam.eval.kitti_mot import KittiMot


def frame_scores(tracks: TrackingLabels) -> np.ndarray:
    """Each row's own detection score from the running means (rows in frame order)."""
    out = np.empty(len(tracks))
    for tid in np.unique(tracks.track_id):
        rows = np.flatnonzero(tracks.track_id == tid)
        means = tracks.score[rows]
        k = np.arange(1, len(rows) + 1)
        totals = means * k
        out[rows] = np.diff(totals, prepend=0.0)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="a motslam run folder (tracks.txt)")
    parser.add_argument("seq_dir", type=Path, help="its sequence folder (label_02.txt)")
    args = parser.parse_args()
    gt = read_tracking_labels(args.seq_dir / "label_02.txt")
    tracks = read_tracking_labels(args.run_dir / "tracks.txt").sorted()
    tracks = tracks.select(tracks.type == "Car")
    frame = frame_scores(tracks)
    whole = np.empty(len(tracks))
    for tid in np.unique(tracks.track_id):
        rows = tracks.track_id == tid
        whole[rows] = frame[rows].mean()
    rules = {
        "running mean (tracks.txt)": tracks.score.copy(),
        "frame's detection": frame,
        "whole-life mean": whole,
    }
    print("rule                       sAMOTA  AMOTA  AMOTP  best MOTA  AP_3D E/M/H")
    for name, score in rules.items():
        hyp = tracks.select(np.ones(len(tracks), bool))
        hyp.score[:] = score
        hyp3 = hyp.select(hyp.has_box3d)
        sw = KittiMot({"s": (gt, hyp3)}, mode="3d").sweep()
        ap = kitti_ap(gt, hyp3, "Car", metric="3d")
        print(
            f"{name:26s} {100 * sw['samota']:6.2f} {100 * sw['amota']:6.2f} "
            f"{100 * sw['amotp']:6.2f} {100 * sw['best']['mota']:10.2f}  "
            f"{ap['easy']:.2f}/{ap['moderate']:.2f}/{ap['hard']:.2f}"
        )


if __name__ == "__main__":
    main()
