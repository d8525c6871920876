"""``tracks.txt``: the tracked objects of a run in KITTI tracking form, scored by ``eval``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import motslam.sim
from motslam.data import read_tracking_labels
from motslam.eval import evaluate_results
from motslam.run import run_sequence
from motslam.tracks import TrackLog, has_3d, track_confidence


@dataclass
class Obj:
    track_id: int
    label: int
    score: float
    box: tuple[float, float, float, float]


def test_rows_round_trip_with_kitti_placeholders(tmp_path: Path) -> None:
    log = TrackLog()
    log.add(0, [Obj(3, 1, 0.95, (10.5, 20.25, 50.0, 80.125))])
    log.add(1, [])
    log.add(2, [Obj(3, 1, 0.97, (11.0, 20.0, 51.0, 81.0)), Obj(7, 2, 0.91, (1, 2, 3, 4))])
    back = read_tracking_labels(log.write(tmp_path / "tracks.txt"))
    assert back.frame.tolist() == [0, 2, 2]
    assert back.track_id.tolist() == [3, 3, 7]
    assert back.type.tolist() == ["Car", "Car", "Pedestrian"]
    np.testing.assert_array_equal(back.bbox[0], [10.5, 20.25, 50.0, 80.125])
    # the score column is each track's mean detection score so far
    np.testing.assert_allclose(back.score, [0.95, (0.95 + 0.97) / 2, 0.91], rtol=0, atol=1e-15)
    assert np.all(back.dims == -1) and np.all(back.location == -1000)
    assert not has_3d(back)


def test_track_confidence_is_the_running_mean_of_detection_scores() -> None:
    log = TrackLog()
    for f, s in enumerate([0.9, 0.5, 1.0, 0.2]):
        log.add(f, [Obj(4, 1, s, (0, 0, 10, 10))])
    np.testing.assert_allclose(log.labels().score, [0.9, 0.7, 0.8, 0.65])
    assert track_confidence([0.3]) == 0.3
    with pytest.raises(ValueError, match="detection_scores"):
        track_confidence([])


def test_unknown_class_is_named() -> None:
    with pytest.raises(ValueError, match="objects: unknown class id 42"):
        TrackLog().add(0, [Obj(1, 42, 1.0, (0, 0, 1, 1))])


@pytest.fixture(scope="module")
def highway(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("tracks") / "seq"
    return motslam.sim.generate("highway", root, frames=20, width=621, height=188, seed=0)


def test_motslam_run_writes_tracks_that_match_the_ground_truth(
    highway: Path, tmp_path: Path
) -> None:
    """On a synthetic highway with oracle detections, the tracks of a motslam run score a
    high 2D MOTA against label_02, and, with the objects' 3D states, 3D rows that ``eval``
    scores in 3D (an engine without object states writes 2D rows, skipped in 3D)."""
    result = run_sequence(highway, tmp_path / "run", frontend="oracle", progress=False)
    tracks = read_tracking_labels(tmp_path / "run" / "tracks.txt")
    assert len(tracks) > 20
    metrics = evaluate_results(tmp_path / "run", highway)
    car = metrics["tracking"]["Car"]
    assert car["2d"]["mota"] > 0.5, car["2d"]
    assert result.metrics is not None
    assert set(car) == {"2d", "3d"} and has_3d(tracks)
    # measured (20 frames at 621x188, cars 40-110 m away, 5 % depth error): 15 of 80
    # ground-truth boxes matched at 3D IoU 0.25, mean IoU 0.44
    assert car["3d"]["tp"] >= 8 and car["3d"]["motp_iou"] > 0.3, car["3d"]


def test_rows_with_a_3d_box_are_recognised() -> None:
    rows = TrackLog()
    rows.add(0, [Obj(1, 1, 0.9, (0, 0, 10, 10)), Obj(2, 1, 0.9, (0, 0, 10, 10))])
    labels = rows.labels()
    labels.dims[1] = [1.5, 1.6, 4.0]
    labels.location[1] = [1.0, 1.5, 10.0]
    labels.ry[1] = 0.1
    assert labels.has_box3d.tolist() == [False, True]
    assert has_3d(labels)
