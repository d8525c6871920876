"""Writes a rendered sequence in the motslam sequence layout (docs/design.md section 4).

Everything goes through the :mod:`motslam.data` writers: ``image_02/NNNNNN.png``,
``depth/NNNNNN.png`` (uint16 metres*256), ``instances/NNNNNN.png`` (KITTI-MOTS), and the text
files ``label_02.txt``, ``poses.txt`` (T_w_cam), ``calib.txt``, ``times.txt``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from motslam.data import (
    Calib,
    TrackingLabels,
    write_calib,
    write_depth_png,
    write_image,
    write_instance_png,
    write_kitti_poses,
    write_times,
    write_tracking_labels,
)


def frame_name(i: int) -> str:
    """File name of frame ``i``: ``NNNNNN.png``."""
    return f"{i:06d}.png"


class SequenceWriter:
    """Writes the frames and ground truth of one sequence into ``root`` (created)."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        for sub in ("image_02", "depth", "instances"):
            (self.root / sub).mkdir(parents=True, exist_ok=True)

    def write_frame(
        self,
        i: int,
        rgb: npt.NDArray[np.uint8],
        depth: npt.NDArray[np.float32],
        instances: npt.NDArray[np.uint16],
    ) -> None:
        """Write frame ``i``'s colour image, depth map (metres) and KITTI-MOTS instance map."""
        name = frame_name(i)
        write_image(self.root / "image_02" / name, rgb)
        write_depth_png(self.root / "depth" / name, depth)
        write_instance_png(self.root / "instances" / name, instances)

    def write_ground_truth(
        self,
        labels: TrackingLabels,
        T_wc: npt.NDArray[np.float64],
        times: npt.NDArray[np.float64],
        K: npt.NDArray[np.float64],
    ) -> None:
        """Write ``label_02.txt``, ``poses.txt``, ``times.txt`` and ``calib.txt`` (P2 = [K | 0])."""
        write_tracking_labels(self.root / "label_02.txt", labels)
        write_kitti_poses(self.root / "poses.txt", T_wc)
        write_times(self.root / "times.txt", times)
        P2 = np.hstack([K, np.zeros((3, 1))])
        write_calib(self.root / "calib.txt", Calib(P2=P2))
