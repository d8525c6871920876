"""HOTA by TrackEval under the KITTI rules: hand-computed cases and real labels."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from label_rows import labels_from_rows

from motslam.data import TrackingLabels, read_tracking_labels
from motslam.eval.hota import hota_kitti

pytest.importorskip("trackeval", reason="HOTA needs trackeval (scripts/install.sh installs it)")

SHARED_DATA = Path(
    os.environ.get(
        "MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[2].parent / "shared" / "data"
    )
)
LABELS = SHARED_DATA / "kitti_tracking_train" / "label_02"
CAR = [100, 100, 200, 200]


def one_car() -> list[dict]:
    return [dict(frame=f, track_id=1, bbox=CAR) for f in range(4)]


def test_id_switch_halves_association() -> None:
    gt = labels_from_rows(one_car())
    # exact boxes, track 10 in frames 0-1 and track 11 in frames 2-3: every detection is a
    # true positive at every localisation threshold (DetA 1), and each true positive's
    # track shares 2 of the object's 4 frames (AssA 2/4), so HOTA = sqrt(1 * 0.5)
    hyp = labels_from_rows([dict(r, track_id=10 if r["frame"] < 2 else 11) for r in one_car()])
    m = hota_kitti({"s": (gt, hyp)})["overall"]
    assert m["deta"] == pytest.approx(1.0)
    assert m["assa"] == pytest.approx(0.5)
    assert m["hota"] == pytest.approx(0.5**0.5)
    assert m["loca"] == pytest.approx(1.0)
    # IDF1: the object's best track explains 2 of its 4 frames; the other track's 2 rows are
    # ID false positives
    assert (m["idtp"], m["idfn"], m["idfp"]) == (2, 2, 2)
    # a false track in an empty part of frame 0: DetA 4/5; a track on a van is dropped
    fp = labels_from_rows([dict(frame=0, track_id=20, bbox=[600, 100, 700, 200])])
    van_gt = labels_from_rows([*one_car(), dict(frame=0, track_id=2, type="Van", bbox=CAR)])
    van_gt.bbox[-1] = [800, 100, 900, 200]
    on_van = labels_from_rows([dict(frame=0, track_id=30, bbox=[800, 100, 900, 200])])
    both = TrackingLabels.concatenate([hyp, fp, on_van])
    m = hota_kitti({"s": (van_gt, both)})["overall"]
    assert m["deta"] == pytest.approx(4 / 5)
    assert m["hota"] == pytest.approx((4 / 5 * 0.5) ** 0.5)


def test_sequences_combine_and_bad_input() -> None:
    gt = labels_from_rows(one_car())
    res = hota_kitti({"a": (gt, gt), "b": (gt, labels_from_rows([]))})
    assert res["sequences"]["a"]["hota"] == pytest.approx(1.0)
    assert res["sequences"]["b"]["hota"] == pytest.approx(0.0)
    # over both: half the objects' detections found, each associated perfectly
    assert res["overall"]["deta"] == pytest.approx(0.5)
    assert res["overall"]["assa"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="class_name"):
        hota_kitti({"a": (gt, gt)}, class_name="Cyclist")
    with pytest.raises(ValueError, match="plain file name"):
        hota_kitti({"../a": (gt, gt)})


@pytest.mark.skipif(not LABELS.is_dir(), reason=f"no KITTI tracking labels at {LABELS}")
def test_real_labels_against_themselves_and_without_some_objects() -> None:
    gt = read_tracking_labels(LABELS / "0000.txt")
    hyp = gt.select(gt.type != "DontCare")
    assert hota_kitti({"0000": (gt, hyp)})["overall"]["hota"] == pytest.approx(1.0)
    # the objects with odd ids left out: the others stay associated perfectly, and DetA is
    # the share of the evaluated car boxes (not truncated, occlusion <= 2) that remain
    kept = hyp.track_id % 2 == 0
    m = hota_kitti({"0000": (gt, hyp.select(kept))})["overall"]
    assert m["assa"] == pytest.approx(1.0)
    valid = (hyp.type == "Car") & (hyp.truncated <= 0) & (hyp.occluded <= 2)
    assert m["deta"] == pytest.approx((valid & kept).sum() / valid.sum())
    assert 0.2 < m["deta"] < 0.8
