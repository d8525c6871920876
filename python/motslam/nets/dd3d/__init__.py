"""DD3D (Park et al., ICCV 2021, "Is Pseudo-Lidar needed for Monocular 3D Object Detection?")
with the DLA-34 backbone, ported from TRI-ML/dd3d so that the official KITTI checkpoint loads
strictly. See :class:`DD3D` and :class:`Detections3D`; the decoding lives in
:mod:`motslam.nets.dd3d.decode`.
"""

from __future__ import annotations

from motslam.nets.dd3d.detections import Detections3D
from motslam.nets.dd3d.model import DD3D

__all__ = ["DD3D", "Detections3D"]
