"""Objects in 3D (issue 5, the per-frame engine): in motslam mode every confirmed track gets a
pose, a size and a velocity, foreground points are lifted and tracked, the points of erased
tracks are freed, and ``object_states=False`` leaves the 2D tracks alone."""

from __future__ import annotations

import numpy as np
import pytest

from motslam import _core
from motslam.data import Sequence
from motslam.eval import evaluate_trajectory
from motslam.eval.iou import iou_2d
from motslam.eval.objects import ObjectBoxLog, centre_errors, detections_on_rows
from motslam.frame import Detections, FrameInput
from motslam.frontends import OracleFrontend
from motslam.geometry import box3d_to_pose
from motslam.sim import generate
from motslam.system import System

SOURCES = {"none", "detection", "points", "predicted", "optimized"}


@pytest.fixture(scope="module")
def seq(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    root = tmp_path_factory.mktemp("highway")
    return Sequence(generate("highway", root, frames=24, seed=0, width=621, height=188))


def _run(
    seq: Sequence,
    keyframe_stats: list[dict[str, int | float]] | None = None,
    **settings: object,
) -> tuple[System, list[_core.StepResult], ObjectBoxLog]:
    """Runs motslam mode over ``seq``; ``keyframe_stats`` collects each keyframe's
    ``last_mapping_stats()``."""
    system = System(_core.Config(camera=seq.camera, mode="motslam", **settings))
    frontend = OracleFrontend(seq)
    log = ObjectBoxLog()
    outs = []
    for i in range(len(seq)):
        frame = frontend[i]
        out = system.step(frame)
        log.add(i, frame.detections, out.objects, out.T_wc)
        outs.append(out)
        if keyframe_stats is not None and out.is_keyframe:
            keyframe_stats.append(system.last_mapping_stats())
    return system, outs, log


@pytest.fixture(scope="module")
def run(seq: Sequence) -> tuple[System, list[_core.StepResult], ObjectBoxLog]:
    return _run(seq)


def test_objects_get_poses_sizes_and_points(
    run: tuple[System, list[_core.StepResult], ObjectBoxLog],
) -> None:
    _, outs, _ = run
    objects = [o for out in outs for o in out.objects]
    assert objects
    sources = {o.pose_source for o in objects}
    assert sources <= SOURCES
    # Near cars are tracked on their points (and refined by the object BA at keyframes).
    assert {"detection", "points"} <= sources
    for o in objects:
        assert o.T_wo.shape == (4, 4) and o.dims.shape == (3,) and o.velocity.shape == (3,)
        assert o.has_pose == (o.pose_source != "none")
        if o.has_pose:
            R = o.T_wo[:3, :3]
            np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
            assert np.all(o.dims > 0)
        else:
            np.testing.assert_array_equal(o.T_wo, np.eye(4))
        if o.pose_source == "points":
            assert o.num_points >= 8
    assert sum(o.has_pose for o in objects) >= 0.9 * len(objects)
    assert max(out.num_object_points for out in outs) > 200
    assert any(o.num_points >= 30 for o in objects)
    # Highway traffic moves with the camera at up to about 30 m/s.
    speeds = [np.linalg.norm(o.velocity) for o in objects if o.pose_source == "points"]
    assert speeds and np.median(speeds) < 40.0


def test_centres_against_ground_truth(
    seq: Sequence, run: tuple[System, list[_core.StepResult], ObjectBoxLog]
) -> None:
    _, _, log = run
    assert seq.labels is not None
    system = log.system
    e_sys = centre_errors(seq.labels, system)
    e_det = centre_errors(seq.labels, log.detections)
    assert np.isfinite(e_sys).sum() >= 40
    # Measured on this run (highway, 24 frames, 621x188, oracle noise, seed 0, cars labelled
    # within 80 m): 49 matched Car rows, system median 1.22 m, the raw 3D detections of the same
    # frames 1.22 m (far cars, posed from their detections, dominate); the rows posed from
    # points or by the object BA 0.34 m (7 matched rows).
    assert np.nanmedian(e_sys) < 1.7
    assert np.nanmedian(e_sys) < 1.15 * np.nanmedian(e_det)
    tracked = np.isin(system.extra["pose_source"], ["points", "optimized"])
    assert np.isfinite(e_sys[tracked]).sum() >= 5
    assert np.nanmedian(e_sys[tracked]) < 0.8


def test_erased_tracks_free_their_points(
    seq: Sequence, run: tuple[System, list[_core.StepResult], ObjectBoxLog]
) -> None:
    system, outs, _ = _run(seq)
    assert outs[-1].num_object_points > 0
    last = OracleFrontend(seq)[len(seq) - 1]
    nothing = Detections()
    max_age = system.config.sort.max_age
    counts = []
    for k in range(max_age + 2):
        frame = FrameInput(last.image, last.depth, nothing, last.timestamp + 0.1 * (k + 1))
        counts.append(system.step(frame).num_object_points)
    # Tracks survive max_age frames without a detection, then they and their points are gone.
    assert counts[0] > 0
    assert counts[-1] == 0


def test_object_states_off_gives_2d_tracks_only(
    seq: Sequence, run: tuple[System, list[_core.StepResult], ObjectBoxLog]
) -> None:
    system_off, outs_off, _ = _run(seq, object_states=False)
    system_on, outs_on, _ = run
    for out in outs_off:
        assert out.num_object_points == 0
        for o in out.objects:
            assert not o.has_pose and o.pose_source == "none" and o.num_points == 0
            np.testing.assert_array_equal(o.T_wo, np.eye(4))
    # The same 2D tracks either way.
    assert [[o.track_id for o in a.objects] for a in outs_off] == [
        [o.track_id for o in b.objects] for b in outs_on
    ]
    assert seq.poses is not None
    ape_off = evaluate_trajectory(*system_off.trajectory(), seq.times, seq.poses)["se3"]
    ape_on = evaluate_trajectory(*system_on.trajectory(), seq.times, seq.poses)["se3"]
    # Objects do not drag the camera (measured: 0.266 % of path with them and without).
    assert ape_on["ape_rmse_percent"] < 1.5 * ape_off["ape_rmse_percent"] + 0.5


def test_a_long_gap_in_the_timestamps_keeps_the_objects_finite(seq: Sequence) -> None:
    """After a 1e300 s gap the constant-velocity prediction is capped (2 s ahead), so the step
    does not throw (SE3.exp refuses a twist whose norm overflows) and the objects stay near the
    camera."""
    system = System(_core.Config(camera=seq.camera, mode="motslam"))
    frontend = OracleFrontend(seq)
    for i in range(12):
        system.step(frontend[i])
    f = frontend[12]
    out = system.step(FrameInput(f.image, f.depth, f.detections, 1e300))
    posed = [o for o in out.objects if o.has_pose]
    assert posed, "the cars keep their poses"
    for o in posed:
        offset = np.asarray(o.T_wo)[:3, 3] - np.asarray(out.T_wc)[:3, 3]
        assert np.isfinite(offset).all() and np.linalg.norm(offset) < 200.0


def test_output_fusion_moves_only_point_posed_boxes(
    seq: Sequence, run: tuple[System, list[_core.StepResult], ObjectBoxLog]
) -> None:
    """object_output_fusion (on by default) changes the reported centre of objects posed from
    their points or the object BA, towards the frame's detection; detection-posed boxes, the
    rotations, the rows and the camera stay as they are without it."""
    system_off, outs_off, log_off = _run(seq, object_output_fusion=False)
    system_on, outs_on, log_on = run
    np.testing.assert_array_equal(system_on.trajectory()[1], system_off.trajectory()[1])
    moved = 0
    tracked = 0
    for a, b in zip(outs_on, outs_off, strict=True):
        assert [o.track_id for o in a.objects] == [o.track_id for o in b.objects]
        for on, off in zip(a.objects, b.objects, strict=True):
            assert on.pose_source == off.pose_source
            np.testing.assert_allclose(on.T_wo[:3, :3], off.T_wo[:3, :3], atol=1e-12)
            shift = np.linalg.norm(on.T_wo[:3, 3] - off.T_wo[:3, 3])
            if on.pose_source in ("points", "optimized"):
                tracked += 1
                moved += shift > 1e-4
            else:
                assert shift == 0.0
    assert tracked >= 5 and moved >= 0.8 * tracked
    # Fused towards the detection: nearer the raw box's centre than the points' pose was.
    assert seq.labels is not None
    sel = np.isin(log_on.system.extra["pose_source"], ["points", "optimized"])
    on_rows = detections_on_rows(log_on.system, log_on.detections)
    d_on = np.linalg.norm(log_on.system.location[sel] - on_rows.location[sel], axis=1)
    d_off = np.linalg.norm(log_off.system.location[sel] - on_rows.location[sel], axis=1)
    assert np.median(d_on) < np.median(d_off)
    # Median centre error of those rows against the truth, measured on this run (highway, 24
    # frames, 621x188, seed 0): fused 0.319 m, unfused 0.350 m.
    e_on = centre_errors(seq.labels, log_on.system)[sel]
    e_off = centre_errors(seq.labels, log_off.system)[sel]
    assert np.nanmedian(e_on) < np.nanmedian(e_off)


def test_tentative_rows_add_first_detections_only(
    seq: Sequence, run: tuple[System, list[_core.StepResult], ObjectBoxLog]
) -> None:
    """report_tentative_objects adds each track's unconfirmed detections (posed from the 3D
    box exactly); the confirmed rows and the camera stay bit-identical."""
    system_on, outs_on, log_on = _run(seq, report_tentative_objects=True)
    system_off, outs_off, log_off = run
    np.testing.assert_array_equal(system_on.trajectory()[1], system_off.trajectory()[1])
    frontend = OracleFrontend(seq)
    tentative = 0
    tentative_frames: dict[int, list[int]] = {}
    confirmed_frames: dict[int, list[int]] = {}
    for i, (a, b) in enumerate(zip(outs_on, outs_off, strict=True)):
        confirmed = [o for o in a.objects if o.confirmed]
        assert [o.track_id for o in confirmed] == [o.track_id for o in b.objects]
        for x, y in zip(confirmed, b.objects, strict=True):
            np.testing.assert_array_equal(x.T_wo, y.T_wo)
        boxes3d = frontend[i].detections.boxes3d
        for o in a.objects:
            (confirmed_frames if o.confirmed else tentative_frames).setdefault(
                o.track_id, []
            ).append(i)
            if o.confirmed:
                continue
            tentative += 1
            assert o.pose_source == "detection" and o.num_points == 0
            T_co, dims = box3d_to_pose(boxes3d[o.detection_index][None])
            np.testing.assert_allclose(o.T_wo, a.T_wc @ T_co[0], atol=1e-9)
            np.testing.assert_allclose(o.dims, dims[0], atol=1e-12)
    # A track is tentative before its confirmation, never after (persistent confirmation).
    for track_id, frames in tentative_frames.items():
        assert max(frames) < min(confirmed_frames.get(track_id, [len(outs_on)]))
    # A track born after the first frame (SORT confirms those of its first frame at once) is
    # reported from its first detection on.
    born_later = [t for t, f in confirmed_frames.items() if min(f) > 0]
    assert len(born_later) >= 3  # 4 (the far cars beyond the labelling range are not detected)
    for track_id in born_later:
        assert track_id in tentative_frames, track_id
        assert min(tentative_frames[track_id]) < min(confirmed_frames[track_id])
    assert len(log_on.system.frame) == len(log_off.system.frame) + tentative


def test_missed_rows_bridge_detector_misses_against_ground_truth(
    seq: Sequence, run: tuple[System, list[_core.StepResult], ObjectBoxLog]
) -> None:
    """report_missed_frames adds rows (detection_index -1) only for confirmed tracks in their
    first missed frames; the matched rows and the camera stay bit-identical, and the added
    rows find objects of the ground truth the matched rows missed."""
    system_on, outs_on, _ = _run(seq, report_missed_frames=2)
    system_off, outs_off, _ = run
    np.testing.assert_array_equal(system_on.trajectory()[1], system_off.trajectory()[1])
    labels = seq.labels
    assert labels is not None
    last_matched: dict[int, int] = {}
    added = found = 0
    for i, (a, b) in enumerate(zip(outs_on, outs_off, strict=True)):
        matched = [o for o in a.objects if o.detection_index >= 0]
        assert [o.track_id for o in matched] == [o.track_id for o in b.objects]
        for x, y in zip(matched, b.objects, strict=True):
            np.testing.assert_array_equal(x.box, y.box)
        gt = labels.for_frame(i)
        gt = gt.select(gt.track_id >= 0)
        for o in a.objects:
            if o.detection_index >= 0:
                last_matched[o.track_id] = i
                continue
            added += 1
            assert o.confirmed and 1 <= i - last_matched[o.track_id] <= 2
            iou = iou_2d(np.asarray(o.box)[None], gt.bbox) if len(gt) else np.zeros((1, 0))
            found += bool(iou.size and iou.max() >= 0.5)
    assert added >= 5
    assert found >= 0.6 * added, (found, added)


def test_mapping_stats_report_the_object_ba(seq: Sequence) -> None:
    with_ba: list[dict[str, int | float]] = []
    _run(seq, keyframe_stats=with_ba)
    assert len(with_ba) >= 3
    ran = [s for s in with_ba if s["object_ba_objects"] > 0]
    assert ran, "no keyframe's local BA optimised an object"
    for s in ran:
        assert s["ba_seconds"] > 0.0
        assert s["object_ba_object_poses"] >= s["object_ba_objects"]
        assert s["object_ba_observations"] >= s["object_ba_points"] > 0
    # The plain local BA has no foreground part.
    without: list[dict[str, int | float]] = []
    _run(seq, keyframe_stats=without, object_ba=False)
    assert without and all(s["object_ba_objects"] == 0 for s in without)
    assert any(s["ba_seconds"] > 0.0 for s in without)


@pytest.fixture(scope="module")
def parked(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    root = tmp_path_factory.mktemp("parked")
    return Sequence(generate("parked", root, frames=30, seed=0, width=621, height=188))


def test_standing_fusion_places_parked_cars_better(parked: Sequence) -> None:
    """object_standing_fusion_max_speed (4 m/s by default) reports a detection-posed object
    that stands still at the fusion of its detections so far: on the parked street, rows posed
    from their detection move nearer the truth; every other row, the rotations and the camera
    stay as they are without it."""
    system_on, outs_on, log_on = _run(parked)
    system_off, outs_off, log_off = _run(parked, object_standing_fusion_max_speed=0.0)
    np.testing.assert_array_equal(system_on.trajectory()[1], system_off.trajectory()[1])
    moved = 0
    for a, b in zip(outs_on, outs_off, strict=True):
        assert [o.track_id for o in a.objects] == [o.track_id for o in b.objects]
        for on, off in zip(a.objects, b.objects, strict=True):
            assert on.pose_source == off.pose_source
            shift = np.linalg.norm(on.T_wo[:3, 3] - off.T_wo[:3, 3])
            if on.pose_source != "detection":
                np.testing.assert_array_equal(on.T_wo, off.T_wo)
            # A fused box keeps its detection's rotation, seen through the frame's final camera
            # pose (after the keyframe's local BA) where the unfused one has the tracked pose's.
            np.testing.assert_allclose(on.T_wo[:3, :3], off.T_wo[:3, :3], atol=1e-2)
            moved += shift > 1e-6
    assert parked.labels is not None
    sel = np.linalg.norm(log_on.system.location - log_off.system.location, axis=1) > 1e-6
    e_on = centre_errors(parked.labels, log_on.system)[sel]
    e_off = centre_errors(parked.labels, log_off.system)[sel]
    # Measured on this run (parked, 30 frames, 621x188, seed 0): 89 rows moved, their median
    # centre error 0.561 m fused against 0.614 m as detected.
    assert moved >= 30
    assert np.nanmedian(e_on) < np.nanmedian(e_off)
