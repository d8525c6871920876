"""Which loader a path needs: :func:`detect_layout` and :func:`open_loader`."""

from __future__ import annotations

import os
from pathlib import Path

from motslam.loaders.base import IMAGE_SUFFIXES, Loader

#: The layouts :func:`open_loader` knows.
LAYOUTS = ("sequence", "kitti_raw", "kitti_tracking", "images")


def detect_layout(path: str | os.PathLike[str]) -> str:
    """``sequence``, ``kitti_raw``, ``kitti_tracking`` or ``images``, from the folder's files.

    Raises ``ValueError`` naming the path when it is none of them.
    """
    root = Path(path)
    if not root.is_dir():
        raise ValueError(f"source: expected a folder, got {os.fspath(root)}")
    if (root / "image_02" / "data").is_dir():
        return "kitti_raw"
    if (root / "training" / "image_02").is_dir() or (root / "testing" / "image_02").is_dir():
        return "kitti_tracking"
    if (root / "image_02").is_dir() and (root / "calib").is_dir():
        return "kitti_tracking"
    if (root / "image_02").is_dir() and (root / "calib.txt").is_file():
        return "sequence"
    if any(p.suffix.lower() in IMAGE_SUFFIXES for p in root.iterdir()):
        return "images"
    raise ValueError(
        f"source: {os.fspath(root)} is none of: a sequence folder (image_02/ + calib.txt), a "
        "KITTI raw drive (image_02/data/), a KITTI tracking folder (training/image_02/), a "
        "folder of images"
    )


def open_loader(
    path: str | os.PathLike[str],
    *,
    seq: int | str | None = None,
    intrinsics: str | tuple[float, float, float, float] | None = None,
    frontend: str = "none",
    seed: int = 0,
) -> Loader:
    """The loader of ``path`` (layout from :func:`detect_layout`).

    Args:
        path: a sequence folder, a KITTI raw drive, a KITTI tracking root or a folder of images.
        seq: the KITTI tracking sequence (required for that layout).
        intrinsics: ``fx,fy,cx,cy`` of a folder of images (required for that layout).
        frontend: the front-end of a sequence folder (``oracle``, ``precomputed``, ``none``);
            the other layouts give images only and accept ``none`` alone.
        seed: seed of the oracle's noise.
    """
    from motslam.loaders.image_folder import ImageFolderLoader
    from motslam.loaders.kitti_raw import KittiRawLoader
    from motslam.loaders.kitti_tracking import KittiTrackingLoader
    from motslam.loaders.sequence import SequenceLoader

    layout = detect_layout(path)
    if layout != "sequence" and frontend != "none":
        raise ValueError(
            f"frontend: a {layout} source gives images only, expected 'none', got {frontend!r}"
        )
    if layout == "sequence":
        return SequenceLoader(path, frontend=frontend, seed=seed)
    if layout == "kitti_raw":
        return KittiRawLoader(path)
    if layout == "kitti_tracking":
        if seq is None:
            raise ValueError(f"seq: a KITTI tracking folder ({os.fspath(path)}) needs --seq")
        return KittiTrackingLoader(path, seq)
    if intrinsics is None:
        raise ValueError(f"intrinsics: a folder of images ({os.fspath(path)}) needs 'fx,fy,cx,cy'")
    return ImageFolderLoader(path, intrinsics)
