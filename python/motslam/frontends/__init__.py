"""Front-ends: per-frame network-like inputs (depth, detections) for the SLAM system.

* :class:`OracleFrontend`: ground truth degraded to real networks' error levels
  (:class:`OracleNoise`, fitted by ``python -m motslam.frontends.fit_noise``).
* :class:`PrecomputedFrontend`: detections computed beforehand (KITTI files, replay folders).
* :class:`NeuralFrontend`: the paper's networks (Mask R-CNN, DD3D, BTS) in PyTorch on the CPU,
  their outputs merged by :func:`merge_detections` (torch is imported only when it runs).
* :func:`make_frontend`: one of them by name over any loader (``motslam run --frontend``).

Every front-end runs over any :class:`~motslam.loaders.Loader`, and its frames pass the lenient
layer (:mod:`motslam.frontends.repair`): what a network would repair is repaired, what cannot
be is dropped and counted, so one bad detection never ends a run.
"""

from __future__ import annotations

from motslam.frontends.base import Frontend
from motslam.frontends.images_only import ImagesOnlyFrontend
from motslam.frontends.make import FRONTEND_NAMES, make_frontend
from motslam.frontends.merge import MergeConfig, merge_detections
from motslam.frontends.neural import WEIGHT_FILES, NeuralFrontend
from motslam.frontends.noise import (
    Box2DNoise,
    Box3DNoise,
    DepthNoise,
    FalsePositiveNoise,
    MaskNoise,
    MissNoise,
    OracleNoise,
    ScoreNoise,
)
from motslam.frontends.oracle import OracleFrontend
from motslam.frontends.precomputed import PrecomputedFrontend
from motslam.frontends.repair import RawDetections, RepairReport, repair_detections

__all__ = [
    "FRONTEND_NAMES",
    "Box2DNoise",
    "Box3DNoise",
    "DepthNoise",
    "FalsePositiveNoise",
    "Frontend",
    "ImagesOnlyFrontend",
    "MaskNoise",
    "MergeConfig",
    "MissNoise",
    "NeuralFrontend",
    "OracleFrontend",
    "OracleNoise",
    "PrecomputedFrontend",
    "RawDetections",
    "RepairReport",
    "ScoreNoise",
    "WEIGHT_FILES",
    "make_frontend",
    "merge_detections",
    "repair_detections",
]
