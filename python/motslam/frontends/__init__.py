"""Front-ends: per-frame network-like inputs (depth, detections) for the SLAM system.

* :class:`OracleFrontend`: ground truth degraded to real networks' error levels
  (:class:`OracleNoise`, fitted by ``python -m motslam.frontends.fit_noise``).
* :class:`PrecomputedFrontend`: replays real detector outputs stored with a sequence.
* :class:`NeuralFrontend`: the paper's networks (Mask R-CNN, DD3D, BTS) in PyTorch on the CPU,
  their outputs merged by :func:`merge_detections` (torch is imported only when it runs).
"""

from __future__ import annotations

from motslam.frontends.base import Frontend
from motslam.frontends.images_only import ImagesOnlyFrontend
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

__all__ = [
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
    "ScoreNoise",
    "WEIGHT_FILES",
    "merge_detections",
]
