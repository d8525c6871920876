"""KITTI raw drives (``2011_09_26/2011_09_26_drive_0001_sync/``) with oxts ground truth.

Layout read (the raw data's synced+rectified download)::

    2011_09_26/calib_cam_to_cam.txt      P_rect_0k, R_rect_00 (read_calib spelling)
    2011_09_26/calib_velo_to_cam.txt     R: 9 numbers, T: 3 numbers
    2011_09_26/calib_imu_to_velo.txt     R: 9 numbers, T: 3 numbers
    2011_09_26/2011_09_26_drive_0001_sync/
        image_02/data/0000000000.png     rectified left colour frames
        image_02/timestamps.txt          ``YYYY-MM-DD hh:mm:ss.nnnnnnnnn`` per frame (optional)
        oxts/data/0000000000.txt         one oxts packet per frame (optional: ground truth)

The calibration files are looked for in the drive folder first, then in its parent (the date
folder). Ground-truth poses are the oxts poses moved into camera 2
(:func:`motslam.data.oxts_to_camera_poses`), world = the first frame's camera.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np
import numpy.typing as npt

from motslam._core import PinholeCamera
from motslam.data import Calib, oxts_to_camera_poses, read_calib, read_oxts
from motslam.data._text import iter_lines, location, parse_floats
from motslam.data.times import check_next_time
from motslam.loaders.base import DEFAULT_FRAME_PERIOD, ImageFileLoader, camera_from_K, image_files

CALIB_FILES = ("calib_cam_to_cam.txt", "calib_velo_to_cam.txt", "calib_imu_to_velo.txt")


def read_rigid(path: str | os.PathLike[str]) -> npt.NDArray[np.float64]:
    """(3, 4) ``[R | T]`` of a KITTI raw ``calib_velo_to_cam.txt`` / ``calib_imu_to_velo.txt``.

    Raises ``ValueError`` naming the file (and line) when ``R:`` (9 numbers) or ``T:``
    (3 numbers) is malformed or missing.
    """
    found: dict[str, npt.NDArray[np.float64]] = {}
    for lineno, tokens in iter_lines(path):
        key = tokens[0].rstrip(":")
        if key in ("R", "T"):
            if key in found:
                raise ValueError(f"{location(path, lineno)}: {key} given twice")
            found[key] = parse_floats(
                tokens[1:], path, lineno, count=9 if key == "R" else 3, what=key
            )
    missing = [k for k in ("R", "T") if k not in found]
    if missing:
        raise ValueError(f"{os.fspath(path)}: no {' and '.join(missing)} line")
    out = np.zeros((3, 4))
    out[:, :3] = found["R"].reshape(3, 3)
    out[:, 3] = found["T"]
    return out


def read_raw_calib(folder: str | os.PathLike[str]) -> Calib:
    """The :class:`Calib` of a KITTI raw date folder's three calibration files."""
    root = Path(folder)
    cam = read_calib(root / "calib_cam_to_cam.txt")
    cam.Tr_velo_to_cam = read_rigid(root / "calib_velo_to_cam.txt")
    cam.Tr_imu_to_velo = read_rigid(root / "calib_imu_to_velo.txt")
    return cam


def read_raw_timestamps(path: str | os.PathLike[str]) -> npt.NDArray[np.float64]:
    """(N,) seconds since the first line of a raw ``timestamps.txt`` (nanosecond text)."""
    stamps: list[np.datetime64] = []
    linenos: list[int] = []
    with open(path, encoding="utf-8") as handle:
        for lineno, line in enumerate(handle, start=1):
            text = line.strip()
            if not text:
                continue
            try:
                stamp = np.datetime64(text.replace(" ", "T"), "ns")
                if np.isnat(stamp):  # "NaT" parses
                    raise ValueError
                stamps.append(stamp)
                linenos.append(lineno)
            except ValueError:
                raise ValueError(
                    f"{location(path, lineno)}: expected 'YYYY-MM-DD hh:mm:ss.fffffffff', "
                    f"got {text!r}"
                ) from None
    if not stamps:
        return np.zeros(0)
    ns = np.array([(s - stamps[0]).astype("timedelta64[ns]").astype(np.int64) for s in stamps])
    times = ns.astype(np.float64) * 1e-9
    for k in range(1, len(times)):
        check_next_time(float(times[k]), float(times[k - 1]), path, linenos[k])
    return times


class KittiRawLoader(ImageFileLoader):
    """One KITTI raw drive, camera 2 (left colour), with oxts ground-truth poses.

    Args:
        drive_dir: the ``..._drive_NNNN_sync`` folder.
        calib_dir: folder of the three ``calib_*.txt`` files; default: the drive folder if they
            are there, else its parent.

    Raises ``ValueError`` naming what is missing (image folder, calibration files) or when the
    number of oxts packets or timestamps differs from the number of images.
    """

    def __init__(
        self, drive_dir: str | os.PathLike[str], calib_dir: str | os.PathLike[str] | None = None
    ) -> None:
        self.root = Path(drive_dir)
        self.name = self.root.name
        self._files = image_files(self.root / "image_02" / "data")
        if calib_dir is None:
            here = all((self.root / f).is_file() for f in CALIB_FILES)
            calib_dir = self.root if here else self.root.parent
        self.calib_dir = Path(calib_dir)
        missing = [f for f in CALIB_FILES if not (self.calib_dir / f).is_file()]
        if missing:
            raise ValueError(
                f"{os.fspath(self.calib_dir)}: KITTI raw calibration {', '.join(missing)} "
                "not found (looked in the drive folder and its parent)"
            )

    @functools.cached_property
    def calib(self) -> Calib:
        """The drive's calibration (``P0..P3``, ``R0_rect``, ``Tr_velo_to_cam``,
        ``Tr_imu_to_velo``)."""
        return read_raw_calib(self.calib_dir)

    @functools.cached_property
    def camera(self) -> PinholeCamera:  # type: ignore[override]
        width, height = self._image_size()
        return camera_from_K(self.calib.K, width, height)

    @functools.cached_property
    def times(self) -> npt.NDArray[np.float64]:  # type: ignore[override]
        path = self.root / "image_02" / "timestamps.txt"
        if not path.is_file():
            return np.arange(len(self), dtype=np.float64) * DEFAULT_FRAME_PERIOD
        times = read_raw_timestamps(path)
        if times.shape[0] != len(self):
            raise ValueError(
                f"{os.fspath(path)}: {times.shape[0]} timestamps for {len(self)} frames"
            )
        return times

    @functools.cached_property
    def oxts(self) -> npt.NDArray[np.float64] | None:
        """(N, 30) oxts packets of ``oxts/data/``, or None when the drive has none."""
        folder = self.root / "oxts" / "data"
        if not folder.is_dir():
            return None
        files = sorted(folder.glob("*.txt"))
        if len(files) != len(self):
            raise ValueError(
                f"{os.fspath(folder)}: {len(files)} oxts packets for {len(self)} image frames"
            )
        return np.concatenate([read_oxts(f) for f in files], axis=0)

    @functools.cached_property
    def gt_poses(self) -> npt.NDArray[np.float64] | None:  # type: ignore[override]
        if self.oxts is None:
            return None
        return oxts_to_camera_poses(self.oxts, self.calib, camera=2)
