"""A top-down map: the camera path, the background map points, and the objects' tracks with
their boxes (estimated tracks solid, ground truth dashed), in the ground plane x-z."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402

from motslam._core import box3d_corners  # noqa: E402
from motslam.data import TrackingLabels  # noqa: E402

FloatArray = npt.NDArray[np.float64]
_TRACKED = ("Car", "Van", "Truck", "Pedestrian", "Cyclist")


def track_colour(track_id: int) -> tuple[float, float, float]:
    """A stable colour per track id (tab20)."""
    rgba = plt.get_cmap("tab20")(int(track_id) % 20)
    return (float(rgba[0]), float(rgba[1]), float(rgba[2]))


def objects_in_world(
    labels: TrackingLabels, T_wc_of_frame: dict[int, FloatArray]
) -> dict[int, list[tuple[int, FloatArray]]]:
    """Track id -> ``[(frame, footprint (4, 3) world corners of the box bottom)]``, for rows
    of tracked classes with a finite 3D box whose frame has a pose."""
    out: dict[int, list[tuple[int, FloatArray]]] = {}
    if len(labels) == 0:
        return out
    keep = np.isin(labels.type, _TRACKED) & labels.has_box3d
    rows = labels.select(keep)
    if len(rows) == 0:
        return out
    corners = box3d_corners(rows.boxes3d)[:, :4]  # bottom four, camera frame
    for k in range(len(rows)):
        T = T_wc_of_frame.get(int(rows.frame[k]))
        if T is None:
            continue
        world = corners[k] @ T[:3, :3].T + T[:3, 3]
        out.setdefault(int(rows.track_id[k]), []).append((int(rows.frame[k]), world))
    return out


def _draw_objects(
    ax: plt.Axes, objects: dict[int, list[tuple[int, FloatArray]]], dashed: bool, label: str
) -> None:
    first = True
    for tid, seq in sorted(objects.items()):
        seq.sort(key=lambda x: x[0])
        col = "0.35" if dashed else track_colour(tid)
        centres = np.array([c.mean(axis=0) for _, c in seq])
        ax.plot(
            centres[:, 0],
            centres[:, 2],
            ls="--" if dashed else "-",
            color=col,
            lw=1.0,
            label=label if first else None,
        )
        first = False
        for _, c in (seq[0], seq[-1]) if len(seq) > 1 else (seq[0],):
            ring = np.vstack([c, c[:1]])
            ax.plot(ring[:, 0], ring[:, 2], ls="--" if dashed else "-", color=col, lw=1.2)
        if not dashed:
            ax.annotate(str(tid), (centres[-1, 0], centres[-1, 2]), fontsize=7, color=col)


def plot_topdown(
    out_path: str | os.PathLike[str],
    T_wc: npt.ArrayLike,
    map_points: npt.ArrayLike | None = None,
    tracks: TrackingLabels | None = None,
    T_wc_of_frame: dict[int, FloatArray] | None = None,
    gt_labels: TrackingLabels | None = None,
    gt_T_wc_of_frame: dict[int, FloatArray] | None = None,
    gt_path: npt.ArrayLike | None = None,
    title: str = "top-down map",
) -> Path:
    """Write a PNG of the map from above (x right, z forward; one world for everything).

    Args:
        T_wc: (N, 4, 4) camera poses drawn as the path.
        map_points: (M, 3) background points (drawn small, grey; clipped to the area around
            the path).
        tracks, T_wc_of_frame: estimated objects (camera frame of each frame) and the pose of
            each frame to place them.
        gt_labels, gt_T_wc_of_frame: ground-truth objects and poses (dashed).
        gt_path: (K, 3) ground-truth camera positions (dashed black).
    """
    out = Path(out_path)
    T = np.asarray(T_wc, dtype=np.float64)
    path = T[:, :3, 3]
    fig, ax = plt.subplots(figsize=(7.5, 7.5))
    lo = path.min(axis=0) - 30.0
    hi = path.max(axis=0) + 30.0
    n_points = 0
    if map_points is not None:
        p = np.asarray(map_points, dtype=np.float64).reshape(-1, 3)
        inside = np.all((p[:, [0, 2]] > lo[[0, 2]]) & (p[:, [0, 2]] < hi[[0, 2]]), axis=1)
        p = p[inside]
        n_points = len(p)
        if n_points:
            ax.scatter(
                p[:, 0], p[:, 2], s=1.0, c="0.55", alpha=0.6, lw=0, label=f"map points ({n_points})"
            )
    if gt_path is not None:
        g = np.asarray(gt_path, dtype=np.float64).reshape(-1, 3)
        ax.plot(g[:, 0], g[:, 2], "k--", lw=1.0, label="camera, ground truth")
    ax.plot(path[:, 0], path[:, 2], color="tab:red", lw=2.0, label="camera, estimate")
    ax.plot(path[0, 0], path[0, 2], "ko", ms=5)
    # camera heading every few poses (the optical axis, z)
    step = max(1, len(T) // 12)
    for k in range(0, len(T), step):
        d = T[k, :3, 2] * 2.0
        ax.arrow(
            path[k, 0],
            path[k, 2],
            d[0],
            d[2],
            width=0.05,
            head_width=0.6,
            color="tab:red",
            alpha=0.7,
            length_includes_head=True,
        )
    if gt_labels is not None and gt_T_wc_of_frame is not None:
        _draw_objects(
            ax, objects_in_world(gt_labels, gt_T_wc_of_frame), True, "objects, ground truth"
        )
    n_tracks = 0
    if tracks is not None and T_wc_of_frame is not None:
        est_objects = objects_in_world(tracks, T_wc_of_frame)
        n_tracks = len(est_objects)
        _draw_objects(ax, est_objects, False, "objects, estimate")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m, forward)")
    ax.set_title(f"{title}: {len(T)} poses, {n_points} points, {n_tracks} tracks")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
