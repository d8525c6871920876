"""motslam: monocular dynamic visual SLAM with multi-object tracking (MOTSLAM, IROS 2022).

The public API::

    import motslam
    system = motslam.System(motslam.Config(camera=motslam.PinholeCamera(fx, fy, cx, cy, w, h)))
    out = system.step(motslam.FrameInput(image=rgb, depth=depth, detections=dets, timestamp=t))
    out.T_wc, out.tracking_state

Sub-packages: :mod:`motslam.data` (file formats), :mod:`motslam.sim` (synthetic world),
:mod:`motslam.frontends` (per-frame inputs), :mod:`motslam.eval` (metrics),
:mod:`motslam.run` (a whole sequence, as ``motslam run`` does), :mod:`motslam.loaders` (KITTI raw,
KITTI tracking, sequence folders, folders of images), :mod:`motslam.viz` (plots, overlays,
rerun), :mod:`motslam.config_file` (settings as YAML/JSON), :mod:`motslam.nets` (the networks,
PyTorch), :mod:`motslam.validation` (the checks ``System.step`` runs on each frame).
"""

from motslam._core import SE3, SO3, PinholeCamera, Sim3, __version__
from motslam.frame import Detections, FrameInput
from motslam.system import Config, StepResult, System

__all__ = [
    "SE3",
    "SO3",
    "Config",
    "Detections",
    "FrameInput",
    "PinholeCamera",
    "Sim3",
    "StepResult",
    "System",
    "__version__",
]
