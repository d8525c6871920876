"""MOT first (issue 4, camera side): in motslam mode SORT tracks the frame's detections, the
keypoints on detected objects stay out of the camera tracking, and the tracks come back in
StepResult.objects; rgbd (the paper's baseline) and mono ignore detections."""

from __future__ import annotations

import numpy as np
import pytest

from motslam import _core
from motslam.data import Sequence
from motslam.eval import evaluate_trajectory
from motslam.frame import Detections, FrameInput
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.system import System


@pytest.fixture(scope="module")
def seq(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    root = tmp_path_factory.mktemp("dense")
    # KITTI size: at 640x192 the far background barely constrains the translation and both
    # modes drift.
    return Sequence(generate("dense", root, frames=20, seed=0))


def _run(seq: Sequence, mode: str) -> tuple[System, list[_core.StepResult]]:
    system = System(_core.Config(camera=seq.camera, mode=mode))
    frontend = OracleFrontend(seq)
    return system, [system.step(frontend[i]) for i in range(len(seq))]


def test_motslam_mode_tracks_objects_and_beats_the_baseline(seq: Sequence) -> None:
    motslam, out = _run(seq, "motslam")
    rgbd, out_rgbd = _run(seq, "rgbd")
    assert all(not o.objects and o.num_object_keypoints == 0 for o in out_rgbd)
    assert sum(len(o.objects) for o in out) > len(seq)
    assert all(o.num_object_keypoints > 0 for o in out[1:])
    for o in out:
        ids = [t.track_id for t in o.objects]
        assert ids == sorted(ids) and len(set(ids)) == len(ids)
        for t in o.objects:
            assert t.score >= 0.9 and t.box.shape == (4,) and t.detection_index >= 0
    # Tracks persist: some id is seen in most frames.
    counts: dict[int, int] = {}
    for o in out:
        for t in o.objects:
            counts[t.track_id] = counts.get(t.track_id, 0) + 1
    assert max(counts.values()) >= len(seq) // 2
    assert seq.poses is not None
    ape = evaluate_trajectory(*motslam.trajectory(), seq.times, seq.poses)["se3"]
    ape_rgbd = evaluate_trajectory(*rgbd.trajectory(), seq.times, seq.poses)["se3"]
    # The movers drag the baseline (measured at 1242x375 over 40 frames: 58 % vs 1.3 % of path).
    assert ape["ape_rmse_percent"] < 0.5 * ape_rgbd["ape_rmse_percent"], (ape, ape_rgbd)


def test_low_scores_and_other_modes_give_no_tracks(seq: Sequence) -> None:
    frame = OracleFrontend(seq)[0]
    det = frame.detections
    assert len(det.scores) > 0
    low = Detections(
        boxes=det.boxes,
        scores=np.full_like(det.scores, 0.5),
        labels=det.labels,
        masks=det.masks,
        boxes3d=det.boxes3d,
    )
    for mode, d in (("motslam", low), ("mono", det)):
        system = System(_core.Config(camera=seq.camera, mode=mode))
        for k in range(3):  # the same frame again, at increasing timestamps
            out = system.step(FrameInput(frame.image, frame.depth, d, frame.timestamp + 0.1 * k))
            assert out.objects == [] and out.num_object_keypoints == 0
    # With their real scores, the first frame's detections are tracks at once (min_hits 1 is
    # met while frame_count <= min_hits) and their keypoints are labelled.
    system = System(_core.Config(camera=seq.camera, mode="motslam"))
    out = system.step(frame)
    kept = int(np.count_nonzero(det.scores >= 0.9))
    assert len(out.objects) == kept > 0 and out.num_object_keypoints > 0


def test_bad_instance_map_values_raise(seq: Sequence) -> None:
    frame = OracleFrontend(seq)[0]
    system = System(_core.Config(camera=seq.camera, mode="motslam"))
    n = len(frame.detections.scores)
    bad = np.full(frame.image.shape[:2], n + 5, np.int32)
    with pytest.raises(ValueError, match="masks"):
        system._engine.step(
            frame.image,
            depth=frame.depth,
            boxes=frame.detections.boxes,
            scores=frame.detections.scores,
            labels=frame.detections.labels,
            masks=bad,
        )
    assert len(system.trajectory()[0]) == 0
