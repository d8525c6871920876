"""Logging a run to a rerun recording (``motslam run --rerun out.rrd``): the image, the
detections (2D and 3D boxes), the camera pose and path, and the map points over time.

Needs the ``rerun-sdk`` package; without it :class:`RerunLogger` raises ``ImportError``
naming it. Open the file with ``rerun out.rrd``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from motslam._core import PinholeCamera
from motslam.frame import FrameInput
from motslam.labels import CLASS_NAMES
from motslam.system import StepResult, System


def _import_rerun() -> Any:
    try:
        import rerun
    except ImportError:
        raise ImportError(
            "--rerun needs the rerun-sdk package, which is not installed: pip install rerun-sdk"
        ) from None
    return rerun


def box_quaternions(ry: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """(N, 4) ``x y z w`` quaternions of rotations by ``ry`` about the camera's y axis."""
    a = np.asarray(ry, dtype=np.float64).reshape(-1) / 2.0
    q = np.zeros((a.size, 4))
    q[:, 1], q[:, 3] = np.sin(a), np.cos(a)
    return q


class RerunLogger:
    """Writes one frame per :meth:`on_step` call to ``path`` (a ``.rrd`` file).

    Entities: ``world/camera`` (pose ``T_wc`` and pinhole), ``world/camera/image`` (the image
    with ``detections`` 2D boxes), ``world/camera/boxes3d`` (3D detections in the camera
    frame), ``world/path`` (the camera positions so far), ``world/points`` (the map, refreshed
    at keyframes). Timelines: ``frame`` and ``time`` (seconds).
    """

    def __init__(
        self, path: str | os.PathLike[str], camera: PinholeCamera, name: str = "motslam"
    ) -> None:
        rr = _import_rerun()
        self._rr = rr
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.camera = camera
        app = "motslam_" + "".join(c if c.isalnum() else "_" for c in name) if name else "motslam"
        self._rec = rr.RecordingStream(app)
        self._rec.save(os.fspath(self.path))
        self._rec.log("world", rr.ViewCoordinates.RDF, static=True)
        self._path: list[npt.NDArray[np.float64]] = []
        self.frames_logged = 0

    def on_step(self, i: int, frame: FrameInput, result: StepResult, system: System) -> None:
        """Log frame ``i``: its input, the pose the step returned, the map at keyframes."""
        rr, rec = self._rr, self._rec
        rec.set_time("frame", sequence=int(i))
        rec.set_time("time", duration=float(frame.timestamp))
        T = np.asarray(result.T_wc, dtype=np.float64)
        rec.log("world/camera", rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
        cam = self.camera
        rec.log(
            "world/camera/image",
            rr.Pinhole(image_from_camera=cam.K(), width=cam.width, height=cam.height),
        )
        rec.log("world/camera/image", rr.Image(frame.image))
        det = frame.detections
        if len(det):
            names = [
                f"{CLASS_NAMES.get(int(c), str(int(c)))} {float(s):.2f}"
                for c, s in zip(det.labels, det.scores, strict=True)
            ]
            rec.log(
                "world/camera/image/detections",
                rr.Boxes2D(array=det.boxes, array_format=rr.Box2DFormat.XYXY, labels=names),
            )
            b = np.asarray(det.boxes3d, dtype=np.float64).reshape(-1, 7)
            ok = np.all(np.isfinite(b), axis=1)
            if ok.any():
                b = b[ok]
                centres = b[:, :3] - np.c_[np.zeros(len(b)), b[:, 3] / 2.0, np.zeros(len(b))]
                half = np.c_[b[:, 5], b[:, 3], b[:, 4]] / 2.0  # l, h, w along box x, y, z
                rec.log(
                    "world/camera/boxes3d",
                    rr.Boxes3D(
                        centers=centres, half_sizes=half, quaternions=box_quaternions(b[:, 6])
                    ),
                )
        else:
            rec.log("world/camera/image/detections", rr.Clear(recursive=False))
        if result.tracking_state == "ok":
            self._path.append(T[:3, 3].copy())
            if len(self._path) > 1:
                rec.log("world/path", rr.LineStrips3D([np.array(self._path)]))
        if result.is_keyframe or self.frames_logged == 0:
            pts = system.map_points()
            if len(pts):
                rec.log("world/points", rr.Points3D(pts, radii=0.05))
        rec.log("state", rr.TextLog(f"frame {i}: {result.tracking_state}"))
        self.frames_logged += 1

    def close(self) -> None:
        """Flush and close the recording."""
        self._rec.flush()
        self._rec.disconnect()
