"""The object evaluation of issue 5: the system's 3D boxes and the raw input detections,
collected per frame and scored with AP_bv / AP_3D and CLEAR MOT against the ground truth."""

from __future__ import annotations

import numpy as np
import pytest
from object_standins import gt_detections, gt_objects, tracked_rows

import motslam.sim
from motslam.data import Sequence, TrackingLabels
from motslam.eval.objects import (
    UNMATCHED_ID_BASE,
    ObjectBoxLog,
    centre_errors,
    detection_rows,
    detections_on_rows,
    frames_of,
    score_objects,
)
from motslam.frame import Detections

FRAMES = 8


@pytest.fixture(scope="module")
def seq(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    root = tmp_path_factory.mktemp("evalobj") / "seq"
    return Sequence(motslam.sim.generate("urban", root, frames=FRAMES, width=621, height=188))


def _offsets(seq: Sequence, f: int, sd: float, seed: int) -> np.ndarray:
    """Random 3D box errors: centre x/z with sd ``sd`` m, yaw with sd 0.3 rad."""
    n = len(tracked_rows(seq, f))
    rng = np.random.default_rng([seed, f])
    out = np.zeros((n, 7))
    out[:, [0, 2]] = rng.normal(0.0, sd, (n, 2))
    out[:, 6] = rng.normal(0.0, 0.3, n)
    return out


def _collect(seq: Sequence, sd: float = 0.0) -> ObjectBoxLog:
    assert seq.poses is not None
    log = ObjectBoxLog()
    for f in range(FRAMES):
        offset = _offsets(seq, f, sd, 1) if sd > 0 else None
        log.add(f, gt_detections(seq, f, offset), gt_objects(seq, f), seq.poses[f])
    return log


def _gt(seq: Sequence) -> TrackingLabels:
    assert seq.labels is not None
    return frames_of(seq.labels, range(FRAMES))


def test_ground_truth_fed_as_detections_scores_perfectly(seq: Sequence) -> None:
    log = _collect(seq)
    gt = _gt(seq)
    for hyp in (log.system, log.detections):
        res = score_objects({"seq": (gt, hyp)}, ap_sampling="exact")
        for key in ("ap_bev", "ap_3d"):
            levels = [k for k in ("easy", "moderate", "hard") if res[key]["num_gt"][k] > 0]
            assert levels and all(res[key][k] == pytest.approx(100.0) for k in levels), res[key]
        for key in ("mot_3d", "mot_2d"):
            overall = res[key]["overall"]
            assert overall["mota"] == pytest.approx(1.0) and overall["tp"] > 10, overall
            assert overall["id_switches"] == 0
        assert res["num_rows"] == res["num_rows_3d"]
    assert log.system.extra["pose_source"].tolist() == ["optimized"] * len(log.system)
    # Raw detections carry the ids of the objects matched to them.
    assert log.detections.track_id.tolist() == log.system.track_id.tolist()
    cars = log.system.type == "Car"
    assert np.all(centre_errors(gt, log.system)[cars] < 1e-6)
    assert np.all(np.isnan(centre_errors(gt, log.system)[~cars]))


def test_noisy_detections_score_lower(seq: Sequence) -> None:
    gt = _gt(seq)
    res = score_objects({"seq": (gt, _collect(seq, sd=1.5).detections)})
    assert res["ap_3d"]["moderate"] < 80.0, res["ap_3d"]
    assert res["ap_bev"]["moderate"] < 90.0, res["ap_bev"]
    assert res["mot_3d"]["overall"]["mota"] < 0.8
    # 2D boxes are untouched: 2D MOT stays perfect.
    assert res["mot_2d"]["overall"]["mota"] == pytest.approx(1.0)
    err = centre_errors(gt, _collect(seq, sd=1.5).detections)
    # |(dx, dz)| with sd 1.5 m each: median 1.5 * sqrt(2 ln 2) = 1.77 m
    assert 1.0 < np.nanmedian(err) < 2.5


def test_detection_rows_keep_what_the_system_saw() -> None:
    """Scores below 0.9 dropped, NaN 3D boxes become 'not given', unmatched ids are unique."""
    det = Detections(
        boxes=np.array([[0, 0, 10, 40], [5, 5, 20, 50], [1, 1, 30, 60]], dtype=np.float64),
        scores=np.array([0.95, 0.5, 0.92]),
        labels=np.array([1, 1, 2], dtype=np.int32),
        boxes3d=np.array(
            [[1.0, 1.5, 10.0, 1.5, 1.6, 4.0, 0.2], [np.nan] * 7, [np.nan] * 7], dtype=np.float64
        ),
    )
    rows = detection_rows(3, det)
    assert rows.type.tolist() == ["Car", "Pedestrian"]
    assert rows.has_box3d.tolist() == [True, False]
    assert rows.track_id.tolist() == [UNMATCHED_ID_BASE + 3000, UNMATCHED_ID_BASE + 3002]
    assert rows.alpha[0] == pytest.approx(0.2 - np.arctan2(1.0, 10.0))
    assert rows.dims[1].tolist() == [-1, -1, -1] and rows.alpha[1] == -10
    assert len(detection_rows(0, Detections())) == 0


def test_score_objects_needs_a_sequence() -> None:
    with pytest.raises(ValueError, match="sequences: expected at least one"):
        score_objects({})


def test_detections_on_rows_puts_the_raw_boxes_on_the_systems_rows(seq: Sequence) -> None:
    """Each system row takes the 3D box of the raw detection carrying its track id in its
    frame; a row whose track no raw detection carries gets KITTI's 'not given' values."""
    log = _collect(seq, sd=0.5)
    system, raw = log.system, log.detections
    assert len(system) > 0
    # Move the system's boxes away so a copy is told from a pass-through.
    system.location[:, 0] += 3.0
    system.track_id[0] = 999_999  # a track no raw detection has
    on_rows = detections_on_rows(system, raw)
    assert len(on_rows) == len(system)
    assert on_rows.frame.tolist() == system.frame.tolist()
    assert not on_rows.has_box3d[0] and on_rows.ry[0] == -10
    key = {
        (int(f), int(t)): i for i, (f, t) in enumerate(zip(raw.frame, raw.track_id, strict=True))
    }
    for i in range(1, len(system)):
        j = key[(int(system.frame[i]), int(system.track_id[i]))]
        np.testing.assert_array_equal(on_rows.location[i], raw.location[j])
        np.testing.assert_array_equal(on_rows.dims[i], raw.dims[j])
        assert on_rows.ry[i] == raw.ry[j] and on_rows.score[i] == raw.score[j]
    # The raw boxes on the system's rows score as the raw boxes do (here the same rows).
    s_rows = score_objects({"s": (_gt(seq), on_rows.select(np.arange(len(on_rows)) > 0))})
    s_raw = score_objects({"s": (_gt(seq), raw)})
    assert s_rows["ap_bev"]["moderate"] <= s_raw["ap_bev"]["moderate"] + 1e-9
    assert s_rows["ap_bev"]["moderate"] > 0.5 * s_raw["ap_bev"]["moderate"]
