"""Validation of FrameInput and Detections: one test per rule, each bad field named. Types and
shapes are checked when a frame is made (Python), the rules on values by the engine
(motslam.validation.validate_frame runs its checks)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
import torch

import motslam
from motslam import _core
from motslam.frame import Detections, FrameInput
from motslam.validation import validate_frame

H, W = 12, 16
CAMERA = _core.PinholeCamera(20.0, 20.0, 8.0, 6.0, W, H)


def _detections(**changes: Any) -> dict[str, Any]:
    """Fields of two valid detections (masks inside their boxes), with changes."""
    masks = np.zeros((2, H, W), dtype=bool)
    masks[0, 2:6, 1:5] = True
    masks[1, 6:10, 9:14] = True
    fields: dict[str, Any] = {
        "boxes": np.array([[1.0, 2.0, 5.0, 6.0], [9.0, 6.0, 14.0, 10.0]]),
        "scores": np.array([0.9, 0.4]),
        "labels": np.array([1, 2], dtype=np.int32),
        "masks": masks,
        "boxes3d": np.array([[1.0, 1.5, 10.0, 1.5, 1.6, 3.9, 0.1], [np.nan] * 7]),
    }
    fields.update(changes)
    return fields


def _frame(**changes: Any) -> dict[str, Any]:
    fields: dict[str, Any] = {
        "image": np.zeros((H, W, 3), dtype=np.uint8),
        "depth": np.full((H, W), 5.0, dtype=np.float32),
        "detections": Detections(**_detections()),
        "timestamp": 0.1,
    }
    fields.update(changes)
    return fields


def test_valid_frame_and_detections_are_kept_without_copies() -> None:
    fields = _frame()
    frame = FrameInput(**fields)
    validate_frame(frame, CAMERA)
    assert frame.image is fields["image"] and frame.depth is fields["depth"]
    det = frame.detections
    assert det.boxes.shape == (2, 4) and len(det) == 2


@pytest.mark.parametrize(
    "changes",
    [
        {},  # defaults: N = 0
        {"boxes": np.zeros((0, 4)), "scores": np.zeros(0), "labels": np.zeros(0, np.int64)},
        {
            "boxes": np.zeros((0, 4), np.float32),
            "scores": np.zeros(0, np.float32),
            "labels": np.zeros(0, np.uint8),
            "masks": np.zeros((0, H, W), bool),
            "boxes3d": np.zeros((0, 7)),
        },
    ],
)
def test_empty_detections_are_valid(changes: dict[str, Any]) -> None:
    det = Detections(**changes)
    assert len(det) == 0
    validate_frame(FrameInput(**_frame(detections=det)), CAMERA)


def test_accepted_variants() -> None:
    # (H, W) grey image, float64 depth, no depth, int map masks, NaN/inf/negative depth,
    # non-contiguous image (copied by the binding), boxes past the border, integer boxes.
    instance_map = np.zeros((H, W), dtype=np.int16)
    instance_map[2:6, 1:5] = 1
    instance_map[6:10, 9:14] = 2
    depth = np.full((H, W), np.nan, np.float64)
    depth[0, :3] = [np.inf, -1.0, 0.0]
    wide = np.zeros((H, 2 * W, 3), np.uint8)
    boxes = np.array([[-3.0, -2.0, 5.0, 6.0], [9.0, 6.0, W + 8.0, H + 1.0]])
    for frame in [
        _frame(image=np.zeros((H, W), np.uint8)),
        _frame(depth=depth),
        _frame(depth=None),
        _frame(image=wide[:, ::2]),
        _frame(image=np.zeros((W, H, 3), np.uint8).transpose(1, 0, 2)),
        _frame(detections=Detections(**_detections(masks=instance_map))),
        _frame(detections=Detections(**_detections(masks=np.zeros((0, 0, 0), bool)))),
        _frame(detections=Detections(**_detections(boxes=boxes))),
        _frame(
            detections=Detections(**_detections(boxes=np.array([[1, 2, 5, 6], [9, 6, 14, 10]])))
        ),
        _frame(timestamp=np.float32(3.5)),
        _frame(timestamp=7),
    ]:
        validate_frame(FrameInput(**frame), CAMERA)


def test_torch_tensors_become_numpy_views() -> None:
    fields = _detections()
    tensors: dict[str, Any] = {
        k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in fields.items()
    }
    det = Detections(**tensors)
    assert isinstance(det.boxes, np.ndarray) and isinstance(det.masks, np.ndarray)
    assert np.shares_memory(det.boxes, tensors["boxes"].numpy())
    image = torch.zeros((H, W, 3), dtype=torch.uint8)
    frame = FrameInput(image=image, detections=det)  # type: ignore[arg-type]
    assert isinstance(frame.image, np.ndarray)
    validate_frame(frame, CAMERA)
    with pytest.raises(ValueError, match="^image: expected a numeric array"):
        FrameInput(image=torch.zeros((H, W), dtype=torch.float32, requires_grad=True))  # type: ignore[arg-type]


# (field named at the start of the message, changes to the detections) -> ValueError when the
# Detections are made: wrong types and shapes.
BAD_DETECTION_SHAPES: list[tuple[str, dict[str, Any]]] = [
    ("detections.boxes", {"boxes": np.zeros((2, 5))}),
    ("detections.boxes", {"boxes": np.zeros(4)}),
    ("detections.boxes", {"boxes": np.ones((2, 4), dtype=bool)}),
    ("detections.boxes", {"boxes": np.array([["a", "b", "c", "d"]] * 2)}),
    ("detections.boxes", {"boxes": None}),
    ("detections.scores", {"scores": np.array([0.9])}),
    ("detections.scores", {"scores": np.array([[0.9, 0.4]])}),
    ("detections.labels", {"labels": np.array([1.0, 2.0])}),
    ("detections.labels", {"labels": np.array([1, 2, 3])}),
    ("detections.boxes3d", {"boxes3d": np.zeros((2, 6))}),
    ("detections.boxes3d", {"boxes3d": np.zeros((1, 7))}),
    ("detections.masks", {"masks": np.zeros((3, H, W), bool)}),
    ("detections.masks", {"masks": np.zeros((2, H, W), np.uint8)}),
    ("detections.masks", {"masks": np.zeros((H, W), bool)}),
    ("detections.masks", {"masks": np.zeros((H, W), np.float32)}),
    ("detections.masks", {"masks": np.zeros((2, 1, H, W), bool)}),
    ("detections.masks", {"masks": np.zeros(5, bool)}),
]
# ... and bad values, which the engine refuses (validate_frame, System.step).
BAD_DETECTION_VALUES: list[tuple[str, dict[str, Any]]] = [
    ("detections.boxes", {"boxes": np.array([[1.0, 2.0, 5.0, np.nan], [9.0, 6.0, 14.0, 10.0]])}),
    ("detections.boxes", {"boxes": np.array([[1.0, 2.0, 5.0, 6.0], [9.0, 6.0, np.inf, 10.0]])}),
    ("detections.boxes", {"boxes": np.array([[5.0, 2.0, 1.0, 6.0], [9.0, 6.0, 14.0, 10.0]])}),
    ("detections.boxes", {"boxes": np.array([[1.0, 6.0, 5.0, 6.0], [9.0, 6.0, 14.0, 10.0]])}),
    ("detections.scores", {"scores": np.array([0.9, 1.5])}),
    ("detections.scores", {"scores": np.array([-0.1, 0.5])}),
    ("detections.scores", {"scores": np.array([np.nan, 0.5])}),
    ("detections.labels", {"labels": np.array([0, 2])}),
    ("detections.labels", {"labels": np.array([1, 6])}),
    ("detections.labels", {"labels": np.array([1, -1])}),
    ("detections.boxes3d", {"boxes3d": np.array([[1.0, 1.5, 10.0, 1.5, 1.6, np.nan, 0.1]] * 2)}),
    ("detections.boxes3d", {"boxes3d": np.array([[1.0, 1.5, 10.0, 1.5, 1.6, np.inf, 0.1]] * 2)}),
    ("detections.boxes3d", {"boxes3d": np.array([[1.0, 1.5, 10.0, 1.5, 0.0, 3.9, 0.1]] * 2)}),
    ("detections.boxes3d", {"boxes3d": np.array([[1.0, 1.5, 10.0, -1.5, 1.6, 3.9, 0.1]] * 2)}),
    ("detections.masks", {"masks": np.full((H, W), 3, np.int32)}),
    ("detections.masks", {"masks": np.full((H, W), -1, np.int32)}),
]


@pytest.mark.parametrize(("field", "changes"), BAD_DETECTION_SHAPES)
def test_bad_detection_shapes_raise_naming_the_field(field: str, changes: dict[str, Any]) -> None:
    with pytest.raises(ValueError, match=f"^{field}: expected"):
        Detections(**_detections(**changes))
    # The same fields set after construction are caught by validate_frame.
    frame = FrameInput(**_frame())
    for name, value in changes.items():
        setattr(frame.detections, name, value)
    with pytest.raises(ValueError, match=f"^{field}: expected"):
        validate_frame(frame, CAMERA)


@pytest.mark.parametrize(("field", "changes"), BAD_DETECTION_VALUES)
def test_bad_detection_values_raise_naming_the_field(field: str, changes: dict[str, Any]) -> None:
    frame = FrameInput(**_frame(detections=Detections(**_detections(**changes))))
    with pytest.raises(ValueError, match=f"^{field}: expected"):
        validate_frame(frame, CAMERA)
    with pytest.raises(ValueError, match=f"^{field}: expected"):
        motslam.System(motslam.Config(camera=CAMERA)).step(frame)


def _swapped_masks() -> np.ndarray:
    """The two masks of _detections in each other's place (a sort that forgot the masks)."""
    return np.asarray(_detections()["masks"][::-1])


def _check(**detection_changes: Any) -> None:
    validate_frame(FrameInput(**_frame(detections=Detections(**_detections(**detection_changes)))))


def test_masks_must_agree_with_their_boxes() -> None:
    with pytest.raises(ValueError, match=r"^detections.masks: expected mask 0 to lie in its box"):
        _check(masks=_swapped_masks())
    instance_map = np.zeros((H, W), np.int32)
    instance_map[2:6, 1:5] = 2  # detection 1's pixels where detection 0 is
    instance_map[6:10, 9:14] = 1
    with pytest.raises(ValueError, match=r"^detections.masks: expected mask 0 to lie in its box"):
        _check(masks=instance_map)
    # A mask a few pixels larger than its box (a dilated mask, a noisy box) is fine; more
    # than half of it outside the box grown by 25 % (at least 4 px) is not.
    masks = np.asarray(_detections()["masks"]).copy()
    masks[0, 1:8, 0:7] = True  # box 0 is [1, 2, 5, 6]; grown by 4 px it holds all 49 pixels
    _check(masks=masks)
    masks[0, :, :] = False
    masks[0, 0:2, 8:14] = True  # 12 pixels, columns 8 and 9 within the grown box (u <= 10)
    masks[0, 2, 2] = True
    with pytest.raises(ValueError, match=r"^detections.masks: expected mask 0.*got 8 of its 13"):
        _check(masks=masks)
    # An empty mask is no mask: valid.
    masks[0] = False
    _check(masks=masks)


@pytest.mark.parametrize(
    ("field", "frame_changes"),
    [
        ("image", {"image": np.zeros((H, W, 3), np.float32)}),
        ("image", {"image": np.zeros((H, W, 3), np.uint16)}),
        ("image", {"image": np.zeros((H, W, 4), np.uint8)}),
        ("image", {"image": np.zeros((H, W, 1), np.uint8)}),
        ("image", {"image": np.zeros((H * W,), np.uint8)}),
        ("image", {"image": np.zeros((0, W), np.uint8)}),
        ("image", {"image": [[0, 1], [2, 3]]}),
        ("image", {"image": None}),
        ("depth", {"depth": np.zeros((H, W), np.float16)}),
        ("depth", {"depth": np.zeros((H, W), np.uint16)}),
        ("depth", {"depth": np.zeros((H, W - 1), np.float32)}),
        ("depth", {"depth": np.zeros((H, W, 1), np.float32)}),
        ("timestamp", {"timestamp": "0.1"}),
        ("timestamp", {"timestamp": None}),
        ("timestamp", {"timestamp": True}),
        ("timestamp", {"timestamp": np.array([0.1, 0.2])}),
        ("detections", {"detections": {"boxes": np.zeros((0, 4))}}),
        ("detections.masks", {"detections": "masks", "masks": np.zeros((2, H, W + 1), bool)}),
        ("detections.masks", {"detections": "masks", "masks": np.zeros((H + 1, W), np.int32)}),
    ],
)
def test_bad_frame_shapes_raise_naming_the_field(field: str, frame_changes: dict[str, Any]) -> None:
    """Types and shapes, the image's size included: checked when the frame is made, and by
    validate_frame when set afterwards."""
    if frame_changes.get("detections") == "masks":
        # Valid Detections on their own: their masks break only the image's size.
        masks = frame_changes["masks"]
        frame_changes = {"detections": _unchecked(Detections, **_detections(masks=masks))}
    with pytest.raises(ValueError, match=f"^{field}: expected"):
        FrameInput(**_frame(**frame_changes))
    frame = FrameInput(**_frame())
    for name, value in frame_changes.items():
        setattr(frame, name, value)
    with pytest.raises(ValueError, match=f"^{field}: expected"):
        validate_frame(frame, CAMERA)


@pytest.mark.parametrize(
    ("field", "frame_changes", "detection_changes"),
    [
        ("timestamp", {"timestamp": np.nan}, {}),
        ("timestamp", {"timestamp": -np.inf}, {}),
        ("detections.boxes", {}, {"boxes": np.array([[-9.0, 2.0, -1.0, 6.0], [9, 6, 14, 10]])}),
        ("detections.boxes", {}, {"boxes": np.array([[1.0, 2.0, 5.0, 6.0], [9, H + 1, 14, 20]])}),
        ("detections.boxes", {}, {"boxes": np.array([[0.0, 0.0, 0.5, 0.4], [W + 0.5, 0, 20, 5]])}),
    ],
)
def test_bad_frame_values_raise_naming_the_field(
    field: str, frame_changes: dict[str, Any], detection_changes: dict[str, Any]
) -> None:
    """Rules on values (finite timestamps, boxes meeting the image): the engine's."""
    if detection_changes:
        frame_changes = {"detections": Detections(**_detections(**detection_changes))}
    frame = FrameInput(**_frame(**frame_changes))
    with pytest.raises(ValueError, match=f"^{field}: expected"):
        validate_frame(frame, CAMERA)
    with pytest.raises(ValueError, match=f"^{field}: expected"):
        motslam.System(motslam.Config(camera=CAMERA)).step(frame)


def _unchecked(cls: type[Any], **fields: Any) -> Any:
    """An instance made without its __post_init__ checks."""
    obj = object.__new__(cls)
    for f in dataclasses.fields(obj):
        setattr(obj, f.name, fields[f.name])
    return obj


def test_detections_alone_pass_when_only_the_image_size_breaks_them() -> None:
    """Without an image size, masks of another size are fine."""
    det = Detections(**_detections(masks=np.zeros((2, 5, 7), bool)))
    det.check()
    with pytest.raises(ValueError, match="^detections.masks: expected"):
        det.check((H, W))


def test_the_camera_size_is_checked() -> None:
    frame = FrameInput(**_frame())
    other = _core.PinholeCamera(20.0, 20.0, 8.0, 6.0, W + 2, H)
    with pytest.raises(ValueError, match=rf"^image: expected .*\({H}, {W + 2}\).*camera"):
        validate_frame(frame, other)
    with pytest.raises(ValueError, match="^frame: expected a motslam.FrameInput"):
        validate_frame(_frame(), CAMERA)  # type: ignore[arg-type]


def test_messages_name_the_expected_form() -> None:
    with pytest.raises(ValueError) as info:
        _check(scores=np.array([0.9, 1.5]))
    expected = "detections.scores: expected a real array in [0, 1], got 1.5 at index 1"
    assert str(info.value) == expected
    with pytest.raises(ValueError) as info:
        _check(labels=np.array([1, 9]))
    assert str(info.value) == (
        "detections.labels: expected integer class ids (1 Car, 2 Pedestrian, 3 Cyclist, 4 Van, "
        "5 Truck), got 9 at index 1"
    )
    with pytest.raises(ValueError) as info:
        FrameInput(**_frame(depth=np.zeros((H, 3), np.float32)))
    assert str(info.value) == (
        f"depth: expected None or a float32/float64 array of shape ({H}, {W}) (the image's), "
        f"got shape ({H}, 3)"
    )
