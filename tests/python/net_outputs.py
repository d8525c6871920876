"""Test helper: stand-ins for the networks' outputs (the fields the merge step reads), so the
front-end tests need no torch."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Inst:
    """Like :class:`motslam.nets.maskrcnn.InstanceDetections`."""

    boxes: np.ndarray
    scores: np.ndarray
    labels: np.ndarray
    masks: np.ndarray


@dataclass
class Det3:
    """Like :class:`motslam.nets.dd3d.Detections3D` (without its 2D boxes)."""

    boxes3d: np.ndarray
    scores: np.ndarray
    labels: np.ndarray
