"""Static objects (issue 4's ``parked`` target): in motslam mode an object whose world position
has not moved over ``Config.static_object_window`` returns its keypoints to the camera
tracking (``out.num_static_object_keypoints``, ``TrackedObject.is_static``); a moving car is
never flagged, and ``static_object_max_speed = 0`` (the default for now) turns the feature
off."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from motslam import _core
from motslam.data import Sequence
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.system import System

FloatArray = npt.NDArray[np.float64]


#: The feature is off by default (Config.static_object_max_speed = 0); the measured setting.
ON = {"static_object_max_speed": 0.5}


def _run(seq: Sequence, **settings: object) -> list[_core.StepResult]:
    system = System(_core.Config(camera=seq.camera, mode="motslam", **(ON | settings)))
    frontend = OracleFrontend(seq)
    return [system.step(frontend[i]) for i in range(len(seq))]


def _iou(a: FloatArray, b: FloatArray) -> float:
    w = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    h = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - w * h
    return w * h / union if union > 0 else 0.0


def _gt_speeds(seq: Sequence, out: _core.StepResult, i: int) -> list[float | None]:
    """Per out.objects entry: the ground-truth speed (m/s) of the object its box overlaps most
    (IoU > 0.5) from its world centre at frames i - 1 and i + 1; None when unmatched."""
    labels, poses, times = seq.labels, seq.poses, seq.times
    assert labels is not None and poses is not None

    def centre_w(track_id: int, f: int) -> FloatArray | None:
        rows = labels.for_frame(f)
        hit = np.flatnonzero(rows.track_id == track_id)
        if len(hit) == 0:
            return None
        p_c = rows.location[hit[0]] - np.array([0.0, rows.dims[hit[0]][0] / 2.0, 0.0])
        return poses[f][:3, :3] @ p_c + poses[f][:3, 3]

    rows = labels.for_frame(i)
    speeds: list[float | None] = []
    for o in out.objects:
        ious = [_iou(o.box, rows.bbox[k]) for k in range(len(rows))]
        if not ious or max(ious) <= 0.5 or i == 0 or i + 1 >= len(seq):
            speeds.append(None)
            continue
        tid = int(rows.track_id[int(np.argmax(ious))])
        a, b = centre_w(tid, i - 1), centre_w(tid, i + 1)
        if a is None or b is None:
            speeds.append(None)
        else:
            speeds.append(float(np.linalg.norm(b - a)) / (times[i + 1] - times[i - 1]))
    return speeds


@pytest.fixture(scope="module")
def parked(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    root = tmp_path_factory.mktemp("parked")
    return Sequence(generate("parked", root, frames=30, seed=0, width=621, height=188))


@pytest.fixture(scope="module")
def highway(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    root = tmp_path_factory.mktemp("highway")
    return Sequence(generate("highway", root, frames=24, seed=0, width=621, height=188))


def test_parked_cars_are_flagged_static(parked: Sequence) -> None:
    outs = _run(parked)
    one_second = int(np.searchsorted(parked.times, parked.times[0] + 1.0))
    # The window needs half a second of point-based positions first.
    assert all(out.num_static_object_keypoints == 0 for out in outs[:5])
    late = outs[one_second:]
    flagged = [out.num_static_object_keypoints for out in late]
    assert sum(n > 0 for n in flagged) >= 0.8 * len(late)
    for out in outs:
        assert 0 <= out.num_static_object_keypoints <= out.num_object_keypoints
    static_gt = flagged_gt = moving_flagged = 0
    flagged_tracks: set[int] = set()
    for i, out in enumerate(outs):
        for o, speed in zip(out.objects, _gt_speeds(parked, out, i), strict=True):
            if speed is None:
                continue
            if speed < 0.05 and i >= one_second and o.has_pose:
                static_gt += 1
                flagged_gt += o.is_static
                if o.is_static:
                    flagged_tracks.add(o.track_id)
            if speed > 1.0:
                moving_flagged += o.is_static
    # Measured (parked, 30 frames, 621x188, oracle noise, seed 0): 194 object-frames of parked
    # cars with a pose after the first second, 31 to 35 flagged static (on 6 to 8 tracks,
    # depending on the object BA's version); 28 object-frames of moving cars, none flagged.
    # Most unflagged parked cars are far ones posed from their 3D detections (too few points
    # for a point-based pose), which the classifier does not judge. Static keypoints appear in
    # 19 of the 20 frames after the first second.
    assert static_gt >= 100
    assert flagged_gt >= 15
    assert len(flagged_tracks) >= 4
    assert moving_flagged == 0


def test_off_flags_nothing(parked: Sequence) -> None:
    assert _core.Config().static_object_max_speed <= 0.0  # off by default
    outs = _run(parked, static_object_max_speed=0.0)
    assert sum(out.num_object_keypoints for out in outs) > 0
    assert all(out.num_static_object_keypoints == 0 for out in outs)
    assert not any(o.is_static for out in outs for o in out.objects)


def test_moving_cars_are_not_flagged(highway: Sequence) -> None:
    outs = _run(highway)
    moving = flagged = 0
    for i, out in enumerate(outs):
        for o, speed in zip(out.objects, _gt_speeds(highway, out, i), strict=True):
            if speed is not None and speed > 1.0:
                moving += 1
                flagged += o.is_static
    # Measured (highway, 24 frames, 621x188, seed 0): 200 object-frames of cars above 1 m/s.
    assert moving >= 100
    assert flagged == 0
    assert all(out.num_static_object_keypoints == 0 for out in outs)
