"""Our sequence folder (docs/design.md section 4) as a :class:`~motslam.loaders.base.Loader`."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from motslam._core import PinholeCamera
from motslam.data import Calib, Sequence, TrackingLabels
from motslam.frame import FrameInput
from motslam.loaders.base import Loader

if TYPE_CHECKING:
    from motslam.frontends import Frontend

#: Front-ends a sequence folder can feed by name (``neural`` needs weights: see
#: :func:`motslam.frontends.make_frontend`).
SEQUENCE_FRONTENDS = ("oracle", "precomputed", "none")


class SequenceLoader(Loader):
    """A motslam sequence folder: images, timestamps, ground truth (poses, labels, depth and
    instance masks where the folder has them).

    Args:
        root: the sequence folder (``image_02/`` and ``calib.txt`` at least).
        frontend: ``none`` (``loader[i]`` is images only, the default), ``oracle`` or
            ``precomputed`` (``loader[i]`` is that front-end's frame, as
            ``make_frontend(name, loader)[i]``), or a
            :class:`~motslam.frontends.Frontend` over the same folder.
        seed: seed of the oracle's noise.
        sequence: an already opened :class:`Sequence` of ``root`` (its caches are shared).
    """

    def __init__(
        self,
        root: str | os.PathLike[str],
        frontend: str | Frontend = "none",
        seed: int = 0,
        sequence: Sequence | None = None,
    ) -> None:
        self.sequence = sequence if sequence is not None else Sequence(root)
        self.name = self.sequence.root.name
        self.frontend: Frontend | None = None
        self.frontend_name = "none"
        if isinstance(frontend, str):
            if frontend not in SEQUENCE_FRONTENDS:
                raise ValueError(
                    f"frontend: expected one of {SEQUENCE_FRONTENDS}, got {frontend!r}"
                )
            if frontend != "none":
                from motslam.frontends import make_frontend

                plain = SequenceLoader(self.sequence.root, sequence=self.sequence)
                self.frontend = make_frontend(frontend, plain, seed=seed)
                self.frontend_name = frontend
            return
        if len(frontend) != len(self.sequence):
            raise ValueError(
                f"frontend: expected {len(self.sequence)} frames (the sequence's), "
                f"got {len(frontend)}"
            )
        self.frontend, self.frontend_name = frontend, type(frontend).__name__

    def __len__(self) -> int:
        return len(self.sequence)

    def image(self, i: int) -> npt.NDArray[np.uint8]:
        return self.sequence.image(self._index(i))

    def frame_file(self, i: int) -> str | None:
        j = self._index(i)
        return os.fspath(self.sequence.root / "image_02" / self.sequence.frame_name(j))

    def depth(self, i: int) -> npt.NDArray[np.float32] | None:
        return self.sequence.depth(self._index(i))

    def instances(self, i: int) -> npt.NDArray[np.uint16] | None:
        return self.sequence.instances(self._index(i))

    @property
    def calib(self) -> Calib | None:
        return self.sequence.calib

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
        if self.frontend is None:
            return super().__getitem__(i)
        return self.frontend[self._index(i)]
