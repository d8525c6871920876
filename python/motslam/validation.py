"""Checks of the SLAM system's inputs: every field of a frame and every setting.

Each check raises ``ValueError("<field>: expected <form>, got <what>")`` for a bad value and
returns nothing otherwise; no check modifies or copies its input. The rules (issue 8):

Frame (:func:`validate_frame`, also run when a :class:`~motslam.frame.FrameInput` is made):

* ``image``: uint8, shape (H, W) or (H, W, 3), H, W > 0, equal to the camera's size. Arrays
  that are not C-contiguous (slices, negative strides, transposes) are **accepted**: the
  engine's binding then makes one contiguous copy; contiguous arrays are viewed in place.
* ``depth``: None, or float32 / float64 of shape (H, W) (the image's). Any value is
  accepted: the engine treats a depth that is not finite or outside
  ``(Config.min_depth, Config.max_depth]`` (so 0, negative, NaN, inf) as no depth.
* ``timestamp``: a finite real number (seconds); not a bool, string or array.
* ``detections``: a :class:`~motslam.frame.Detections` (see :func:`validate_detections`).

Detections (:func:`validate_detections`, also run when a ``Detections`` is made): N is the
number of rows of ``boxes``; every other field must have N rows.

* ``boxes``: real (N, 4), finite, ``x1 < x2`` and ``y1 < y2``; with an image size, every box
  meets the closed image rectangle ``[0, W] x [0, H]`` (boxes may extend past the border,
  as truncated objects do, but one wholly outside the image is an error).
* ``scores``: real (N,) in [0, 1] (NaN is outside).
* ``labels``: integer (N,) class ids of :data:`motslam.labels.CLASS_NAMES` (0 = background
  is not a detection).
* ``masks``: empty (size 0: no masks), or bool (N, H, W), or an integer (H, W) instance map
  with values in 0..N (``k + 1`` marks detection k). Masks must agree with their boxes: a
  mask with pixels but none inside its box grown by :data:`MASK_BOX_MARGIN` is an **error**
  (masks and boxes out of order, or of another frame); most of a mask outside that grown
  box is an error too (more than :data:`MASK_MAX_OUTSIDE` of its pixels). A few stray
  pixels (dilated masks, noisy boxes) are fine. Empty masks are valid (no mask).
* ``boxes3d``: real (N, 7) ``[x, y, z, h, w, l, ry]``; each row all finite with
  ``h, w, l > 0``, or all NaN (no 3D box).

Empty detections (N = 0) are valid.

Settings: :func:`validate_config` checks a :class:`motslam._core.Config` with the engine's own
rules (``Config.check``).
"""

from __future__ import annotations

import math
import numbers
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from motslam.labels import CLASS_NAMES

if TYPE_CHECKING:
    from motslam import _core
    from motslam.frame import Detections, FrameInput

__all__ = [
    "MASK_BOX_MARGIN",
    "MASK_MAX_OUTSIDE",
    "as_array",
    "validate_config",
    "validate_depth",
    "validate_detections",
    "validate_frame",
    "validate_image",
    "validate_timestamp",
]

#: A box is grown by this fraction of its size (and at least :data:`MASK_BOX_MIN_MARGIN_PX`)
#: on each side before its mask's pixels are tested against it.
MASK_BOX_MARGIN = 0.25
#: Least margin in pixels of the mask-box test.
MASK_BOX_MIN_MARGIN_PX = 4.0
#: Largest fraction of a mask's pixels allowed outside its grown box.
MASK_MAX_OUTSIDE = 0.5

_VALID_LABELS = np.array(sorted(CLASS_NAMES), dtype=np.int64)
_LABEL_TEXT = ", ".join(f"{k} {v}" for k, v in sorted(CLASS_NAMES.items()))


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


def _real(array: npt.NDArray[Any], field: str, form: str) -> None:
    """Integer or float (not bool, not complex)."""
    if array.dtype.kind not in "iuf":
        raise ValueError(f"{field}: expected {form}, got dtype {array.dtype}")


def validate_image(image: object, camera: _core.PinholeCamera | None = None) -> tuple[int, int]:
    """Checks ``image`` (module docstring); returns its ``(H, W)``."""
    if camera is not None:
        h, w = camera.height, camera.width
        form = f"a uint8 array of shape ({h}, {w}) or ({h}, {w}, 3) (the camera's size)"
    else:
        form = "a uint8 array of shape (H, W) or (H, W, 3)"
    array = as_array(image, "image")
    if array.dtype != np.uint8:
        raise ValueError(f"image: expected {form}, got dtype {array.dtype}")
    if not (array.ndim == 2 or (array.ndim == 3 and array.shape[2] == 3)):
        raise ValueError(f"image: expected {form}, got shape {_shape_text(array.shape)}")
    if array.shape[0] == 0 or array.shape[1] == 0:
        raise ValueError(f"image: expected {form} with H, W > 0, got shape {array.shape}")
    if camera is not None and (array.shape[0], array.shape[1]) != (camera.height, camera.width):
        raise ValueError(f"image: expected {form}, got shape {_shape_text(array.shape)}")
    return int(array.shape[0]), int(array.shape[1])


def validate_depth(depth: object, size: tuple[int, int]) -> None:
    """Checks ``depth`` (None or float32/float64 of ``size`` = (H, W)); any value is allowed."""
    if depth is None:
        return
    form = f"None or a float32/float64 array of shape {_shape_text(size)} (the image's)"
    array = as_array(depth, "depth")
    if array.dtype not in (np.float32, np.float64):
        raise ValueError(f"depth: expected {form}, got dtype {array.dtype}")
    if array.shape != size:
        raise ValueError(f"depth: expected {form}, got shape {_shape_text(array.shape)}")


def validate_timestamp(timestamp: object) -> None:
    """Checks ``timestamp``: a finite real number of seconds."""
    form = "a finite number of seconds"
    if isinstance(timestamp, (bool, np.bool_, str, bytes)) or np.ndim(timestamp) != 0:  # type: ignore[arg-type]
        raise ValueError(f"timestamp: expected {form}, got {timestamp!r}")
    if not isinstance(timestamp, (numbers.Real, np.number)):
        try:  # 0-d arrays and tensors
            timestamp = float(timestamp)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise ValueError(f"timestamp: expected {form}, got {timestamp!r}") from None
    if isinstance(timestamp, np.complexfloating) or not math.isfinite(float(timestamp)):  # type: ignore[arg-type]
        raise ValueError(f"timestamp: expected {form}, got {timestamp!r}")


def _rows(value: object, field: str, n: int | None, cols: int) -> npt.NDArray[Any]:
    shape = "(N, " + str(cols) + ")" if n is None else _shape_text((n, cols))
    form = f"a real array of shape {shape}" + ("" if n is None else " (one row per box)")
    array = as_array(value, field)
    _real(array, field, form)
    if array.ndim != 2 or array.shape[1] != cols or (n is not None and array.shape[0] != n):
        raise ValueError(f"{field}: expected {form}, got shape {_shape_text(array.shape)}")
    return array


def _vector(value: object, field: str, n: int, form: str) -> npt.NDArray[Any]:
    array = as_array(value, field)
    if array.shape != (n,):
        raise ValueError(
            f"{field}: expected {form} of shape ({n},) (one per box), "
            f"got shape {_shape_text(array.shape)}"
        )
    return array


def _first(bad: npt.ArrayLike) -> int:
    """Index of the first true entry."""
    return int(np.flatnonzero(bad)[0])


def _check_boxes(boxes: npt.NDArray[Any], size: tuple[int, int] | None) -> None:
    field = "detections.boxes"
    if boxes.shape[0] == 0:
        return
    b = boxes.astype(np.float64, copy=False)
    finite = np.isfinite(b).all(axis=1)
    if not finite.all():
        k = _first(~finite)
        raise ValueError(f"{field}: expected finite x1 y1 x2 y2, got row {k} = {b[k].tolist()}")
    ordered = (b[:, 0] < b[:, 2]) & (b[:, 1] < b[:, 3])
    if not ordered.all():
        k = _first(~ordered)
        raise ValueError(
            f"{field}: expected x1 < x2 and y1 < y2 (x1 y1 x2 y2 pixels), "
            f"got row {k} = {b[k].tolist()}"
        )
    if size is not None:
        h, w = size
        meets = (b[:, 2] >= 0) & (b[:, 0] <= w) & (b[:, 3] >= 0) & (b[:, 1] <= h)
        if not meets.all():
            k = _first(~meets)
            raise ValueError(
                f"{field}: expected boxes that meet the image [0, {w}] x [0, {h}], "
                f"got row {k} = {b[k].tolist()}"
            )


def _check_scores(scores: npt.NDArray[Any]) -> None:
    field = "detections.scores"
    form = "a real array in [0, 1]"
    _real(scores, field, form)
    s = scores.astype(np.float64, copy=False)
    ok = (s >= 0.0) & (s <= 1.0)  # False for NaN
    if not ok.all():
        k = _first(~ok)
        raise ValueError(f"{field}: expected {form}, got {float(s[k])!r} at index {k}")


def _check_labels(labels: npt.NDArray[Any]) -> None:
    field = "detections.labels"
    form = f"integer class ids ({_LABEL_TEXT})"
    if labels.dtype.kind not in "iu":
        raise ValueError(f"{field}: expected {form}, got dtype {labels.dtype}")
    ok = np.isin(labels, _VALID_LABELS)
    if not ok.all():
        k = _first(~ok)
        raise ValueError(f"{field}: expected {form}, got {int(labels[k])} at index {k}")


def _check_boxes3d(boxes3d: npt.NDArray[Any]) -> None:
    field = "detections.boxes3d"
    if boxes3d.shape[0] == 0:
        return
    b = boxes3d.astype(np.float64, copy=False)
    finite = np.isfinite(b).all(axis=1)
    none = np.isnan(b).all(axis=1)
    if not (finite | none).all():
        k = _first(~(finite | none))
        raise ValueError(
            f"{field}: expected each row [x, y, z, h, w, l, ry] all finite or all NaN "
            f"(no 3D box), got row {k} = {b[k].tolist()}"
        )
    positive = none | (b[:, 3:6] > 0).all(axis=1)
    if not positive.all():
        k = _first(~positive)
        raise ValueError(
            f"{field}: expected positive dimensions h, w, l (columns 3..5), "
            f"got row {k} = {b[k].tolist()}"
        )


def _grown_box(box: npt.NDArray[np.float64], h: int, w: int) -> tuple[int, int, int, int]:
    """Pixel index ranges ``(u0, u1, v0, v1)`` of a box grown by the mask margin."""
    bw, bh = box[2] - box[0], box[3] - box[1]
    mx = max(MASK_BOX_MARGIN * bw, MASK_BOX_MIN_MARGIN_PX)
    my = max(MASK_BOX_MARGIN * bh, MASK_BOX_MIN_MARGIN_PX)

    def clip(x: float, hi: int) -> int:
        return int(min(max(x, 0.0), float(hi)))

    return (
        clip(math.floor(box[0] - mx), w),
        clip(math.ceil(box[2] + mx) + 1, w),
        clip(math.floor(box[1] - my), h),
        clip(math.ceil(box[3] + my) + 1, h),
    )


def _check_mask_box(k: int, total: int, inside: int) -> None:
    if total == 0:
        return
    outside = total - inside
    if inside == 0 or outside > MASK_MAX_OUTSIDE * total:
        raise ValueError(
            f"detections.masks: expected mask {k} to lie in its box detections.boxes[{k}] "
            f"(grown by {MASK_BOX_MARGIN:.0%}, at least {MASK_BOX_MIN_MARGIN_PX:g} px), "
            f"got {outside} of its {total} pixels outside"
        )


def _check_masks(
    masks: npt.NDArray[Any], boxes: npt.NDArray[Any], size: tuple[int, int] | None
) -> None:
    field = "detections.masks"
    n = boxes.shape[0]
    hw = "H, W" if size is None else f"{size[0]}, {size[1]}"
    form = (
        f"an empty array (no masks), a bool array ({n}, {hw}) or an integer instance map "
        f"({hw}) with values 0..{n} (k + 1 = detection k)"
    )
    if masks.size == 0:
        return
    b = boxes.astype(np.float64, copy=False)
    if masks.ndim == 3:
        if masks.dtype != np.bool_:
            raise ValueError(
                f"{field}: expected {form}, got dtype {masks.dtype} of shape (N, H, W)"
            )
        if masks.shape[0] != n or (size is not None and masks.shape[1:] != size):
            raise ValueError(f"{field}: expected {form}, got shape {_shape_text(masks.shape)}")
        h, w = masks.shape[1:]
        for k in range(n):
            u0, u1, v0, v1 = _grown_box(b[k], h, w)
            total = int(np.count_nonzero(masks[k]))
            if total:
                _check_mask_box(k, total, int(np.count_nonzero(masks[k, v0:v1, u0:u1])))
        return
    if masks.ndim == 2:
        if masks.dtype.kind not in "iu":
            raise ValueError(f"{field}: expected {form}, got dtype {masks.dtype} of shape (H, W)")
        if size is not None and masks.shape != size:
            raise ValueError(f"{field}: expected {form}, got shape {_shape_text(masks.shape)}")
        lo, hi = int(masks.min()), int(masks.max())
        if lo < 0 or hi > n:
            raise ValueError(f"{field}: expected {form}, got values {lo}..{hi}")
        h, w = masks.shape
        labelled = masks[masks != 0]  # few pixels: bincount of those only
        totals = np.bincount(labelled.astype(np.intp, copy=False), minlength=n + 1)
        for k in range(n):
            total = int(totals[k + 1])
            if total:
                u0, u1, v0, v1 = _grown_box(b[k], h, w)
                inside = int(np.count_nonzero(masks[v0:v1, u0:u1] == k + 1))
                _check_mask_box(k, total, inside)
        return
    raise ValueError(f"{field}: expected {form}, got shape {_shape_text(masks.shape)}")


def validate_detections(detections: Detections, size: tuple[int, int] | None = None) -> None:
    """Checks every field of ``detections`` (module docstring).

    Args:
        detections: the detections of one frame.
        size: ``(H, W)`` of the image; None checks what does not depend on it (boxes meeting
            the image and the masks' size are then not checked).
    """
    from motslam.frame import Detections

    if not isinstance(detections, Detections):
        raise ValueError(
            f"detections: expected a motslam.Detections, got {type(detections).__name__}"
        )
    boxes = _rows(detections.boxes, "detections.boxes", None, 4)
    n = int(boxes.shape[0])
    scores = _vector(detections.scores, "detections.scores", n, "a real array in [0, 1]")
    labels = _vector(detections.labels, "detections.labels", n, "integer class ids")
    boxes3d = _rows(detections.boxes3d, "detections.boxes3d", n, 7)
    masks = as_array(detections.masks, "detections.masks")
    _check_boxes(boxes, size)
    _check_scores(scores)
    _check_labels(labels)
    _check_boxes3d(boxes3d)
    _check_masks(masks, boxes, size)


def validate_frame(frame: FrameInput, camera: _core.PinholeCamera | None = None) -> None:
    """Checks every field of ``frame`` (module docstring) against ``camera``'s image size.

    Without a camera the image's own size is the reference. Raises ``ValueError`` naming the
    first bad field and the expected form.
    """
    from motslam.frame import FrameInput

    if not isinstance(frame, FrameInput):
        raise ValueError(f"frame: expected a motslam.FrameInput, got {type(frame).__name__}")
    size = validate_image(frame.image, camera)
    validate_depth(frame.depth, size)
    validate_timestamp(frame.timestamp)
    validate_detections(frame.detections, size)


# --- settings ---------------------------------------------------------------------------------


def validate_config(config: _core.Config) -> None:
    """Checks the settings of ``config``; raises ``ValueError`` naming the first bad one.

    The rules are the engine's own (``Config.check``, from the field table in ``config.h``;
    :func:`motslam._core.config_fields` lists every setting with its range): each number
    finite and in its range, ``min_fast <= ini_fast``, ``min_depth < max_depth`` and
    ``max_keyframes`` 0 or at least ``max_local_keyframes_ba``. ``motslam.System`` applies the
    same check when it is made.
    """
    from motslam import _core

    if not isinstance(config, _core.Config):
        raise ValueError(f"config: expected a motslam.Config, got {type(config).__name__}")
    config.check()
