"""``motslam plot``: every picture of a result folder."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import numpy.typing as npt

from motslam import _core
from motslam.data import Sequence, TrackingLabels, read_kitti_poses, read_times
from motslam.data import read_tracking_labels as _read_labels
from motslam.frame import Detections
from motslam.frontends import Frontend
from motslam.loaders import Loader, SequenceLoader
from motslam.viz.align import Alignment, align_sim3, identity_alignment
from motslam.viz.overlay import draw_overlay, write_gif
from motslam.viz.results import RunData, read_run
from motslam.viz.topdown import plot_topdown
from motslam.viz.trajectory import plot_trajectory

FloatArray = npt.NDArray[np.float64]


def _gt(gt_dir: Path | None) -> tuple[FloatArray | None, FloatArray | None, TrackingLabels | None]:
    """(times, poses, labels) of a ground-truth folder, each None when absent."""
    if gt_dir is None:
        return None, None, None
    poses_path, labels_path = gt_dir / "poses.txt", gt_dir / "label_02.txt"
    poses = read_kitti_poses(poses_path) if poses_path.is_file() else None
    times = None
    if poses is not None:
        times_path = gt_dir / "times.txt"
        times = (
            read_times(times_path)
            if times_path.is_file()
            else np.arange(len(poses), dtype=np.float64) * 0.1
        )
    labels = _read_labels(labels_path) if labels_path.is_file() else None
    return times, poses, labels


def _frames_to_draw(frames: npt.NDArray[np.int64], count: int, every: int | None) -> list[int]:
    if every is not None:
        if every < 1:
            raise ValueError(f"every: expected a positive number of frames, got {every}")
        return [int(f) for f in frames[::every]]
    if count <= 0 or len(frames) == 0:
        return []
    picks = np.unique(np.round(np.linspace(0, len(frames) - 1, min(count, len(frames)))))
    return [int(frames[int(k)]) for k in picks]


def _image_source(run: RunData, gt_dir: Path | None) -> Loader | Frontend | None:
    from motslam.run import reopen_source

    try:
        loader = reopen_source(run.root)
    except ValueError:
        loader = None
    if loader is None and gt_dir is not None and (gt_dir / "image_02").is_dir():
        frontend = "oracle" if (gt_dir / "depth").is_dir() else "none"
        seed = int(run.info.get("seed", 0))
        loader = SequenceLoader(
            gt_dir, frontend=frontend if Sequence(gt_dir).labels else "none", seed=seed
        )
    return loader


def orb_keypoints_by_mask(
    image: npt.NDArray[np.uint8], detections: Detections, n_features: int = 1000
) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """ORB keypoints of ``image`` and, per keypoint, ``k + 1`` for the detection mask ``k`` it
    falls in (0 = background): what the system's static/dynamic split sees, for overlays of a
    run that saved no keypoints of its own."""
    uv = np.asarray(_core.OrbExtractor(n_features=n_features).extract(image).keypoints)
    ids = np.zeros(len(uv), np.int64)
    masks = np.asarray(detections.masks)
    if masks.size and len(uv):
        h, w = image.shape[:2]
        u = np.clip(np.round(uv[:, 0]).astype(int), 0, w - 1)
        v = np.clip(np.round(uv[:, 1]).astype(int), 0, h - 1)
        if masks.ndim == 2:
            ids = masks[v, u].astype(np.int64)
        else:
            inside = masks[:, v, u]  # (N, K)
            hit = inside.any(axis=0)
            ids[hit] = np.argmax(inside[:, hit], axis=0) + 1
    return uv, ids


def write_overlays(
    run: RunData,
    loader: Loader | Frontend,
    frames: list[int],
    out_dir: str | os.PathLike[str],
    gt_labels: TrackingLabels | None = None,
) -> list[Path]:
    """Draw the overlays of ``frames`` into ``out_dir/NNNNNN.png``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for f in frames:
        if not 0 <= f < len(loader):
            continue
        frame = loader[f]
        tracks = run.tracks.for_frame(f) if run.tracks is not None else None
        gt = gt_labels.for_frame(f) if gt_labels is not None else None
        kp = run.keypoints.get(f)
        state = run.states.get(f, "?")
        caption = f"frame {f}  {state}"
        if tracks is not None:
            caption += f"  {len(tracks)} objects"
        if kp is None and len(frame.detections) and np.asarray(frame.detections.masks).size:
            kp = orb_keypoints_by_mask(frame.image, frame.detections)
            caption += "  (ORB keypoints: green background, magenta in masks)"
        image = draw_overlay(
            frame.image,
            loader.camera,
            tracks=tracks,
            detections=frame.detections,
            gt=gt,
            keypoints=None if kp is None else kp[0],
            keypoint_object_ids=None if kp is None else kp[1],
            text=caption,
        )
        from PIL import Image

        path = out / f"{f:06d}.png"
        Image.fromarray(image).save(path)
        paths.append(path)
    return paths


def write_plots(
    result_dir: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    gt_dir: str | os.PathLike[str] | None = None,
    overlays: int = 8,
    every: int | None = None,
    gif: bool = True,
    gif_fps: float = 10.0,
) -> list[Path]:
    """Write ``trajectory.png``, ``topdown.png``, ``overlays/NNNNNN.png`` and ``overlays.gif``
    of a result folder into ``out_dir``; returns the paths written.

    Args:
        result_dir: a ``motslam run`` folder.
        out_dir: where the pictures go (created).
        gt_dir: a folder with the ground truth (``poses.txt``, ``times.txt``,
            ``label_02.txt``); without it the pictures show the estimate alone.
        overlays: how many evenly spaced frames to draw (0: no overlays).
        every: draw every ``every``-th frame instead.
        gif: also write the overlays as an animated GIF.
        gif_fps: the GIF's frame rate.
    """
    run = read_run(result_dir)
    if len(run.times) < 2:
        raise ValueError(
            f"result_dir: {os.fspath(result_dir)} has {len(run.times)} poses in trajectory.txt "
            "(the run never initialised); nothing to draw"
        )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    gt_path = None if gt_dir is None else Path(gt_dir)
    gt_times, gt_poses, gt_labels = _gt(gt_path)
    name = str(run.info.get("name", Path(result_dir).name))
    written = [
        plot_trajectory(out / "trajectory.png", run.times, run.T_wc, gt_times, gt_poses, title=name)
    ]
    alignment: Alignment = identity_alignment(len(run.times))
    if gt_poses is not None and gt_times is not None:
        try:
            alignment = align_sim3(run.times, run.T_wc, gt_times, gt_poses)
        except ValueError:
            pass
    T_aligned = alignment.poses(run.T_wc)
    pose_of_frame = {int(f): T_aligned[k] for k, f in enumerate(run.frames)}
    gt_pose_of_frame = None
    if gt_poses is not None and gt_labels is not None:
        # a sequence folder holds every frame; a run's ground_truth/ starts at its first frame
        offset = 0
        if gt_path is not None and not (gt_path / "image_02").is_dir():
            offset = int(run.info.get("frames", [0])[0])
        gt_pose_of_frame = {
            int(f): gt_poses[int(f) - offset]
            for f in run.frames
            if 0 <= int(f) - offset < len(gt_poses)
        }
    written.append(
        plot_topdown(
            out / "topdown.png",
            T_aligned,
            alignment.points(run.map_points) if len(run.map_points) else None,
            run.tracks,
            pose_of_frame,
            gt_labels,
            gt_pose_of_frame,
            None if gt_poses is None else gt_poses[alignment.gt_index, :3, 3],
            title=name,
        )
    )
    frames = _frames_to_draw(run.frames, overlays, every)
    if frames:
        loader = _image_source(run, gt_path)
        if loader is not None:
            paths = write_overlays(run, loader, frames, out / "overlays", gt_labels)
            written += paths
            if gif and paths:
                written.append(write_gif(paths, out / "overlays.gif", fps=gif_fps))
    return written
