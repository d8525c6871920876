"""KITTI tracking evaluation as AB3DMOT counts it: hand-counted cases and AB3DMOT's own figures."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from label_rows import labels_from_rows

from motslam.data import TrackingLabels, read_tracking_labels
from motslam.eval import clear_mot
from motslam.eval.kitti_mot import AB3DMOT_CAR_SCORE_CUT, KittiMot, kitti_mot

SHARED_DATA = Path(
    os.environ.get(
        "MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[2].parent / "shared" / "data"
    )
)
TRACKING = SHARED_DATA / "kitti_tracking_train"
AB3DMOT = TRACKING / "ab3dmot_pointrcnn_car"
SEQS = [f"{i:04d}" for i in range(11)]

A = [100, 100, 200, 200]  # car 1
B = [400, 100, 500, 200]  # car 2
B_SHIFTED = [420, 100, 520, 200]  # IoU 80/120 with B
SIDE = [700, 100, 800, 200]  # where the van and the truncated car stand


def hand_pair() -> tuple[TrackingLabels, TrackingLabels]:
    """Four frames of two cars with every KITTI rule at work once; the counts are worked out
    in :func:`test_hand_counted_pair`."""
    gt, hyp = [], []
    for f in range(4):
        gt += [dict(frame=f, track_id=1, bbox=A), dict(frame=f, track_id=2, bbox=B)]
    gt.append(dict(frame=0, track_id=3, type="Van", bbox=SIDE))
    gt.append(dict(frame=1, track_id=4, truncated=1, bbox=SIDE))
    gt.append(dict(frame=2, type="DontCare", bbox=[900, 100, 1000, 200]))
    # car 1: track 10 in frames 0-1, then track 11 (one switch between matched frames)
    hyp += [dict(frame=f, track_id=10 if f < 2 else 11, bbox=A, score=0.9) for f in range(4)]
    # car 2: track 20 in frame 0, missed twice, then re-found by track 21 (no switch: a gap)
    hyp.append(dict(frame=0, track_id=20, bbox=B_SHIFTED, score=0.9))
    hyp.append(dict(frame=1, track_id=20, bbox=[1000, 300, 1100, 400], score=0.3, type="Van"))
    hyp.append(dict(frame=3, track_id=21, bbox=B_SHIFTED, score=0.9))
    hyp.append(dict(frame=0, track_id=30, bbox=SIDE, score=0.9))  # on the van: ignored TP
    hyp.append(dict(frame=1, track_id=40, bbox=SIDE, score=0.9))  # on the truncated car
    hyp.append(dict(frame=2, track_id=50, bbox=[910, 110, 990, 190], score=0.9))  # DontCare
    hyp.append(dict(frame=3, track_id=51, bbox=[600, 300, 700, 320], score=0.9))  # 20 px high
    hyp.append(dict(frame=3, track_id=60, bbox=[600, 100, 700, 200], score=0.2))  # FP
    return labels_from_rows(gt), labels_from_rows(hyp)


def test_hand_counted_pair() -> None:
    gt, hyp = hand_pair()
    m = kitti_mot(gt, hyp, mode="2d")
    # frame 0: A, B (IoU 2/3), van (ignored TP); frame 1: A, truncated car (ignored TP), B
    # missed, the Van-typed row 20 unmatched and dropped; frame 2: A, B missed, the DontCare
    # row dropped; frame 3: A, B, the low row dropped, track 60 a false positive
    assert (m["tp"], m["ignored_tp"], m["fp"], m["fn"]) == (8, 2, 1, 2)
    assert (m["num_gt"], m["num_hypotheses"], m["ignored_hypotheses"]) == (8, 12, 3)
    assert (m["id_switches"], m["fragmentations"]) == (1, 2)
    assert m["mota"] == pytest.approx(1 - (2 + 1 + 1) / 8)
    # MOTP over all 8 matches, the two on ignored ground truth included
    assert m["motp"] == pytest.approx((6 + 2 * 80 / 120) / 8)
    assert (m["mostly_tracked"], m["partially_tracked"], m["mostly_lost"]) == (0.5, 0.5, 0.0)
    # motmetrics' CLEAR MOT on the same pair: car 2 re-found by another track is a switch
    # there, and its MOTP leaves the ignored pairs out
    c = clear_mot(gt, hyp, mode="2d")
    assert (c["id_switches"], c["fp"], c["fn"]) == (2, 1, 2)
    assert c["motp_iou"] == pytest.approx((4 + 2 * 80 / 120) / 6)


def test_track_score_threshold_uses_the_track_mean() -> None:
    gt, hyp = hand_pair()
    # track 60 (0.2) goes at 0.5; track 20 scores (0.9 + 0.3) / 2 = 0.6 and stays
    m = kitti_mot(gt, hyp, mode="2d", min_track_score=0.5)
    assert (m["fp"], m["fn"], m["id_switches"]) == (0, 2, 1)
    assert m["mota"] == pytest.approx(1 - 3 / 8)
    # at 0.7 track 20 goes too: car 2 is missed in frame 0 as well
    m = kitti_mot(gt, hyp, mode="2d", min_track_score=0.7)
    assert (m["fp"], m["fn"], m["tp"]) == (0, 3, 7)
    no_score = hyp.select(np.ones(len(hyp), bool))
    no_score.score[:] = np.nan
    with pytest.raises(ValueError, match="without a score"):
        kitti_mot(gt, no_score, mode="2d", min_track_score=0.5)


def box3d_row(frame: int, track_id: int, x: float) -> dict:
    """A car 4 m long (along x), 2 m wide, 1.5 m high at ``x``: two such boxes ``dx`` apart
    overlap by IoU (4 - dx) / (4 + dx)."""
    return dict(
        frame=frame, track_id=track_id, location=[x, 1.6, 20.0], dims=[1.5, 2.0, 4.0], ry=0.0
    )


def test_matching_takes_the_most_pairs_first() -> None:
    # g1 at x 0, g2 at 3; h1 at 0.8 overlaps g1 by 3.2/4.8 and g2 by 1.8/6.2, h2 at -2 overlaps
    # g1 by 2/6: the largest summed IoU is g1-h1 alone (0.667 > 0.333 + 0.290), the devkit's
    # assignment pairs both
    gt = labels_from_rows([box3d_row(0, 1, 0.0), box3d_row(0, 2, 3.0)])
    hyp = labels_from_rows([box3d_row(0, 11, 0.8), box3d_row(0, 12, -2.0)])
    m = kitti_mot(gt, hyp, mode="3d")
    assert (m["tp"], m["fp"], m["fn"]) == (2, 0, 0)
    assert m["motp"] == pytest.approx((2 / 6 + 1.8 / 6.2) / 2)
    # were g1 a van, the pairing decides what is dropped: h1 goes with g2 (a true positive),
    # h2 with the van (an ignored one)
    m = kitti_mot(
        labels_from_rows([dict(box3d_row(0, 1, 0.0), type="Van"), box3d_row(0, 2, 3.0)]),
        hyp,
        mode="3d",
    )
    assert (m["tp"], m["ignored_tp"], m["fp"], m["fn"], m["num_gt"]) == (2, 1, 0, 0, 1)
    # a pair right at the threshold matches: dx 2.4 gives IoU 1.6 / 6.4 = 0.25
    m = kitti_mot(gt.select([0]), labels_from_rows([box3d_row(0, 11, 2.4)]), mode="3d")
    assert (m["tp"], m["fp"]) == (1, 0)
    # a row without a 3D box makes no 3D claim it could match with
    no_box = labels_from_rows([dict(box3d_row(0, 11, 0.0), dims=[-1.0, -1.0, -1.0])])
    assert kitti_mot(gt.select([0]), no_box, mode="3d")["tp"] == 0


def test_sweep_by_hand() -> None:
    # two cars over two frames, tracked exactly (scores 0.9 and 0.8), and a false track with
    # the highest score (0.95); the matches' scores 0.9 0.9 0.8 0.8 over 4 objects sample the
    # thresholds 0.9, 0.8, 0.8 at recall 1/40, 2/40, 3/40 (with 4 objects a match advances the
    # sampled recall one step at most)
    gt_rows, hyp_rows = [], []
    for f in range(2):
        gt_rows += [dict(frame=f, track_id=1, bbox=A), dict(frame=f, track_id=2, bbox=B)]
        hyp_rows += [
            dict(frame=f, track_id=10, bbox=A, score=0.9),
            dict(frame=f, track_id=20, bbox=B, score=0.8),
            dict(frame=f, track_id=30, bbox=SIDE, score=0.95),
        ]
    ev = KittiMot({"s": (labels_from_rows(gt_rows), labels_from_rows(hyp_rows))}, mode="2d")
    sw = ev.sweep(score_cut=0.85)
    assert [p["threshold"] for p in sw["curve"]] == [0.9, 0.8, 0.8]
    assert [p["recall_point"] for p in sw["curve"]] == pytest.approx([0.025, 0.05, 0.075])
    # at 0.9: 2 TP, 2 FP, 2 FN -> MOTA 0, sMOTA 1 - (4 - 0.975 * 4) / (0.025 * 4) = 0; at 0.8
    # all tracks: MOTA 1 - 2/4, sMOTA clipped to 1
    assert [p["mota"] for p in sw["curve"]] == pytest.approx([0.0, 0.5, 0.5])
    assert [p["smota"] for p in sw["curve"]] == pytest.approx([0.0, 1.0, 1.0], abs=1e-9)
    assert sw["samota"] == pytest.approx(2 / 40)
    assert sw["amota"] == pytest.approx(1 / 40)
    assert sw["amotp"] == pytest.approx(3 / 40)
    assert (sw["best"]["threshold"], sw["best"]["mota"]) == (0.8, 0.5)
    assert (sw["fixed"]["fp"], sw["fixed"]["fn"], sw["fixed"]["mota"]) == (2, 2, 0.0)


def test_bad_arguments_raise() -> None:
    gt, hyp = hand_pair()
    with pytest.raises(ValueError, match="mode"):
        KittiMot({"s": (gt, hyp)}, mode="bev")
    with pytest.raises(ValueError, match="iou_threshold"):
        KittiMot({"s": (gt, hyp)}, iou_threshold=0.0)
    with pytest.raises(ValueError, match="sequences"):
        KittiMot({})
    # a row without a track id is no hypothesis (the devkit skips it)
    untracked = labels_from_rows([dict(frame=0, track_id=-1, bbox=A)])
    assert kitti_mot(gt, untracked, mode="2d")["num_hypotheses"] == 0
    twice = labels_from_rows([dict(frame=0, track_id=5, bbox=A), dict(frame=0, track_id=5, bbox=B)])
    with pytest.raises(ValueError, match="hyp: track ids must be unique"):
        kitti_mot(gt, twice, mode="2d")


needs_ab3dmot = pytest.mark.skipif(
    not (AB3DMOT / "all_tracks").is_dir(),
    reason=f"shared data with AB3DMOT's tracks not found at {AB3DMOT}",
)


def _pairs(sub: str) -> dict[str, tuple[TrackingLabels, TrackingLabels]]:
    return {
        s: (
            read_tracking_labels(TRACKING / "label_02" / f"{s}.txt"),
            read_tracking_labels(AB3DMOT / sub / f"{s}.txt"),
        )
        for s in SEQS
    }


@pytest.fixture(scope="module")
def ab3dmot_3d() -> KittiMot:
    return KittiMot(_pairs("all_tracks"), mode="3d")


@needs_ab3dmot
def test_reproduces_ab3dmot_3d(ab3dmot_3d: KittiMot) -> None:
    """AB3DMOT's evaluator on its own tracks (docs/experiments.md, issue 18): all tracks MOTA
    65.99, MOTP 79.30, FP 2681, FN 1502 of 12,299 objects, no switch; its score cut 3.240738
    MOTA 79.27, MOTP 79.94, FP 762, FN 1787."""
    m = ab3dmot_3d.evaluate()["overall"]
    assert (m["fp"], m["fn"], m["id_switches"], m["num_gt"]) == (2681, 1502, 0, 12299)
    assert round(100 * m["mota"], 2) == 65.99
    assert round(100 * m["motp"], 2) == 79.30
    m = ab3dmot_3d.evaluate(AB3DMOT_CAR_SCORE_CUT)["overall"]
    assert (m["fp"], m["fn"], m["id_switches"], m["num_gt"]) == (762, 1787, 0, 12299)
    assert round(100 * m["mota"], 2) == 79.27
    assert round(100 * m["motp"], 2) == 79.94
    per_seq = ab3dmot_3d.evaluate(AB3DMOT_CAR_SCORE_CUT)["sequences"]
    # the weakest and strongest sequences under the cut
    assert round(100 * per_seq["0002"]["mota"], 1) == 38.0
    assert round(100 * per_seq["0006"]["mota"], 1) == 94.4


@needs_ab3dmot
def test_reproduces_ab3dmot_score_cut_files_and_2d() -> None:
    # the score_cut files hold the same rows rounded to 2 decimals: same counts, MOTP 79.92
    cut = KittiMot(_pairs("score_cut_3.24"), mode="3d").evaluate()["overall"]
    assert (cut["fp"], cut["fn"], cut["id_switches"]) == (762, 1787, 0)
    assert round(100 * cut["mota"], 2) == 79.27
    assert round(100 * cut["motp"], 2) == 79.92
    assert round(100 * kitti_2d("all_tracks")["mota"], 2) == 65.35
    assert round(100 * kitti_2d("score_cut_3.24")["mota"], 2) == 78.69


def kitti_2d(sub: str) -> dict:
    return KittiMot(_pairs(sub), mode="2d").evaluate()["overall"]


@needs_ab3dmot
def test_sweep_of_ab3dmot_tracks_is_consistent(ab3dmot_3d: KittiMot) -> None:
    sw = ab3dmot_3d.sweep(score_cut=AB3DMOT_CAR_SCORE_CUT)
    # the fixed threshold is the score cut's evaluation; the all-tracks one the first table row
    assert round(100 * sw["fixed"]["mota"], 2) == 79.27
    assert round(100 * sw["all_tracks"]["mota"], 2) == 65.99
    curve = sw["curve"]
    thresholds = [p["threshold"] for p in curve]
    assert thresholds == sorted(thresholds, reverse=True)
    # the measured recall grows with the sampled one and stays near it (a track's whole life
    # enters at its mean score, so recall jumps past the sampled position)
    recalls = np.array([p["recall"] for p in curve])
    assert np.all(np.diff(recalls) >= 0)
    points = np.array([p["recall_point"] for p in curve])
    assert np.all(np.abs(recalls - points) < 0.07)
    assert sw["amota"] == pytest.approx(sum(p["mota"] for p in curve) / 40)
    assert sw["samota"] == pytest.approx(sum(p["smota"] for p in curve) / 40)
    best = max(curve, key=lambda p: p["mota"])
    assert sw["best"]["mota"] == pytest.approx(best["mota"])
    # the best is over the sampled thresholds only: AB3DMOT's cut (3.24) lies between two
    assert round(100 * sw["best"]["mota"], 2) == 78.66
    # measured here (docs/experiments.md): AB3DMOT reports sAMOTA on its val split only
    assert round(100 * sw["samota"], 2) == 87.36
    assert round(100 * sw["amota"], 2) == 39.87
    assert round(100 * sw["amotp"], 2) == 74.47
