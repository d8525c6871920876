"""Degenerate scenes through ``motslam.System`` (motslam mode, oracle detections, true depth):
a frozen camera, pure rotation, a textureless stretch, frames with no background (only
movers) and a sudden 5 m jump. Each scene reports the states it goes through, keeps going,
leaves no gap in the trajectory, and is measured against the ground-truth poses.

Black frames, skipped / repeated frames, a jump to another street and NaN depth are in
test_system_recovery.py.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

import motslam
from motslam import _core
from motslam.data import Sequence
from motslam.frame import Detections, FrameInput
from motslam.frontends import OracleFrontend
from motslam.sim.path import rot_y
from motslam.sim.pipeline import prepare, render_sequence

WIDTH, HEIGHT = 621, 188
Array = npt.NDArray[np.float64]
Edit = Callable[[int, FrameInput], FrameInput]


@dataclasses.dataclass
class Scene:
    """A rendered sequence and its oracle frames (true depth), computed once."""

    seq: Sequence
    frames: list[FrameInput]

    @property
    def poses(self) -> Array:
        assert self.seq.poses is not None
        return np.asarray(self.seq.poses)


@dataclasses.dataclass
class Run:
    """What ``System.step`` gave for each step, and the errors against the ground truth."""

    states: list[str]
    position_error: Array  # metres
    rotation_error: Array  # degrees
    T_wc: Array  # (N, 4, 4) per step
    times: Array  # System.trajectory()
    trajectory: Array


def _scene(root: Path, scenario: str, frames: int, edit: Callable[[Array], Array] | None) -> Scene:
    prepared = prepare(scenario, frames, 0, WIDTH, HEIGHT)
    if edit is not None:  # the camera's path; parked objects stay where they are
        prepared.scene.T_wc = edit(prepared.scene.T_wc)
    render_sequence(prepared, root)
    seq = Sequence(root)
    oracle = OracleFrontend(seq)
    frames_in = [dataclasses.replace(oracle[i], depth=seq.depth(i)) for i in range(len(seq))]
    return Scene(seq, frames_in)


@pytest.fixture(scope="module")
def street(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    """A curving street with parked cars, 30 frames at about 1.1 m per frame."""
    return _scene(tmp_path_factory.mktemp("street"), "static", 30, None)


@pytest.fixture(scope="module")
def movers(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    """Parking lanes and moving traffic, 30 frames at about 0.75 m per frame."""
    return _scene(tmp_path_factory.mktemp("movers"), "parked", 30, None)


TURN_START, TURN_FRAMES, TURN_DEG = 10, 10, 30.0


def _turn_in_place(T_wc: Array) -> Array:
    """10 frames of driving, 10 frames turning left in place by 3 degrees each, then 8 frames
    driving straight on along the new heading (1.1 m per frame)."""
    out = T_wc[: TURN_START + TURN_FRAMES + 8].copy()
    base = T_wc[TURN_START - 1]
    for j in range(TURN_FRAMES):
        out[TURN_START + j] = base
        angle = np.radians(TURN_DEG * (j + 1) / TURN_FRAMES)
        out[TURN_START + j, :3, :3] = base[:3, :3] @ rot_y(-angle)
    last = out[TURN_START + TURN_FRAMES - 1]
    for j in range(8):
        out[TURN_START + TURN_FRAMES + j] = last
        out[TURN_START + TURN_FRAMES + j, :3, 3] = last[:3, 3] + last[:3, 2] * 1.1 * (j + 1)
    return out


@pytest.fixture(scope="module")
def turn(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    return _scene(tmp_path_factory.mktemp("turn"), "static", 28, _turn_in_place)


def _run(
    scene: Scene,
    order: list[int],
    edit: Edit | None = None,
    settings: dict[str, float] | None = None,
) -> Run:
    """Steps the frames ``order`` (indices into the scene) at 10 Hz through motslam.System
    (default Config, but for the ``settings`` given)."""
    config = _core.Config(camera=scene.seq.camera, mode="motslam")
    for name, value in (settings or {}).items():
        setattr(config, name, value)
    system = motslam.System(config)
    states, poses = [], []
    for k, i in enumerate(order):
        frame = dataclasses.replace(scene.frames[i], timestamp=0.1 * k)
        if edit is not None:
            frame = edit(k, frame)
        out = system.step(frame)
        states.append(out.tracking_state)
        poses.append(np.asarray(out.T_wc))
    T_wc = np.stack(poses)
    gt = scene.poses[order]
    dR = np.einsum("nji,njk->nik", T_wc[:, :3, :3], gt[:, :3, :3])
    cos = np.clip((np.trace(dR, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    times, trajectory = system.trajectory()
    return Run(
        states,
        np.linalg.norm(T_wc[:, :3, 3] - gt[:, :3, 3], axis=1),
        np.degrees(np.arccos(cos)),
        T_wc,
        times,
        trajectory,
    )


def _assert_no_gap(run: Run) -> None:
    """Every frame from the first tracked one on is in the trajectory, in order."""
    assert run.states[0] == "ok"  # true depth: the map starts at the first frame
    np.testing.assert_array_equal(run.times, 0.1 * np.arange(len(run.states)))
    assert np.all(np.isfinite(run.trajectory))


def _grey(frame: FrameInput) -> FrameInput:
    """A uniform grey image with no detections (its depth is kept: a flat wall, say)."""
    return dataclasses.replace(frame, image=np.full_like(frame.image, 128), detections=Detections())


def _only_movers(frame: FrameInput) -> FrameInput:
    """One detection whose box and mask cover every pixel: no background keypoint remains."""
    full = Detections(
        boxes=np.array([[0.0, 0.0, WIDTH, HEIGHT]]),
        scores=np.array([0.99]),
        labels=np.array([1]),
        masks=np.ones((1, HEIGHT, WIDTH), bool),
        boxes3d=np.full((1, 7), np.nan),
    )
    return dataclasses.replace(frame, detections=full)


def test_frozen_camera(street: Scene) -> None:
    """The camera stops for 20 frames, then moves on: tracked throughout, standing still.
    (The stopped frames repeat one rendered frame and its detections, as a still camera sees.)
    """
    stop = 11
    order = list(range(stop + 1)) + [stop] * 20 + list(range(stop + 1, 20))
    run = _run(street, order)
    _assert_no_gap(run)
    assert run.states == ["ok"] * len(order)
    frozen = run.T_wc[stop : stop + 21, :3, 3]
    # measured: 0.010 m of apparent motion over the 20 frozen frames
    assert np.linalg.norm(frozen - frozen[0], axis=1).max() < 0.03
    # measured: 0.06 m while frozen, 0.13 m in the 8 frames after it moves on
    assert run.position_error.max() < 0.2, run.position_error
    assert run.rotation_error.max() < 0.5, run.rotation_error


def test_pure_rotation(turn: Scene) -> None:
    """The camera turns 30 degrees in place over 10 frames, then drives on."""
    run = _run(turn, list(range(len(turn.frames))))
    _assert_no_gap(run)
    assert run.states == ["ok"] * len(run.states)
    during = slice(TURN_START, TURN_START + TURN_FRAMES)
    # The rotation is followed (measured 0.5 degrees at most) ...
    assert run.rotation_error.max() < 1.0, run.rotation_error
    # ... but the position is not: from the first turning frame it takes part of the motion
    # prior's 1.1 m forward step (measured 0.62-0.69 m off, 0.29 m after 5 frames, 0.16 m
    # after driving on). The prior check does not fire on a pure rotation; forced on every
    # frame (Config.prior_check_ratio = 1e9) its zero-motion hypothesis keeps 0.06 m.
    assert run.position_error[:TURN_START].max() < 0.15, run.position_error
    assert run.position_error[during].max() < 1.0, run.position_error
    assert run.position_error[-4:].max() < 0.35, run.position_error


def test_textureless_stretch(street: Scene) -> None:
    """10 frames of a uniform grey image: lost, relocalised at the first textured frame."""
    grey = range(10, 20)
    run = _run(street, list(range(30)), lambda k, f: _grey(f) if k in grey else f)
    _assert_no_gap(run)
    # No keypoints: no relocalisation and no new map is possible until the texture returns.
    assert run.states == ["ok"] * 10 + ["lost"] * 10 + ["relocalized"] + ["ok"] * 9
    # Lost frames hold the constant-velocity prediction (measured 0.30 m off at the end).
    assert run.position_error[grey].max() < 0.5, run.position_error
    # measured: 0.22 m at relocalisation, 0.23 m at most over the 9 frames after
    assert run.position_error[20] < 0.3, run.position_error
    assert run.position_error[20:].max() < 0.6, run.position_error
    assert run.rotation_error[20:].max() < 0.5, run.rotation_error


def test_one_frame_with_no_background(street: Scene) -> None:
    """A frame whose every pixel is a detected mover: lost, relocalised at the next frame."""
    run = _run(street, list(range(20)), lambda k, f: _only_movers(f) if k == 10 else f)
    _assert_no_gap(run)
    assert run.states == ["ok"] * 10 + ["lost", "relocalized"] + ["ok"] * 8
    # measured: 0.06 m at relocalisation, 0.11 m at most after
    assert run.position_error[11] < 0.2 and run.position_error[11:].max() < 0.3
    assert run.rotation_error.max() < 0.5, run.rotation_error


def test_three_frames_with_no_background(street: Scene) -> None:
    """Three such frames confirm a full-image track, which then labels every keypoint for
    ``missed_track_frames`` more frames: lost through them, new maps, then tracked again."""
    blind = range(10, 13)
    run = _run(street, list(range(28)), lambda k, f: _only_movers(f) if k in blind else f)
    _assert_no_gap(run)
    assert run.states[:10] == ["ok"] * 10 and run.states[10] == "lost"
    recovered = max(k for k, s in enumerate(run.states) if s != "ok") + 1
    assert "new_map" in run.states[10:recovered], run.states
    # measured: lost 10-13, new_map 14, lost 15-18, new_map 19, ok from frame 20 on (7 frames
    # after the last blind one)
    assert recovered <= 13 + _core.Config().missed_track_frames + 4, run.states
    assert run.states[recovered:] == ["ok"] * (len(run.states) - recovered)
    # The new maps start at the constant-velocity prediction: measured 0.30 m and 0.4 degrees
    # off, 0.34 m at most while tracking on.
    assert run.position_error[recovered:].max() < 0.45, run.position_error
    assert run.rotation_error[recovered:].max() < 2.0, run.rotation_error


def test_sudden_large_motion(movers: Scene) -> None:
    """A 5.2 m jump between two consecutive frames, among moving traffic: found at once."""
    order = list(range(12)) + list(range(18, 28))
    jump = np.linalg.norm(movers.poses[18, :3, 3] - movers.poses[11, :3, 3])
    assert 5.0 < jump < 5.5, jump  # 7 frames' motion in one frame period
    run = _run(movers, order)
    _assert_no_gap(run)
    assert run.states == ["ok"] * len(order)
    # measured: 0.09 m at the jump, 0.14 m at most after
    assert run.position_error[12] < 0.2 and run.position_error.max() < 0.25
    assert run.rotation_error.max() < 0.5, run.rotation_error


def test_sudden_large_motion_with_static_objects(movers: Scene) -> None:
    """The same jump with static objects on (parked cars found static vote in the camera pose).
    The prior check and the ranking of its hypotheses count label-0 keypoints only, so a pose
    one identical car further on, well explained by the cars alone, no longer wins."""
    order = list(range(12)) + list(range(18, 28))
    run = _run(movers, order, settings={"static_object_max_speed": 0.5})
    _assert_no_gap(run)
    assert run.states == ["ok"] * len(order)
    assert run.position_error[:12].max() < 0.1, run.position_error
    # measured: 1.60 m at the jump and 1.43-1.60 m after (5.2 m when the check counted every
    # inlier; 0.09 m with static objects off, which is why they stay off by default)
    assert run.position_error[12:].max() < 2.5, run.position_error
