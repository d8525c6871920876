"""Our sequence folder (docs/design.md section 4) as a :class:`~motslam.loaders.base.Loader`."""

from __future__ import annotations

import os

import numpy as np
import numpy.typing as npt

from motslam._core import PinholeCamera
from motslam.data import Sequence, TrackingLabels
from motslam.frame import FrameInput
from motslam.frontends import Frontend, ImagesOnlyFrontend, OracleFrontend, PrecomputedFrontend
from motslam.loaders.base import Loader

#: Front-ends a sequence folder can feed.
SEQUENCE_FRONTENDS = ("oracle", "precomputed", "none")


class SequenceLoader(Loader):
    """A motslam sequence folder, its frames given by one of the front-ends.

    Args:
        root: the sequence folder (``image_02/`` and ``calib.txt`` at least).
        frontend: ``oracle`` (ground truth degraded to the networks' error levels: needs
            ``label_02.txt``, ``depth/``, ``instances/``), ``precomputed`` (the real
            detections of a replay sequence), ``none`` (images only), or a
            :class:`~motslam.frontends.Frontend` made over the same folder (e.g. the neural
            one); its ``frontend_name`` is then the class name.
        seed: seed of the oracle's noise.
    """

    def __init__(
        self, root: str | os.PathLike[str], frontend: str | Frontend = "none", seed: int = 0
    ) -> None:
        self.sequence = Sequence(root)
        self.name = self.sequence.root.name
        self.frontend: Frontend
        if isinstance(frontend, Frontend):
            if len(frontend) != len(self.sequence):
                raise ValueError(
                    f"frontend: expected {len(self.sequence)} frames (the sequence's), "
                    f"got {len(frontend)}"
                )
            self.frontend, self.frontend_name = frontend, type(frontend).__name__
            return
        if frontend not in SEQUENCE_FRONTENDS:
            raise ValueError(f"frontend: expected one of {SEQUENCE_FRONTENDS}, got {frontend!r}")
        self.frontend_name = frontend
        if frontend == "oracle":
            self.frontend = OracleFrontend(self.sequence, seed=seed)
        elif frontend == "precomputed":
            self.frontend = PrecomputedFrontend(self.sequence, seed=seed)
        else:
            self.frontend = ImagesOnlyFrontend(self.sequence)

    def __len__(self) -> int:
        return len(self.sequence)

    def image(self, i: int) -> npt.NDArray[np.uint8]:
        return self.sequence.image(self._index(i))

    def depth(self, i: int) -> npt.NDArray[np.float32] | None:
        return self.sequence.depth(self._index(i))

    @property
    def camera(self) -> PinholeCamera:
        return self.sequence.camera

    @property
    def times(self) -> npt.NDArray[np.float64]:
        return self.sequence.times

    @property
    def gt_poses(self) -> npt.NDArray[np.float64] | None:
        return self.sequence.poses

    @property
    def gt_labels(self) -> TrackingLabels | None:
        return self.sequence.labels

    def __getitem__(self, i: int) -> FrameInput:
        return self.frontend[self._index(i)]
