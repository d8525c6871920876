"""A front-end by name over any loader: what ``motslam run --frontend NAME`` builds."""

from __future__ import annotations

import os
from collections.abc import Iterable
from typing import TYPE_CHECKING

from motslam.frontends.base import Frontend
from motslam.frontends.images_only import ImagesOnlyFrontend
from motslam.frontends.neural import NETWORKS
from motslam.frontends.oracle import OracleFrontend
from motslam.frontends.precomputed import PrecomputedFrontend

if TYPE_CHECKING:
    from motslam.loaders.base import Loader

#: The front-ends :func:`make_frontend` builds.
FRONTEND_NAMES = ("oracle", "precomputed", "neural", "none")


def has_ground_truth_inputs(loader: Loader) -> bool:
    """Whether ``loader`` has what the oracle degrades: object labels or depth."""
    return loader.gt_labels is not None or (len(loader) > 0 and loader.depth(0) is not None)


def make_frontend(
    name: str,
    loader: Loader,
    *,
    seed: int = 0,
    detections: str | os.PathLike[str] | None = None,
    masks: str | os.PathLike[str] | None = None,
    detections_camera: int = 0,
    calib: str | os.PathLike[str] | None = None,
    keep_unmatched_3d: bool = False,
    weights: str | os.PathLike[str] | None = None,
    networks: Iterable[str] = NETWORKS,
    prefetch: int = 2,
) -> Frontend:
    """The front-end ``name`` over ``loader`` (any source).

    Args:
        name: ``oracle`` (needs ground-truth objects or depth), ``precomputed`` (detections
            from ``detections``, or a replay sequence's own), ``neural`` (the networks of
            ``networks`` from the checkpoints in ``weights``) or ``none`` (images only).
        loader: the frames.
        seed: seed of the oracle's noise (also the precomputed front-end's depth noise).
        detections, masks, detections_camera, calib, keep_unmatched_3d: see
            :class:`~motslam.frontends.PrecomputedFrontend`.
        weights, networks, prefetch: see :meth:`~motslam.frontends.NeuralFrontend.from_weights`
            (``prefetch``: frames the networks run ahead of the engine, 0 = none).

    Raises ``ValueError`` naming what is missing (the oracle's ground truth, the weights).
    """
    if name not in FRONTEND_NAMES:
        raise ValueError(f"frontend: expected one of {FRONTEND_NAMES}, got {name!r}")
    if name != "precomputed" and (detections is not None or masks is not None):
        raise ValueError(
            f"detections: files of detections or masks need 'precomputed', not {name!r}"
        )
    if name == "none":
        return ImagesOnlyFrontend(loader)
    if name == "oracle":
        if not has_ground_truth_inputs(loader):
            raise ValueError(
                f"frontend: 'oracle' degrades ground-truth objects or depth, and {loader.name} "
                "has neither; use 'precomputed', 'neural' or 'none'"
            )
        return OracleFrontend(loader, seed=seed)
    if name == "precomputed":
        return PrecomputedFrontend(
            loader,
            seed=seed,
            detections=detections,
            masks=masks,
            detections_camera=detections_camera,
            calib=calib,
            keep_unmatched_3d=keep_unmatched_3d,
        )
    if weights is None:
        raise ValueError("weights: --frontend neural needs --weights DIR (a checkpoint folder)")
    # torchvision's ops library must be loaded before any EGL context (motslam.sim) exists.
    import torchvision  # noqa: F401

    from motslam.frontends.neural import NeuralFrontend

    return NeuralFrontend.from_weights(weights, loader, networks=list(networks), prefetch=prefetch)
