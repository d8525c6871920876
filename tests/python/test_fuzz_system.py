"""Fuzzing the SLAM entry points: _core.System.step, motslam.System.step, the frame
constructors, Config and System construction.

Property: a clean result or ValueError / TypeError, never a crash or another exception; a
clean step returns a finite pose. Frames are small (64 x 96) textured noise with random
depth, so that the engine initialises and tracks on many examples and the fuzzed detections
travel through the whole step, not only the checks at the door.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from test_fuzz_arrays import (
    DTYPES,
    FLOAT_DTYPES,
    FUZZ,
    arrays,
    crash_fixed,
    finite_or_special,
    fuzz_summary,  # noqa: F401  (the case count)
    mostly,
    outcome,
    scalars,
)

import motslam
from motslam import _core
from motslam.frame import Detections, FrameInput
from motslam.validation import validate_config, validate_frame

H, W = 64, 96
CAMERA = _core.PinholeCamera(60.0, 60.0, 48.0, 32.0, W, H)


def _config(**changes: Any) -> _core.Config:
    return _core.Config(
        camera=CAMERA,
        n_features=150,
        n_levels=3,
        init_min_depth_features=10,
        min_tracked_inliers=5,
        **changes,
    )


@st.composite
def textured(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    """A noise image with enough corners to initialise, and its random depth (m)."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    image = rng.integers(0, 256, size=(H, W), dtype=np.uint8)
    if draw(st.booleans()):
        image = np.repeat(image[..., None], 3, axis=2)
    depth = rng.uniform(0.5, 30.0, size=(H, W)).astype(np.float32)
    holes = rng.random((H, W)) < draw(st.sampled_from([0.0, 0.1, 0.9]))
    with np.errstate(over="ignore"):
        depth[holes] = draw(finite_or_special())
    return image, depth


@st.composite
def detection_fields(draw: st.DrawFn) -> dict[str, Any]:
    """Detections: valid ones with some fields replaced by hostile array-likes."""
    n = draw(st.integers(0, 4))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    x1 = rng.uniform(-5, W - 2, n)
    y1 = rng.uniform(-5, H - 2, n)
    boxes = np.c_[x1, y1, x1 + rng.uniform(1, 15, n), y1 + rng.uniform(1, 15, n)]
    masks = np.zeros((n, H, W), bool)
    for k in range(n):
        u0, v0 = max(int(boxes[k, 0]), 0), max(int(boxes[k, 1]), 0)
        masks[k, v0 : int(boxes[k, 3]), u0 : int(boxes[k, 2])] = True
    fields: dict[str, Any] = {
        "boxes": boxes,
        "scores": rng.uniform(0, 1, n),
        "labels": rng.integers(1, 6, n).astype(np.int32),
        "masks": masks,
        "boxes3d": np.where(
            rng.random((n, 1)) < 0.5,
            np.c_[rng.normal(0, 3, (n, 3)), rng.uniform(0.5, 4, (n, 3)), rng.normal(0, 1, n)],
            np.nan,
        ),
    }
    if draw(st.booleans()):  # an instance map instead of masks
        instance_map = np.zeros((H, W), np.int32)
        for k in range(n - 1, -1, -1):
            instance_map[masks[k]] = k + 1
        fields["masks"] = instance_map.astype(draw(st.sampled_from([np.int32, np.uint8])))
    shapes = {"boxes": (n, 4), "scores": (n,), "labels": (n,), "boxes3d": (n, 7)}
    shapes["masks"] = (n, H, W) if fields["masks"].ndim == 3 else (H, W)
    for name in draw(st.lists(st.sampled_from(sorted(shapes)), max_size=2, unique=True)):
        fields[name] = draw(arrays(shapes[name], DTYPES, max_side=5))
    return fields


# Regression (fixed): the binding's masks conversion read a freed copy when the masks were
# not already int32 (an (H, W) map) or C-contiguous bool ((N, H, W)): ``ensure(a).unchecked()``
# kept a view of a temporary, a heap use-after-free that AddressSanitizer stops on (the
# sanitizer run preloads ASan into the child too). A crash would kill this interpreter, so the
# reproducer runs in a child, and the properties below feed such masks unaltered.
MASKS_UAF = """
import numpy as np
from motslam import _core
rng = np.random.default_rng(0)
image = rng.integers(0, 256, (64, 96), dtype=np.uint8)
depth = np.full((64, 96), 5.0, np.float32)
camera = _core.PinholeCamera(60.0, 60.0, 48.0, 32.0, 96, 64)
for _ in range(10):
    system = _core.System(_core.Config(camera=camera))
    out = system.step(image, depth=depth, masks=np.zeros((64, 96), np.uint8))
    assert out.tracking_state in ("ok", "initializing"), out.tracking_state
# An int64 map and non-contiguous bool masks, both converted by the binding.
boxes = np.array([[0.0, 0.0, 10.0, 10.0], [20.0, 20.0, 30.0, 30.0]])
bool_masks = np.zeros((2, 96, 64), bool).transpose(0, 2, 1)
bool_masks[0, :10, :10] = bool_masks[1, 20:30, 20:30] = True
int_map = np.zeros((64, 96), np.int64)
int_map[:10, :10], int_map[20:30, 20:30] = 1, 2
for masks in (int_map, bool_masks):
    system = _core.System(_core.Config(camera=camera))
    for t in range(3):
        system.step(image, depth=depth, timestamp=0.1 * t, boxes=boxes,
                    scores=np.array([0.95, 0.95]), labels=np.array([1, 1], np.int32), masks=masks)
"""


def test_masks_use_after_free_stays_fixed() -> None:
    assert crash_fixed(MASKS_UAF)


def _engine_step(system: _core.System, image: Any, depth: Any, t: Any, d: dict[str, Any]) -> Any:
    return system.step(
        image,
        depth=depth,
        timestamp=t,
        boxes=d.get("boxes"),
        scores=d.get("scores"),
        labels=d.get("labels"),
        masks=d.get("masks"),
        boxes3d=d.get("boxes3d"),
    )


def _passes(check: Callable[[], None]) -> bool:
    """True after ``check()`` returns (it raises otherwise)."""
    check()
    return True


def _assert_clean(result: Any) -> None:
    T_wc = np.asarray(result.T_wc)
    assert T_wc.shape == (4, 4) and np.all(np.isfinite(T_wc))
    assert result.tracking_state in ("initializing", "ok", "lost", "relocalized")


def _count_state(result: Any) -> None:
    """Counts the tracking states the fuzzed steps reach (tracking, not only the door)."""
    outcome(f"state of a fuzzed step: {result.tracking_state}", lambda: None)


@FUZZ
@given(
    scene=textured(),
    shifts=st.lists(st.integers(-2, 2), min_size=0, max_size=2),
    image=st.one_of(st.none(), arrays((H, W, 3), [np.uint8])),
    depth=st.one_of(st.none(), arrays((H, W), FLOAT_DTYPES)),
    timestamp=mostly(0.1, scalars()),
    det=detection_fields(),
    omit=st.lists(
        st.sampled_from(["depth", "boxes", "scores", "labels", "masks", "boxes3d"]), max_size=3
    ),
    mode=st.sampled_from(["motslam", "rgbd", "mono"]),
)
def test_core_system_step(
    scene: tuple[np.ndarray, np.ndarray],
    shifts: list[int],
    image: Any,
    depth: Any,
    timestamp: Any,
    det: dict[str, Any],
    omit: list[str],
    mode: str,
) -> None:
    """_core.System.step, each argument hostile or left out, after 0-2 valid frames of a
    slowly moving scene (so it is often tracking); a valid frame after it."""
    system = _core.System(_config(mode=mode))
    base_image, base_depth = scene
    shift = 0
    for i, step in enumerate(shifts):
        shift += step
        _assert_clean(
            system.step(
                np.roll(base_image, shift, axis=1),
                depth=np.roll(base_depth, shift, axis=1),
                timestamp=0.1 * i,
            )
        )
    last_image, last_depth = base_image, base_depth
    image = last_image if image is None else image
    depth = last_depth if depth is None and "depth" not in omit else depth
    for name in omit:
        det.pop(name, None)
    result = outcome(
        "_core.System.step", lambda: _engine_step(system, image, depth, timestamp, det)
    )
    if result is not None:
        _assert_clean(result)
        _count_state(result)
        outcome("_core.System.trajectory", system.trajectory)
    # Whatever happened, the system goes on with a valid frame (after the last accepted one).
    last = system.last_timestamp()
    t_next = 99.0 if last is None or last < 99.0 else float(np.nextafter(last, np.inf))
    if np.isfinite(t_next):
        _assert_clean(system.step(last_image, depth=last_depth, timestamp=t_next))


@FUZZ
@given(
    frame=textured(),
    det=detection_fields(),
    timestamp=mostly(0.5, scalars()),
    after=st.booleans(),
)
def test_frame_input_and_system_step(
    frame: tuple[np.ndarray, np.ndarray], det: dict[str, Any], timestamp: Any, after: bool
) -> None:
    """Detections / FrameInput constructors, and motslam.System.step on what they let in.

    With ``after``, the hostile fields are set on a valid frame after construction (so they
    reach System.step unchecked by the constructors)."""
    image, depth = frame
    system = motslam.System(_config())
    if after:
        fi = FrameInput(image=image, depth=depth)
        for name, value in det.items():
            setattr(fi.detections, name, value)
        fi.timestamp = timestamp
    else:
        dets = outcome("Detections(...)", lambda: Detections(**det))
        if dets is None:
            return
        fi = outcome(
            "FrameInput(...)",
            lambda: FrameInput(image=image, depth=depth, detections=dets, timestamp=timestamp),
        )
        if fi is None:
            return
    result = outcome("motslam.System.step", lambda: system.step(fi))
    if result is not None:
        _assert_clean(result)
        _count_state(result)


@FUZZ
@given(
    frame=textured(),
    det=detection_fields(),
    timestamp=mostly(0.5, scalars()),
    image=mostly(None, arrays((H, W, 3), [np.uint8])),
    depth=mostly(None, arrays((H, W), FLOAT_DTYPES)),
)
def test_validation_is_at_least_as_strict_as_the_engine(
    frame: tuple[np.ndarray, np.ndarray],
    det: dict[str, Any],
    timestamp: Any,
    image: Any,
    depth: Any,
) -> None:
    """Whatever validate_frame accepts, the engine accepts: motslam.System.step never gets a
    ValueError from C++ for a frame the Python rules passed."""
    fi = FrameInput(image=frame[0], depth=frame[1])
    for name, value in det.items():
        setattr(fi.detections, name, value)
    fi.timestamp = timestamp
    if image is not None:
        fi.image = image
    if depth is not None:
        fi.depth = depth
    accepted = outcome("validate_frame", lambda: _passes(lambda: validate_frame(fi, CAMERA)))
    d = fi.detections
    engine = _core.System(_config())
    masks = d.masks if np.asarray(d.masks).size else None
    args = {"boxes": d.boxes, "scores": d.scores, "labels": d.labels, "masks": masks}
    args["boxes3d"] = d.boxes3d
    if not accepted:
        outcome(
            "_core.System.step (not validated)",
            lambda: _engine_step(engine, fi.image, fi.depth, fi.timestamp, args),
        )
        return
    try:
        result = _engine_step(engine, fi.image, fi.depth, fi.timestamp, args)
    except (ValueError, TypeError) as error:
        raise AssertionError(
            f"validate_frame accepted a frame the engine refuses: {error}"
        ) from None
    outcome("_core.System.step (validated)", lambda: None)
    _assert_clean(result)


# Every numeric setting of the engine's field table (Config.sort's are set through its struct).
_NUMERIC = [f for f in _core.config_fields() if f["type"] != "bool" and f["group"] != "sort"]
_INT_SETTINGS = sorted(f["attribute"] for f in _NUMERIC if f["type"] == "int")
_FLOAT_SETTINGS = sorted(f["attribute"] for f in _NUMERIC if f["type"] == "float")


@FUZZ
@given(
    ints=st.dictionaries(st.sampled_from(_INT_SETTINGS), st.integers(-3, 40), max_size=4),
    floats=st.dictionaries(
        st.sampled_from(_FLOAT_SETTINGS),
        st.one_of(finite_or_special(), st.floats(-1.0, 3.0)),
        max_size=4,
    ),
    junk=mostly(
        {},
        st.dictionaries(
            st.sampled_from(["n_features", "fps", "mode", "camera", "fuse_points", "nonsense"]),
            st.one_of(scalars(), st.just("rgbd"), st.just("stereo")),
            max_size=2,
        ),
    ),
    frame=textured(),
)
def test_config_and_system(
    ints: dict[str, int],
    floats: dict[str, float],
    junk: dict[str, Any],
    frame: tuple[np.ndarray, np.ndarray],
) -> None:
    """Config(**kwargs), validate_config, and a System made from what validate_config passes
    (two steps): a config that passes validation must run."""
    config = outcome("Config(...)", lambda: _config(**{**ints, **floats, **junk}))
    if config is None:
        return
    if outcome("validate_config", lambda: _passes(lambda: validate_config(config))) is None:
        return
    try:
        system = _core.System(config)
    except ValueError as error:
        raise AssertionError(
            f"validate_config passed a Config the engine refuses: {error}"
        ) from None
    image, depth = frame
    for i in range(2):
        _assert_clean(system.step(image, depth=depth, timestamp=float(i)))


@FUZZ
@given(
    fields=st.dictionaries(
        st.sampled_from(["image", "depth", "detections", "timestamp"]),
        st.one_of(arrays((H, W, 3), [np.uint8]), scalars(), st.just(Detections())),
        max_size=4,
    )
)
def test_frame_input_fields(fields: dict[str, Any]) -> None:
    fields.setdefault("image", np.zeros((H, W), np.uint8))
    fi = outcome("FrameInput(**fields)", lambda: FrameInput(**fields))
    if fi is not None:
        assert isinstance(fi.image, np.ndarray) and fi.image.dtype == np.uint8
        assert dataclasses.is_dataclass(fi)
