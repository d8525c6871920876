"""A result folder of ``motslam run`` read back for drawing."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from motslam.data import TrackingLabels, read_tracking_labels, read_tum_trajectory

FloatArray = npt.NDArray[np.float64]


@dataclass
class RunData:
    """What a run wrote.

    Attributes:
        root: the result folder.
        times, T_wc: (N,) and (N, 4, 4) of ``trajectory.txt``.
        frames: (N,) frame index of each pose (from ``states.txt`` when it has one line per
            pose, else ``arange(N)``).
        states: frame index -> tracking state.
        map_points: (M, 3) world points of ``map_points.txt`` (empty when absent).
        tracks: ``tracks.txt`` (objects in the camera frame of each frame), or None.
        keypoints: frame index -> ``(uv (K, 2), object id (K,))`` of ``keypoints.npz``
            (0 = background, as ``motslam._core.label_keypoints``), when the run wrote it.
        info: ``run.json``.
    """

    root: Path
    times: FloatArray
    T_wc: FloatArray
    frames: npt.NDArray[np.int64]
    states: dict[int, str]
    map_points: FloatArray
    tracks: TrackingLabels | None
    keypoints: dict[int, tuple[FloatArray, npt.NDArray[np.int64]]] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    def pose_of_frame(self) -> dict[int, FloatArray]:
        """Frame index -> estimated ``T_wc``."""
        return {int(f): self.T_wc[k] for k, f in enumerate(self.frames)}


def read_run(result_dir: str | os.PathLike[str]) -> RunData:
    """Read a result folder; ``ValueError`` naming it when ``trajectory.txt`` is missing."""
    root = Path(result_dir)
    traj = root / "trajectory.txt"
    if not traj.is_file():
        raise ValueError(f"result_dir: {os.fspath(root)} has no trajectory.txt (not a run?)")
    times, poses = read_tum_trajectory(traj)
    states: dict[int, str] = {}
    states_path = root / "states.txt"
    if states_path.is_file():
        for line in states_path.read_text().splitlines():
            parts = line.split()
            if len(parts) == 2:
                states[int(parts[0])] = parts[1]
    if len(states) == len(times):
        frames = np.array(sorted(states), dtype=np.int64)
    else:
        frames = np.arange(len(times), dtype=np.int64)
    points_path = root / "map_points.txt"
    points = np.zeros((0, 3))
    if points_path.is_file() and points_path.stat().st_size > 0:
        points = np.loadtxt(points_path, ndmin=2).reshape(-1, 3)
    tracks_path = root / "tracks.txt"
    tracks = read_tracking_labels(tracks_path) if tracks_path.is_file() else None
    keypoints: dict[int, tuple[FloatArray, npt.NDArray[np.int64]]] = {}
    kp_path = root / "keypoints.npz"
    if kp_path.is_file():
        with np.load(kp_path) as kp:
            for key in kp.files:
                if key.endswith("_uv"):
                    f = int(key[:-3])
                    ids = kp.get(f"{key[:-3]}_obj", np.zeros(len(kp[key]), np.int64))
                    keypoints[f] = (np.asarray(kp[key], np.float64), np.asarray(ids, np.int64))
    info_path = root / "run.json"
    info = json.loads(info_path.read_text()) if info_path.is_file() else {}
    return RunData(root, times, poses, frames, states, points, tracks, keypoints, info)
