"""Loaders: recordings on disk as :class:`~motslam.frame.FrameInput` s with ground truth.

* :class:`SequenceLoader`: our sequence folder (docs/design.md section 4), with a front-end.
* :class:`KittiRawLoader`: a KITTI raw drive (``image_02/data``, ``oxts/data``, calib files).
* :class:`KittiTrackingLoader`: the KITTI tracking layout (``training/image_02/SEQ``, ...).
* :class:`ImageFolderLoader`: a plain folder of images with given intrinsics.
* :class:`VideoLoader`: a video file with given intrinsics (PyAV; container timestamps).
* :func:`open_loader`: whichever of them a path is.

Every loader is indexable and iterable (``loader[i]`` is a ``FrameInput``), and has
``camera``, ``times``, ``gt_poses``, ``gt_labels`` and ``truth(i)``. A loader gives images;
any front-end (:mod:`motslam.frontends`) runs over any loader and adds depth and detections.
"""

from __future__ import annotations

from motslam.loaders.base import FrameTruth, Loader
from motslam.loaders.detect import detect_layout, load_source, open_loader
from motslam.loaders.image_folder import ImageFolderLoader, parse_intrinsics
from motslam.loaders.kitti_raw import KittiRawLoader, read_raw_calib, read_raw_timestamps
from motslam.loaders.kitti_tracking import KittiTrackingLoader
from motslam.loaders.sequence import SEQUENCE_FRONTENDS, SequenceLoader
from motslam.loaders.video import VIDEO_SUFFIXES, VideoLoader

__all__ = [
    "SEQUENCE_FRONTENDS",
    "FrameTruth",
    "ImageFolderLoader",
    "KittiRawLoader",
    "KittiTrackingLoader",
    "Loader",
    "SequenceLoader",
    "VIDEO_SUFFIXES",
    "VideoLoader",
    "detect_layout",
    "load_source",
    "open_loader",
    "parse_intrinsics",
    "read_raw_calib",
    "read_raw_timestamps",
]
