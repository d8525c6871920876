"""The checks of the SLAM system's inputs, without a system: a frame and the settings.

The rules are the engine's own, written once in C++ (``check_frame_input`` in ``system.h``
and ``Config::check`` from the field table in ``config.h``); ``System.step`` and
``motslam.System(config)`` apply exactly these. Each raises
``ValueError("<field>: expected <form>, got <what>")`` for the first bad field and returns
nothing otherwise; no check modifies or copies its input.

Frame (:func:`validate_frame`):

* ``image``: uint8, shape (H, W) or (H, W, 3), equal to the camera's size. Arrays that are not
  C-contiguous (slices, negative strides, transposes) are accepted: the engine's binding then
  makes one contiguous copy; contiguous arrays are viewed in place.
* ``depth``: None, or float32 / float64 of the image's shape. Any value is accepted: the
  engine treats a depth that is not finite or outside ``(Config.min_depth, Config.max_depth]``
  (so 0, negative, NaN, inf) as no depth.
* ``timestamp``: a finite real number (seconds); ``System.step`` also needs it greater than
  the previous accepted frame's.
* ``detections``: N rows in every field. ``boxes`` finite, ``x1 < x2`` and ``y1 < y2``, each
  meeting the closed image rectangle ``[0, W] x [0, H]`` (boxes may extend past the border, as
  truncated objects do); ``scores`` in [0, 1]; ``labels`` class ids of
  :data:`motslam.labels.CLASS_NAMES`; ``boxes3d`` rows ``[x, y, z, h, w, l, ry]`` all finite
  with ``h, w, l > 0``, or all NaN (no 3D box); ``masks`` empty, (N, H, W) bool or an (H, W)
  integer instance map with values 0..N, each mask lying in its box: a mask with pixels but
  none inside its box grown by 25 % (at least 4 px), or with more than half of its pixels
  outside that grown box, is an error (masks and boxes out of order, or of another frame). A
  few stray pixels (dilated masks, noisy boxes) are fine; empty masks are valid (no mask).

Settings (:func:`validate_config`): every number finite and in its range
(:func:`motslam._core.config_fields` lists them), ``min_fast <= ini_fast``, ``min_depth <
max_depth``, ``max_keyframes`` 0 or at least ``max_local_keyframes_ba``.
"""

from __future__ import annotations

from motslam import _core
from motslam.frame import FrameInput

__all__ = ["validate_config", "validate_frame"]


def validate_frame(frame: FrameInput, camera: _core.PinholeCamera | None = None) -> None:
    """Checks every field of ``frame`` (module docstring) against ``camera``'s image size.

    Without a camera the image's own size is the reference. The types and shapes are checked
    again first (fields may have changed since the frame was made).
    """
    if not isinstance(frame, FrameInput):
        raise ValueError(f"frame: expected a motslam.FrameInput, got {type(frame).__name__}")
    frame.check()
    if camera is None:
        h, w = frame.image.shape[:2]
        camera = _core.PinholeCamera(1.0, 1.0, 0.0, 0.0, int(w), int(h))
    _core.check_frame(camera, **frame.engine_arguments())


def validate_config(config: _core.Config) -> None:
    """Checks the settings of ``config``; raises ``ValueError`` naming the first bad one.

    The rules are the engine's own (``Config.check``); ``motslam.System`` applies the same
    check when it is made.
    """
    if not isinstance(config, _core.Config):
        raise ValueError(f"config: expected a motslam.Config, got {type(config).__name__}")
    config.check()
