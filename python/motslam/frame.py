"""Per-frame inputs of the SLAM system (docs/design.md section 3, the ``step`` contract).

Both classes check the types and shapes of their fields when they are made and raise
``ValueError("<field>: expected <form>, got <what>")`` naming the first bad one. The rules on
values (finite boxes inside the image, scores in [0, 1], class ids, masks inside their boxes,
finite and increasing timestamps) are the engine's own: ``System.step`` checks them, and
:func:`motslam.validation.validate_frame` runs the same checks without a system.

Array fields are stored as numpy arrays without copies: numpy input is kept as it is, torch CPU
tensors and other array objects become numpy views of the same memory.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["Detections", "FrameInput", "as_array", "seconds"]


def _shape_text(shape: tuple[int, ...]) -> str:
    return "(" + ", ".join(str(s) for s in shape) + (",)" if len(shape) == 1 else ")")


def as_array(value: object, field: str) -> npt.NDArray[Any]:
    """``value`` as a numpy array without a copy (numpy arrays are returned as they are).

    Accepts anything numpy reads without copying its meaning: arrays, the buffer protocol,
    ``__array__`` (torch CPU tensors). Raises ``ValueError`` naming ``field`` for None,
    strings, ragged sequences, objects numpy cannot read (a CUDA tensor, a tensor that
    requires grad) and arrays of a non-numeric dtype.
    """
    if isinstance(value, np.ndarray):
        array = value
    elif value is None or isinstance(value, (str, bytes)):
        raise ValueError(f"{field}: expected a numeric array, got {type(value).__name__}")
    else:
        try:
            array = np.asarray(value)
        except Exception as error:  # torch raises TypeError/RuntimeError, numpy ValueError
            raise ValueError(
                f"{field}: expected a numeric array (numpy or a CPU tensor without grad), "
                f"got {type(value).__name__} ({error})"
            ) from None
    if array.dtype.kind not in "biuf":
        raise ValueError(
            f"{field}: expected a numeric array, got dtype {array.dtype} of {type(value).__name__}"
        )
    return array


def _rows(array: npt.NDArray[Any], field: str, n: int | None, cols: int) -> None:
    shape = "(N, " + str(cols) + ")" if n is None else _shape_text((n, cols))
    form = f"a real array of shape {shape}" + ("" if n is None else " (one row per box)")
    if array.dtype.kind not in "iuf":
        raise ValueError(f"{field}: expected {form}, got dtype {array.dtype}")
    if array.ndim != 2 or array.shape[1] != cols or (n is not None and array.shape[0] != n):
        raise ValueError(f"{field}: expected {form}, got shape {_shape_text(array.shape)}")


def _vector(array: npt.NDArray[Any], field: str, n: int, form: str, kinds: str) -> None:
    if array.shape != (n,):
        raise ValueError(
            f"{field}: expected {form} of shape ({n},) (one per box), "
            f"got shape {_shape_text(array.shape)}"
        )
    if array.dtype.kind not in kinds:
        raise ValueError(f"{field}: expected {form}, got dtype {array.dtype}")


def _check_masks(masks: npt.NDArray[Any], n: int, size: tuple[int, int] | None) -> None:
    field = "detections.masks"
    hw = "H, W" if size is None else f"{size[0]}, {size[1]}"
    form = (
        f"an empty array (no masks), a bool array ({n}, {hw}) or an integer instance map "
        f"({hw}) with values 0..{n} (k + 1 = detection k)"
    )
    if masks.size == 0:
        return
    if masks.ndim == 3:
        if masks.dtype != np.bool_:
            raise ValueError(
                f"{field}: expected {form}, got dtype {masks.dtype} of shape (N, H, W)"
            )
        if masks.shape[0] != n or (size is not None and masks.shape[1:] != size):
            raise ValueError(f"{field}: expected {form}, got shape {_shape_text(masks.shape)}")
    elif masks.ndim == 2:
        if masks.dtype.kind not in "iu":
            raise ValueError(f"{field}: expected {form}, got dtype {masks.dtype} of shape (H, W)")
        if size is not None and masks.shape != size:
            raise ValueError(f"{field}: expected {form}, got shape {_shape_text(masks.shape)}")
    else:
        raise ValueError(f"{field}: expected {form}, got shape {_shape_text(masks.shape)}")


def seconds(t: object) -> float:
    """``t`` as a float if it is a real number (0-d arrays and tensors too), else
    ``ValueError`` naming the timestamp; whether it is finite is the engine's rule."""
    form = "a finite number of seconds"
    if isinstance(t, (bool, np.bool_, str, bytes)) or np.ndim(t) != 0:  # type: ignore[arg-type]
        raise ValueError(f"timestamp: expected {form}, got {t!r}")
    if isinstance(t, np.complexfloating):
        raise ValueError(f"timestamp: expected {form}, got {t!r}")
    if not isinstance(t, (numbers.Real, np.number)):
        try:
            return float(t)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise ValueError(f"timestamp: expected {form}, got {t!r}") from None
    return float(t)  # type: ignore[arg-type]


def _empty_masks() -> npt.NDArray[np.bool_]:
    return np.zeros((0, 0, 0), dtype=bool)


@dataclass
class Detections:
    """The network outputs of one frame, one row per detected object.

    Attributes:
        boxes: (N, 4) float, 2D boxes ``x1 y1 x2 y2`` in pixels.
        scores: (N,) float in [0, 1].
        labels: (N,) int class ids of :mod:`motslam.labels`.
        masks: (N, H, W) bool instance masks, or an (H, W) int instance map whose value
            ``k + 1`` marks detection ``k`` (0 = no detection), or empty when absent.
        boxes3d: (N, 7) float ``[x, y, z, h, w, l, ry]`` in the camera frame (KITTI
            convention, location = bottom centre); a NaN row where there is no 3D box.
    """

    boxes: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 4)))
    scores: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0,)))
    labels: npt.NDArray[np.int32] = field(default_factory=lambda: np.zeros((0,), np.int32))
    masks: npt.NDArray[np.generic] = field(default_factory=_empty_masks)
    boxes3d: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 7)))

    def __post_init__(self) -> None:
        self.check()

    def check(self, size: tuple[int, int] | None = None) -> None:
        """Checks the types and shapes of the fields (and converts array objects to numpy).

        Args:
            size: ``(H, W)`` of the image the masks must have; None leaves it unchecked.
        """
        self.boxes = as_array(self.boxes, "detections.boxes")
        self.scores = as_array(self.scores, "detections.scores")
        self.labels = as_array(self.labels, "detections.labels")
        self.masks = as_array(self.masks, "detections.masks")
        self.boxes3d = as_array(self.boxes3d, "detections.boxes3d")
        _rows(self.boxes, "detections.boxes", None, 4)
        n = int(self.boxes.shape[0])
        _vector(self.scores, "detections.scores", n, "a real array in [0, 1]", "iuf")
        _vector(self.labels, "detections.labels", n, "integer class ids", "iu")
        _rows(self.boxes3d, "detections.boxes3d", n, 7)
        _check_masks(self.masks, n, size)

    def __len__(self) -> int:
        return int(self.boxes.shape[0])


@dataclass
class FrameInput:
    """One frame for :meth:`motslam.System.step`.

    Attributes:
        image: (H, W, 3) or (H, W) uint8.
        depth: (H, W) float32 metres; 0, NaN or inf mean no depth. None when absent.
        detections: the frame's detections (empty when the front-end gives none).
        timestamp: seconds.

    Made with an image size of its own (the image's); the engine checks it against the camera.
    """

    image: npt.NDArray[np.uint8]
    depth: npt.NDArray[np.float32] | None = None
    detections: Detections = field(default_factory=Detections)
    timestamp: float = 0.0

    def __post_init__(self) -> None:
        self.check()

    def check(self) -> None:
        """Checks the types and shapes of the fields (and converts array objects to numpy)."""
        image_form = "a uint8 array of shape (H, W) or (H, W, 3)"
        self.image = as_array(self.image, "image")
        image = self.image
        if image.dtype != np.uint8:
            raise ValueError(f"image: expected {image_form}, got dtype {image.dtype}")
        if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
            raise ValueError(f"image: expected {image_form}, got shape {_shape_text(image.shape)}")
        if image.shape[0] == 0 or image.shape[1] == 0:
            raise ValueError(f"image: expected {image_form} with H, W > 0, got shape {image.shape}")
        size = (int(image.shape[0]), int(image.shape[1]))
        if self.depth is not None:
            self.depth = as_array(self.depth, "depth")
            form = f"None or a float32/float64 array of shape {_shape_text(size)} (the image's)"
            if self.depth.dtype not in (np.float32, np.float64):
                raise ValueError(f"depth: expected {form}, got dtype {self.depth.dtype}")
            if self.depth.shape != size:
                raise ValueError(
                    f"depth: expected {form}, got shape {_shape_text(self.depth.shape)}"
                )
        seconds(self.timestamp)
        if not isinstance(self.detections, Detections):
            raise ValueError(
                f"detections: expected a motslam.Detections, got {type(self.detections).__name__}"
            )
        self.detections.check(size)

    def engine_arguments(self) -> dict[str, Any]:
        """The keyword arguments of the engine's ``step`` (and ``_core.check_frame``) for this
        frame: its arrays as they are, the timestamp as a float (a ``ValueError`` naming it if
        it is no longer a real number)."""
        d = self.detections
        if not isinstance(d, Detections):
            raise ValueError(f"detections: expected a motslam.Detections, got {type(d).__name__}")
        return {
            "image": self.image,
            "depth": self.depth,
            "timestamp": seconds(self.timestamp),
            "boxes": d.boxes,
            "scores": d.scores,
            "labels": d.labels,
            "masks": d.masks,
            "boxes3d": d.boxes3d,
        }
