"""evaluate_results on result/sequence folders built from real labels, and format_metrics."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motslam.data import (
    read_tracking_labels,
    write_kitti_poses,
    write_times,
    write_tracking_labels,
    write_tum_trajectory,
)
from motslam.eval import evaluate_results, format_metrics

SHARED_DATA = Path(
    os.environ.get(
        "MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[2].parent / "shared" / "data"
    )
)
LABELS = SHARED_DATA / "kitti_tracking_train" / "label_02" / "0000.txt"
pytestmark = pytest.mark.skipif(not LABELS.is_file(), reason=f"no KITTI labels at {LABELS}")


def _poses(n: int) -> np.ndarray:
    poses = np.tile(np.eye(4), (n, 1, 1))
    for i in range(n):
        a = 0.01 * i
        poses[i, :3, 3] = [50 * math.sin(a), 0.1 * math.sin(0.3 * i), 50 * (1 - math.cos(a))]
        poses[i, :3, :3] = Rotation.from_euler("y", -a).as_matrix()
    return poses


def _make(tmp_path: Path, with_times: bool = True) -> tuple[Path, Path, int]:
    gt = read_tracking_labels(LABELS)
    n = int(gt.frame.max()) + 1
    seq = tmp_path / "seq"
    res = tmp_path / "res"
    seq.mkdir()
    res.mkdir()
    times = np.arange(n) * 0.1037
    poses = _poses(n)
    write_kitti_poses(seq / "poses.txt", poses)
    if with_times:
        write_times(seq / "times.txt", times)
    write_tracking_labels(seq / "label_02.txt", gt)
    tracks = gt.select(gt.type != "DontCare")
    tracks.score[:] = np.linspace(1.0, 0.5, len(tracks))
    write_tracking_labels(res / "tracks.txt", tracks)
    write_tum_trajectory(res / "trajectory.txt", times if with_times else np.arange(n) * 0.1, poses)
    return res, seq, n


def test_ground_truth_as_result_is_perfect(tmp_path: Path) -> None:
    res, seq, n = _make(tmp_path)
    m = evaluate_results(res, seq)
    traj = m["trajectory"]
    assert traj["num_matched"] == n
    assert traj["sim3"]["ape_m"]["rmse"] == pytest.approx(0.0, abs=1e-6)
    assert traj["se3"]["rpe"]["trans_m"]["rmse"] == pytest.approx(0.0, abs=1e-6)
    for cls in ("Car", "Pedestrian"):
        for mode in ("2d", "3d"):
            t = m["tracking"][cls][mode]
            assert t["mota"] == pytest.approx(1.0)
            assert t["motp_iou"] == pytest.approx(1.0)
    for metric in ("bev", "3d", "2d"):
        ap = m["detection"]["Car"][metric]
        assert (ap["easy"], ap["moderate"], ap["hard"]) == (100.0, 100.0, 100.0)
    # the field's figures beside them: AB3DMOT's counting, its sweep, TrackEval's HOTA
    for cls in ("Car", "Pedestrian"):
        for mode in ("2d", "3d"):
            k = m["kitti_mot"][cls][mode]["overall"]
            assert (k["mota"], k["fp"], k["fn"]) == (pytest.approx(1.0), 0, 0)
            assert k["motp"] == pytest.approx(1.0)
            assert k["num_gt"] == m["tracking"][cls][mode]["num_gt"]
        assert m["hota"][cls]["overall"]["hota"] == pytest.approx(1.0)
    sweep = m["score_sweep"]["Car"]
    # every recall position reached with exact boxes; the sampled recall counts the matches
    # on ignored cars (320 of 535 here), so a perfect tracker's sAMOTA stays far from 1
    assert len(sweep["curve"]) == 40 and sweep["amotp"] == pytest.approx(1.0)
    assert sweep["best"]["mota"] == pytest.approx(1.0)
    assert sweep["fixed"]["threshold"] == 0.9
    written = json.loads(
        (res / "metrics.json").read_text(),
        parse_constant=lambda c: pytest.fail(f"metrics.json holds {c}"),
    )
    assert written["tracking"]["Car"]["2d"]["mota"] == pytest.approx(1.0)
    assert written["trajectory"]["num_matched"] == n


def test_perturbed_result_changes_the_right_numbers(tmp_path: Path) -> None:
    res, seq, n = _make(tmp_path)
    tracks = read_tracking_labels(res / "tracks.txt")
    cars = np.flatnonzero(tracks.type == "Car")
    keep = np.ones(len(tracks), bool)
    keep[cars[::4]] = False  # drop every fourth car row
    write_tracking_labels(res / "tracks.txt", tracks.select(keep))
    m = evaluate_results(res, seq, classes=("Car",))
    car2d = m["tracking"]["Car"]["2d"]
    assert car2d["fp"] == 0 and car2d["fn"] > 0
    assert car2d["mota"] == pytest.approx(
        1.0 - (car2d["fn"] + car2d["id_switches"]) / car2d["num_gt"]
    )
    assert m["detection"]["Car"]["bev"]["hard"] < 100.0


def test_missing_parts_are_skipped_with_notes(tmp_path: Path) -> None:
    res, seq, _ = _make(tmp_path, with_times=False)
    (res / "tracks.txt").unlink()
    m = evaluate_results(res, seq)
    assert m["trajectory"]["sim3"]["ape_m"]["rmse"] == pytest.approx(0.0, abs=1e-6)
    assert any("times.txt" in note for note in m["notes"])
    assert any("tracks.txt" in note for note in m["notes"])
    assert m["tracking"] == {} and m["detection"] == {}
    text = format_metrics(m)
    assert "APE" in text and "MOTA" not in text and "Notes:" in text
    empty = evaluate_results(seq, seq, write=False)  # a folder without result files
    assert empty["trajectory"] is None and empty["tracking"] == {}
    assert not (seq / "metrics.json").exists()
    with pytest.raises(ValueError, match="result_dir"):
        evaluate_results(tmp_path / "nowhere", seq)


def test_tracks_without_scores_skip_ap(tmp_path: Path) -> None:
    res, seq, _ = _make(tmp_path)
    tracks = read_tracking_labels(res / "tracks.txt")
    tracks.score[:] = np.nan
    write_tracking_labels(res / "tracks.txt", tracks)
    m = evaluate_results(res, seq, classes=("Car",))
    assert m["detection"] == {}
    assert m["tracking"]["Car"]["3d"]["mota"] == pytest.approx(1.0)
    assert any("score" in note for note in m["notes"])


def test_format_metrics_prints_paper_tables(tmp_path: Path) -> None:
    res, seq, _ = _make(tmp_path)
    m = evaluate_results(res, seq, classes=("Car",))
    m["tracking"]["Car"]["2d"]["mota"] = 0.5996
    m["tracking"]["Car"]["2d"]["motp_iou"] = 0.8362
    m["detection"]["Car"]["bev"]["easy"] = 80.58
    text = format_metrics(m)
    lines = text.splitlines()
    assert any(line.startswith("Sim(3)") and "0.0000" in line for line in lines)
    car_rows = [line.split() for line in lines if line.startswith("Car")]
    assert ["Car", "80.58", "100.00", "100.00", "100.00", "100.00", "100.00"] == car_rows[0]
    assert car_rows[1][:5] == ["Car", "0.8362", "0.5996", "1.0000", "1.0000"]
    # KITTI MOT (3D, 2D), the score sweep and HOTA follow, in percent
    assert car_rows[2][:5] == ["Car", "3D", "0.25", "100.00", "100.00"]
    assert car_rows[3][:4] == ["Car", "2D", "0.5", "100.00"]
    assert car_rows[5][:2] == ["Car", "100.00"] and "HOTA" in text and "sAMOTA" in text
    assert format_metrics({}) == "no metrics\n"
