"""A rejected frame leaves the system unchanged: rejected-then-valid == valid alone, exactly."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import motslam
from motslam import _core
from motslam.data import Sequence
from motslam.frame import Detections, FrameInput
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.validation import validate_frame


@pytest.fixture(scope="module")
def frames(tmp_path_factory: pytest.TempPathFactory) -> tuple[_core.Config, list[FrameInput]]:
    seq = Sequence(
        generate("static", tmp_path_factory.mktemp("static"), frames=8, width=320, height=96)
    )
    K = seq.K
    w, h = seq.image_size
    camera = _core.PinholeCamera(K[0, 0], K[1, 1], K[0, 2], K[1, 2], w, h)
    # 320 x 96 has fewer keypoints than the default needs to initialise.
    config = _core.Config(camera=camera, init_min_depth_features=100)
    frontend = OracleFrontend(seq)
    out = [frontend[i] for i in range(len(frontend))]
    assert all(len(f.detections) > 0 for f in out)
    return config, out


def _bad(frame: FrameInput, **changes: Any) -> FrameInput:
    """A copy of ``frame`` with fields changed after construction (unchecked)."""
    det_changes = {k[4:]: v for k, v in changes.items() if k.startswith("det_")}
    frame_changes = {k: v for k, v in changes.items() if not k.startswith("det_")}
    bad = dataclasses.replace(frame)
    bad.detections = dataclasses.replace(frame.detections)
    for name, value in frame_changes.items():
        setattr(bad, name, value)
    for name, value in det_changes.items():
        setattr(bad.detections, name, value)
    return bad


# Frames the C++ binding (types and shapes) or the engine (the rules) rejects; the Python layer
# checks nothing more (motslam.validation runs the same engine checks).
ENGINE_REJECTS: list[Callable[[FrameInput], FrameInput]] = [
    lambda f: _bad(f, image=f.image[:, :-1]),
    lambda f: _bad(f, image=f.image.astype(np.float32)),
    lambda f: _bad(f, depth=f.depth[:-1] if f.depth is not None else None),
    lambda f: _bad(f, depth=np.zeros(f.image.shape[:2], np.int32)),
    lambda f: _bad(f, det_boxes=np.full_like(f.detections.boxes, np.nan)),
    lambda f: _bad(f, det_scores=f.detections.scores[:-1]),
    lambda f: _bad(f, det_labels=np.append(f.detections.labels, 1)),
    lambda f: _bad(f, det_boxes3d=np.zeros((len(f.detections), 6))),
    lambda f: _bad(f, det_masks=f.detections.masks[:, :-1]),
    lambda f: _bad(f, det_masks=f.detections.masks.astype(np.uint8)),
    lambda f: _bad(f, timestamp=float("nan")),
    lambda f: _bad(f, det_scores=f.detections.scores + 2.0),
    lambda f: _bad(f, det_labels=np.zeros_like(f.detections.labels)),
    lambda f: _bad(f, det_boxes=f.detections.boxes[:, [2, 3, 0, 1]]),
    lambda f: _bad(f, det_boxes=f.detections.boxes + 1e4),
    lambda f: _bad(f, det_masks=np.roll(f.detections.masks, f.image.shape[1] // 2, axis=2)),
    lambda f: _bad(f, det_boxes3d=f.detections.boxes3d * np.array([1, 1, 1, -1, 1, 1, 1])),
]


def _engine_step(system: _core.System, f: FrameInput) -> _core.StepResult:
    d = f.detections
    return system.step(
        f.image,
        depth=f.depth,
        timestamp=f.timestamp,
        boxes=d.boxes,
        scores=d.scores,
        labels=d.labels,
        masks=d.masks if d.masks.size else None,
        boxes3d=d.boxes3d,
    )


def _outputs(results: list[Any], trajectory: tuple[Any, Any]) -> dict[str, Any]:
    return {
        "T_wc": np.stack([np.asarray(r.T_wc) for r in results]),
        "states": [r.tracking_state for r in results],
        "tracked": [r.num_tracked for r in results],
        "keyframes": [r.is_keyframe for r in results],
        "frame_ids": [r.frame_id for r in results],
        "times": np.asarray(trajectory[0]),
        "poses": np.asarray(trajectory[1]),
    }


def _assert_identical(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], np.ndarray):
            assert np.array_equal(a[key], b[key]), key  # exactly, not approximately
        else:
            assert a[key] == b[key], key


def _run(
    config: _core.Config,
    frames: list[FrameInput],
    step: Callable[[Any, FrameInput], Any],
    make: Callable[[], Any],
    rejects: list[Callable[[FrameInput], FrameInput]],
) -> dict[str, Any]:
    system = make()
    results = []
    for f in frames:
        for bad in rejects:
            with pytest.raises(ValueError):
                step(system, bad(f))
        results.append(step(system, f))
    return _outputs(results, system.trajectory())


def test_rejected_frames_leave_the_engine_unchanged(
    frames: tuple[_core.Config, list[FrameInput]],
) -> None:
    config, seq = frames
    plain = _run(config, seq, _engine_step, lambda: _core.System(config), [])
    assert plain["states"][-1] == "ok" and len(plain["times"]) == len(seq)
    assert len(ENGINE_REJECTS) == 17
    with_rejects = _run(config, seq, _engine_step, lambda: _core.System(config), ENGINE_REJECTS)
    _assert_identical(plain, with_rejects)


def _checked_step(system: motslam.System, f: FrameInput) -> _core.StepResult:
    validate_frame(f, system.config.camera)
    return system.step(f)


def test_rejected_frames_leave_the_system_unchanged(
    frames: tuple[_core.Config, list[FrameInput]],
) -> None:
    """Through motslam.System, each bad frame refused by motslam.validation first."""
    config, seq = frames
    make = lambda: motslam.System(config)  # noqa: E731
    plain = _run(config, seq, _checked_step, make, [])
    _assert_identical(plain, _run(config, seq, _checked_step, make, ENGINE_REJECTS))


def test_system_step_runs_the_validation(frames: tuple[_core.Config, list[FrameInput]]) -> None:
    """motslam.System.step itself rejects every bad frame, state unchanged."""
    config, seq = frames
    with pytest.raises(ValueError, match="^detections.scores: expected a real array in"):
        motslam.System(config).step(_bad(seq[0], det_scores=seq[0].detections.scores + 2.0))
    make = lambda: motslam.System(config)  # noqa: E731
    plain = _run(config, seq, motslam.System.step, make, [])
    _assert_identical(plain, _run(config, seq, motslam.System.step, make, ENGINE_REJECTS))


def test_types_and_shapes_are_checked_when_a_frame_is_made(
    frames: tuple[_core.Config, list[FrameInput]],
) -> None:
    """A frame of the wrong types or shapes never exists; one with bad values (scores out of
    range, an infinite timestamp) does, and the engine's checks refuse it."""
    config, seq = frames
    f = seq[0]
    fields = {k: getattr(f.detections, k) for k in ("boxes", "labels", "masks", "boxes3d")}
    with pytest.raises(ValueError, match="^detections.scores: expected"):
        Detections(scores=f.detections.scores[:-1], **fields)
    with pytest.raises(ValueError, match="^timestamp: expected"):
        FrameInput(image=f.image, depth=f.depth, detections=f.detections, timestamp="0.1")  # type: ignore[arg-type]
    bad = FrameInput(
        image=f.image,
        depth=f.depth,
        detections=Detections(scores=f.detections.scores + 2.0, **fields),
        timestamp=np.inf,
    )
    with pytest.raises(ValueError, match="^timestamp: expected a finite number"):
        validate_frame(bad, config.camera)
    bad.timestamp = f.timestamp
    with pytest.raises(ValueError, match="^detections.scores: expected"):
        validate_frame(bad, config.camera)


def test_a_timestamp_not_after_the_previous_is_rejected(
    frames: tuple[_core.Config, list[FrameInput]],
) -> None:
    """Equal and earlier timestamps are refused, naming the previous one; state unchanged."""
    config, seq = frames
    assert np.all(np.diff([f.timestamp for f in seq]) > 0)
    plain = _run(config, seq, motslam.System.step, lambda: motslam.System(config), [])
    system = motslam.System(config)
    results = []
    for k, f in enumerate(seq):
        if k > 0:
            previous = seq[k - 1].timestamp
            for t in (previous, np.nextafter(previous, -np.inf), previous - 10.0, 0.0):
                with pytest.raises(
                    ValueError,
                    match=rf"^timestamp: expected a value greater "
                    rf"than the previous frame's {previous!r}, got",
                ):
                    system.step(_bad(f, timestamp=float(t)))
        results.append(system.step(f))
    _assert_identical(plain, _outputs(results, system.trajectory()))
    # The message names the previous value.
    with pytest.raises(ValueError, match=rf"previous frame's {seq[-1].timestamp!r}, got"):
        system.step(_bad(seq[-1], timestamp=seq[-1].timestamp))
