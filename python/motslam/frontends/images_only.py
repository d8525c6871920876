"""The front-end of plain monocular video: images and timestamps, nothing else."""

from __future__ import annotations

import numpy as np

from motslam.frontends.base import Frontend
from motslam.frontends.repair import RawDetections


class ImagesOnlyFrontend(Frontend):
    """Images and timestamps only: no depth, no detections (``motslam run --frontend none``)."""

    def depth(self, i: int) -> None:
        return None

    def raw_detections(self, i: int) -> RawDetections:
        return RawDetections(np.zeros((0, 4)), np.zeros(0), np.zeros(0, np.int32))
