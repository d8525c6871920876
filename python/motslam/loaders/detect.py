"""Which loader a path needs: :func:`detect_layout` and :func:`open_loader`."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from motslam.loaders.base import IMAGE_SUFFIXES, Loader
from motslam.loaders.video import VIDEO_SUFFIXES

if TYPE_CHECKING:
    from motslam.frontends import Frontend

#: The layouts :func:`open_loader` knows.
LAYOUTS = ("sequence", "kitti_raw", "kitti_tracking", "images", "video")


def detect_layout(path: str | os.PathLike[str]) -> str:
    """``sequence``, ``kitti_raw``, ``kitti_tracking``, ``images`` or ``video``, from the
    folder's files (or the file's suffix).

    Raises ``ValueError`` naming the path when it is none of them.
    """
    root = Path(path)
    if root.is_file() and root.suffix.lower() in VIDEO_SUFFIXES:
        return "video"
    if not root.is_dir():
        raise ValueError(
            f"source: expected a folder or a video file ({', '.join(VIDEO_SUFFIXES)}), "
            f"got {os.fspath(root)}"
        )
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
        "folder of images, a video file"
    )


def open_loader(
    path: str | os.PathLike[str],
    *,
    seq: int | str | None = None,
    intrinsics: str | tuple[float, float, float, float] | None = None,
    frontend: str = "none",
    seed: int = 0,
) -> Loader | Frontend:
    """The loader of ``path`` (:func:`load_source`), or a front-end over it.

    Args:
        path: a sequence folder, a KITTI raw drive, a KITTI tracking root, a folder of
            images or a video file.
        seq: the KITTI tracking sequence (required for that layout).
        intrinsics: ``fx,fy,cx,cy`` of a folder of images or a video (required for those).
        frontend: ``none`` gives the loader itself (images only); another name gives that
            front-end over it (:func:`motslam.frontends.make_frontend`), whatever the layout.
        seed: seed of the oracle's noise.
    """
    loader = load_source(path, seq=seq, intrinsics=intrinsics)
    if frontend == "none":
        return loader
    from motslam.frontends import make_frontend

    return make_frontend(frontend, loader, seed=seed)


def load_source(
    path: str | os.PathLike[str],
    *,
    seq: int | str | None = None,
    intrinsics: str | tuple[float, float, float, float] | None = None,
) -> Loader:
    """The loader of ``path``, layout from :func:`detect_layout` (arguments as
    :func:`open_loader`'s)."""
    from motslam.loaders.image_folder import ImageFolderLoader
    from motslam.loaders.kitti_raw import KittiRawLoader
    from motslam.loaders.kitti_tracking import KittiTrackingLoader
    from motslam.loaders.sequence import SequenceLoader
    from motslam.loaders.video import VideoLoader

    layout = detect_layout(path)
    loader: Loader
    if layout == "sequence":
        loader = SequenceLoader(path)
    elif layout == "kitti_raw":
        loader = KittiRawLoader(path)
    elif layout == "kitti_tracking":
        if seq is None:
            raise ValueError(f"seq: a KITTI tracking folder ({os.fspath(path)}) needs --seq")
        loader = KittiTrackingLoader(path, seq)
    else:
        if intrinsics is None:
            what = "a folder of images" if layout == "images" else "a video"
            raise ValueError(f"intrinsics: {what} ({os.fspath(path)}) needs 'fx,fy,cx,cy'")
        if layout == "images":
            loader = ImageFolderLoader(path, intrinsics)
        else:
            loader = VideoLoader(path, intrinsics)
    return loader
