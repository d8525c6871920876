"""The neural front-end: the paper's networks run on each frame (docs/design.md sections 1 and 6).

Per frame: Mask R-CNN gives 2D boxes and instance masks, DD3D gives 3D boxes, BTS gives the
depth map; :func:`motslam.frontends.merge.merge_detections` drops low scores and attaches the
3D boxes to the 2D detections. Each network is optional: without Mask R-CNN there are no masks
(the detections are DD3D's, with their projected boxes), without DD3D no 3D boxes (NaN rows),
without BTS no depth.

:meth:`NeuralFrontend.from_weights` builds the networks from a folder of checkpoints with the
names of :data:`WEIGHT_FILES` (none are shipped; see each network's module for the expected
checkpoint and how to convert the official one).

With ``prefetch=N > 0`` the networks run on worker threads, up to ``N`` frames ahead of the
frame last handed out (:mod:`motslam.frontends.neural_pipeline`), so that the next frames'
networks run while the engine steps this one; the frames are the same as without prefetch.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt

from motslam.data import Sequence
from motslam.frame import FrameInput
from motslam.frontends.base import Frontend
from motslam.frontends.merge import (
    Detections3DLike,
    InstanceDetections2D,
    MergeConfig,
    merge_raw_detections,
)
from motslam.frontends.neural_pipeline import FramePipeline, lower_priorities, split_threads
from motslam.frontends.repair import RawDetections

if TYPE_CHECKING:
    from motslam.loaders.base import Loader

#: Checkpoint file name of each network in a weights folder.
WEIGHT_FILES: dict[str, str] = {
    "maskrcnn": "maskrcnn_r50_fpn.pth",
    "dd3d": "dd3d_dla34_kitti.pth",
    "bts": "bts_densenet161_kitti.pth",
}
NETWORKS = tuple(WEIGHT_FILES)


class InstanceDetector(Protocol):
    """A 2D instance detector (:class:`motslam.nets.maskrcnn.MaskRCNN`)."""

    def detect(self, image: npt.NDArray[np.uint8]) -> InstanceDetections2D: ...


class BoxDetector3D(Protocol):
    """A monocular 3D box detector (:class:`motslam.nets.dd3d.DD3D`)."""

    def detect(
        self, image: npt.NDArray[np.uint8], K: npt.NDArray[np.float64]
    ) -> Detections3DLike: ...


class DepthPredictor(Protocol):
    """A monocular depth network (:class:`motslam.nets.bts.BTS`)."""

    def predict(self, image: npt.NDArray[np.uint8], focal: float) -> npt.NDArray[np.float32]: ...


def _rgb(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    if image.ndim == 2:
        return np.repeat(image[:, :, None], 3, axis=2)
    return image


class NeuralFrontend(Frontend):
    """Per-frame :class:`~motslam.frame.FrameInput` from the networks' outputs.

    Args:
        sequence: the frames: any :class:`~motslam.loaders.Loader` (sequence folder, KITTI
            raw or tracking, image folder, video), a :class:`~motslam.data.Sequence` or the
            path of a sequence folder (only images, camera and times are used).
        maskrcnn: 2D instance detector with ``.detect(image)``, or None.
        dd3d: 3D detector with ``.detect(image, K)``, or None.
        bts: depth network with ``.predict(image, focal)``, or None.
        device: networks that are torch modules are moved to this device (inputs follow
            the network's device, outputs come back on the CPU).
        merge: score thresholds and 2D/3D matching (:class:`MergeConfig`).
        prefetch: frames the networks may run ahead of the frame last handed out, each
            network on its own thread (0: one after another in the calling thread).
        threads: torch threads of each network's worker with ``prefetch > 0``: a dict by
            network name, or a total split by cost
            (:func:`~motslam.frontends.neural_pipeline.split_threads`); default: the total is
            the CPU count. Where the workers' threads outnumber the cores, the networks but
            the costliest run at a lower priority
            (:func:`~motslam.frontends.neural_pipeline.lower_priorities`).

    The networks run once per frame (the last frame's outputs are kept, so ``front[i]`` runs
    them once); ``timings_ms`` collects each network's milliseconds per call. With prefetch,
    frames asked for in order come from the pipeline, and a jump to another frame restarts
    it there; :meth:`close` (or leaving a ``with`` block, or an iteration ending early) stops
    and joins the workers, and the next frame asked for starts them again.
    """

    def __init__(
        self,
        sequence: Loader | Sequence | str | os.PathLike[str],
        maskrcnn: InstanceDetector | None = None,
        dd3d: BoxDetector3D | None = None,
        bts: DepthPredictor | None = None,
        device: str = "cpu",
        merge: MergeConfig | None = None,
        prefetch: int = 0,
        threads: int | dict[str, int] | None = None,
    ) -> None:
        super().__init__(sequence)
        if isinstance(prefetch, bool) or not isinstance(prefetch, (int, np.integer)):
            raise ValueError(f"prefetch: expected an integer >= 0, got {prefetch!r}")
        if prefetch < 0:
            raise ValueError(f"prefetch: expected an integer >= 0, got {prefetch}")
        for name, net, method in (
            ("maskrcnn", maskrcnn, "detect"),
            ("dd3d", dd3d, "detect"),
            ("bts", bts, "predict"),
        ):
            if net is not None and not callable(getattr(net, method, None)):
                raise ValueError(f"{name}: expected an object with a .{method}() method")
            to = getattr(net, "to", None)
            if net is not None and callable(to) and hasattr(net, "parameters"):
                to(device)
        self.maskrcnn = maskrcnn
        self.dd3d = dd3d
        self.bts = bts
        self.device = device
        self.merge = merge if merge is not None else MergeConfig()
        self.K = np.asarray(self.camera.K(), dtype=np.float64)
        self.timings_ms: dict[str, list[float]] = {name: [] for name in NETWORKS}
        self._cached: tuple[int, npt.NDArray[np.float32] | None, RawDetections] | None = None
        self.prefetch = int(prefetch)
        active = [name for name in NETWORKS if getattr(self, name) is not None]
        if isinstance(threads, dict):
            unknown = sorted(set(threads) - set(NETWORKS))
            if unknown or any(int(v) < 1 for v in threads.values()):
                raise ValueError(
                    f"threads: expected positive counts by network name {NETWORKS}, got {threads}"
                )
            self.threads = {n: int(threads.get(n, 1)) for n in active}
        else:
            self.threads = split_threads(active, threads)
        #: Nice increments of the workers (fewer cores than threads: the costliest network first).
        self.nice = lower_priorities(active, self.threads)
        self._pipeline: FramePipeline | None = None

    @classmethod
    def from_weights(
        cls,
        weights_dir: str | os.PathLike[str],
        sequence: Loader | Sequence | str | os.PathLike[str],
        *,
        networks: Iterable[str] = NETWORKS,
        device: str = "cpu",
        merge: MergeConfig | None = None,
        options: dict[str, dict[str, Any]] | None = None,
        prefetch: int = 0,
        threads: int | dict[str, int] | None = None,
    ) -> NeuralFrontend:
        """The front-end with the networks of ``networks`` loaded from ``weights_dir``.

        Files: :data:`WEIGHT_FILES` (``maskrcnn_r50_fpn.pth``, ``dd3d_dla34_kitti.pth``,
        ``bts_densenet161_kitti.pth``). ``options[name]`` are extra keyword arguments of that
        network's constructor, except ``backend``: ``"onnxruntime"`` runs the network's trunk
        on ONNX Runtime (:mod:`motslam.nets.onnx_runtime`, the ``onnx`` extra; default
        ``"eager"``). ``prefetch`` and ``threads`` are the constructor's. Raises
        :class:`~motslam.nets.checkpoint.CheckpointError` (a ``ValueError``) naming every
        missing file before any network is built.
        """
        from motslam.nets.checkpoint import CheckpointError

        wanted = list(networks)
        unknown = [n for n in wanted if n not in WEIGHT_FILES]
        if unknown:
            raise ValueError(f"networks: expected names among {NETWORKS}, got {unknown}")
        folder = Path(weights_dir)
        paths = {name: folder / WEIGHT_FILES[name] for name in wanted}
        missing = [str(p) for p in paths.values() if not p.is_file()]
        if missing:
            raise CheckpointError(
                f"{', '.join(missing)}: checkpoint file not found (a weights folder holds "
                + ", ".join(f"{WEIGHT_FILES[n]} ({n})" for n in NETWORKS)
                + "; no weights are shipped)"
            )
        opts = {name: dict(kwargs) for name, kwargs in (options or {}).items()}
        backends = {name: opts.get(name, {}).pop("backend", "eager") for name in wanted}
        for name, backend in backends.items():
            if backend not in ("eager", "onnxruntime"):
                raise ValueError(
                    f"options: {name}.backend: expected 'eager' or 'onnxruntime', got {backend!r}"
                )
        built: dict[str, Any] = {}
        if "maskrcnn" in paths:
            from motslam.nets.maskrcnn import MaskRCNN

            built["maskrcnn"] = MaskRCNN(
                paths["maskrcnn"], device=device, **opts.get("maskrcnn", {})
            )
        if "dd3d" in paths:
            from motslam.nets.dd3d import DD3D

            built["dd3d"] = DD3D(paths["dd3d"], device=device, **opts.get("dd3d", {}))
        if "bts" in paths:
            from motslam.nets.bts import BTS

            built["bts"] = BTS(paths["bts"], device=device, **opts.get("bts", {}))
        for name, backend in backends.items():
            if backend == "onnxruntime":
                from motslam.nets.onnx_runtime import use_onnxruntime

                use_onnxruntime(built[name])
        return cls(
            sequence, device=device, merge=merge, prefetch=prefetch, threads=threads, **built
        )

    # ------------------------------------------------------------------ per frame

    def _timed(self, name: str, call: Any, *args: Any) -> Any:
        start = time.perf_counter()
        out = call(*args)
        self.timings_ms[name].append(1000.0 * (time.perf_counter() - start))
        return out

    def _image(self, i: int) -> npt.NDArray[np.uint8]:
        return _rgb(self.source.image(i))

    def _stages(self) -> dict[str, Any]:
        """Each network as a timed function of the RGB image, BTS's depth checked for size."""
        K, focal = self.K, float(self.K[0, 0])
        stages: dict[str, Any] = {}
        bts, maskrcnn, dd3d = self.bts, self.maskrcnn, self.dd3d
        if bts is not None:

            def depth(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.float32]:
                out = np.asarray(self._timed("bts", bts.predict, image, focal), np.float32)
                if out.shape != image.shape[:2]:
                    raise ValueError(
                        f"bts: predicted depth of shape {out.shape}, expected {image.shape[:2]}"
                    )
                return out

            stages["bts"] = depth
        if maskrcnn is not None:
            stages["maskrcnn"] = lambda image: self._timed("maskrcnn", maskrcnn.detect, image)
        if dd3d is not None:
            stages["dd3d"] = lambda image: self._timed("dd3d", dd3d.detect, image, K)
        return stages

    def _outputs(self, i: int) -> dict[str, Any]:
        """Every network's output of frame ``i``: from the pipeline with prefetch (started, or
        restarted, at ``i`` unless ``i`` is its next frame), else one after another here."""
        stages = self._stages()
        if self.prefetch == 0 or not stages:
            image = self._image(i)
            return {name: stage(image) for name, stage in stages.items()}
        if self._pipeline is None or not self._pipeline.accepts(i):
            self.close()
            self._pipeline = FramePipeline(
                self._image, stages, i, len(self), self.prefetch, self.threads, self.nice
            )
        try:
            return self._pipeline.get(i)
        finally:
            if self._pipeline is not None and self._pipeline.next >= len(self):
                self.close()  # the last frame: nothing more to prefetch

    def _run(self, i: int) -> tuple[npt.NDArray[np.float32] | None, RawDetections]:
        if i < 0:
            i += len(self)  # as front[i] does, so that the pipeline sees frame numbers
        if self._cached is not None and self._cached[0] == i:
            return self._cached[1], self._cached[2]
        outputs = self._outputs(i)
        depth: npt.NDArray[np.float32] | None = outputs.get("bts")
        detections = merge_raw_detections(
            outputs.get("maskrcnn"), outputs.get("dd3d"), self.camera, self.merge
        )
        self._cached = (i, depth, detections)
        return depth, detections

    def depth(self, i: int) -> npt.NDArray[np.float32] | None:
        """BTS's depth of frame ``i`` (None without BTS)."""
        return self._run(i)[0]

    def raw_detections(self, i: int) -> RawDetections:
        """The merged detections of frame ``i`` (before the lenient layer)."""
        return self._run(i)[1]

    # ------------------------------------------------------------------ workers

    def close(self) -> None:
        """Stop the prefetch workers (frames not started are dropped, running network calls
        finish) and join them; a later frame starts them again. Without prefetch, nothing."""
        pipeline, self._pipeline = self._pipeline, None
        if pipeline is not None:
            pipeline.close()

    def __enter__(self) -> NeuralFrontend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __iter__(self) -> Iterator[FrameInput]:
        # An iteration stopped early (break, an exception, Ctrl-C) joins the workers.
        try:
            yield from super().__iter__()
        finally:
            self.close()
