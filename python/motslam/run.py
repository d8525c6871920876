"""Running the system over a recording and writing the results of docs/design.md section 4.

``run_sequence(source, out_dir)`` is what ``motslam run`` does: it opens the source with a
loader (:mod:`motslam.loaders`: a sequence folder, a KITTI raw drive, a KITTI tracking
sequence or a folder of images), steps the system through the frames with a progress bar and
writes into ``out_dir``:

=========================  ==========================================================
``trajectory.txt``         TUM ``t tx ty tz qx qy qz qw``, camera to world
``trajectory_kitti.txt``   the same poses, KITTI odometry format
``states.txt``             ``frame state`` per frame (``initializing``, ``ok``, ``lost``)
``map_points.txt``         the final map's points, world frame, ``x y z`` per line
``tracks.txt``             the tracked objects (``motslam`` mode), KITTI tracking format
                           with score; 3D fields in each frame's camera (:mod:`motslam.tracks`)
``config.yaml``            the settings used (``motslam run --config`` reads it back)
``run.json``               what was run: source, layout, frame range, front-end, mode
``ground_truth/``          the source's ground truth as a sequence folder without images
                           (not for sequence folders, which are their own ground truth)
``metrics.json``           scores against the ground truth, when there is some
=========================  ==========================================================

:func:`run_loader` is the same over any :class:`~motslam.loaders.Loader`.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from tqdm import tqdm

from motslam.config_file import copy_config, save_config
from motslam.data import Sequence, write_kitti_poses, write_tum_trajectory
from motslam.frame import FrameInput
from motslam.frontends import Frontend
from motslam.loaders import Loader, SequenceLoader, detect_layout, open_loader
from motslam.loaders.sequence import SEQUENCE_FRONTENDS
from motslam.system import Config, StepResult, System
from motslam.tracks import TrackLog

FRONTENDS = SEQUENCE_FRONTENDS
MODES = ("motslam", "rgbd", "mono")

#: Called after every step with (frame index, its input, the step's result, the system).
StepCallback = Callable[[int, FrameInput, StepResult, System], None]


@dataclass
class RunResult:
    """What a run produced."""

    out_dir: Path
    states: list[str]
    timestamps: npt.NDArray[np.float64]
    T_wc: npt.NDArray[np.float64]
    metrics: dict[str, Any] | None
    #: Seconds spent in ``System.step`` per frame.
    step_seconds: list[float] = field(default_factory=list)
    #: The ground-truth folder the run was scored against, or None.
    gt_dir: Path | None = None


def frame_inputs(sequence: Sequence, frontend: str, seed: int = 0) -> Frontend:
    """The per-frame inputs of ``sequence`` from the named front-end (indexable by frame).

    ``oracle``: ground truth degraded to the networks' error levels; ``precomputed``: the real
    detections of a replay sequence; ``none``: images only (monocular, no detections).
    """
    if frontend not in FRONTENDS:
        raise ValueError(f"frontend: expected one of {FRONTENDS}, got {frontend!r}")
    return SequenceLoader(sequence.root, frontend=frontend, seed=seed).frontend


def default_frontend(sequence: Sequence) -> str:
    """``oracle`` where the sequence has the ground truth it needs, else ``none``."""
    has_truth = (sequence.root / "depth").is_dir() and sequence.labels is not None
    return "oracle" if has_truth else "none"


def open_neural_source(
    source: str | os.PathLike[str], weights: str | os.PathLike[str], networks: list[str]
) -> Loader:
    """A sequence folder whose frames come from the paper's networks, loaded from ``weights``
    (:meth:`motslam.frontends.NeuralFrontend.from_weights`)."""
    if detect_layout(source) != "sequence":
        raise ValueError(
            f"frontend: 'neural' runs on a sequence folder (image_02/ + calib.txt), "
            f"{os.fspath(source)} is a {detect_layout(source)} source"
        )
    # torchvision's ops library must be loaded before any EGL context (motslam.sim) exists.
    import torchvision  # noqa: F401

    from motslam.frontends.neural import NeuralFrontend

    frontend = NeuralFrontend.from_weights(weights, source, networks=networks)
    return SequenceLoader(source, frontend=frontend)


def open_source(
    source: str | os.PathLike[str],
    frontend: str | None = None,
    seed: int = 0,
    kitti_seq: int | str | None = None,
    intrinsics: str | tuple[float, float, float, float] | None = None,
) -> Loader:
    """The loader of a source folder with its front-end (default: :func:`default_frontend`
    for a sequence folder, ``none`` for the other layouts)."""
    if frontend is not None and frontend not in FRONTENDS:
        raise ValueError(f"frontend: expected one of {FRONTENDS}, got {frontend!r}")
    if frontend is None:
        is_sequence = detect_layout(source) == "sequence"
        frontend = default_frontend(Sequence(source)) if is_sequence else "none"
    return open_loader(source, seq=kitti_seq, intrinsics=intrinsics, frontend=frontend, seed=seed)


def _has_depth(loader: Loader) -> bool:
    """Whether the loader's front-end gives depth (any front-end but images-only and a
    neural one without its depth network does)."""
    from motslam.frontends import ImagesOnlyFrontend

    if not isinstance(loader, SequenceLoader):
        return False
    if isinstance(loader.frontend, ImagesOnlyFrontend):
        return False
    return getattr(loader.frontend, "bts", True) is not None


def make_progress(total: int, enabled: bool, desc: str = "motslam") -> tqdm[Any]:
    """A tqdm bar in frames/s; off when ``enabled`` is False or stderr is not a terminal."""
    on = enabled and sys.stderr.isatty()
    return tqdm(total=total, desc=desc, unit="frame", disable=not on, dynamic_ncols=True)


def run_loader(
    loader: Loader,
    out_dir: str | os.PathLike[str],
    mode: str | None = None,
    start: int = 0,
    end: int | None = None,
    config: Config | None = None,
    progress: bool = True,
    evaluate: bool = True,
    on_step: StepCallback | None = None,
    source_info: dict[str, Any] | None = None,
) -> RunResult:
    """Run the system over frames ``[start, end)`` of ``loader`` and write the results.

    Args:
        loader: the frames (:mod:`motslam.loaders`).
        out_dir: where the results go (created).
        mode: ``motslam``, ``rgbd`` or ``mono``; default: ``config.mode`` when ``config`` sets
            another mode than the default, else ``mono`` without a front-end giving depth and
            ``motslam`` with one.
        start, end: the frame range (end exclusive; None = to the last frame).
        config: the settings (its camera is replaced by the loader's); default ``Config()``.
        progress: show a tqdm progress bar (only when stderr is a terminal).
        evaluate: score the run into ``metrics.json`` when the source has ground truth.
        on_step: called after each step with ``(frame index, input, result, system)`` (used
            for rerun logging).
        source_info: extra entries for ``run.json``.

    Where a step's result carries ``keypoints`` (K, 2) (and ``keypoint_object_ids`` (K,),
    0 = background, as ``motslam._core.label_keypoints``), they are saved in
    ``keypoints.npz`` for the overlays.
    """
    if mode is None:
        if config is not None and config.mode != Config().mode:
            mode = config.mode
        else:
            mode = "motslam" if _has_depth(loader) else "mono"
    if mode not in MODES:
        raise ValueError(f"mode: expected one of {MODES}, got {mode!r}")
    n = len(loader)
    end = n if end is None else end
    if not 0 <= start < end <= n:
        raise ValueError(f"start, end: expected 0 <= start < end <= {n}, got {start}, {end}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    cfg = Config() if config is None else copy_config(config)
    cfg.camera = loader.camera
    cfg.mode = mode
    system = System(cfg)
    states: list[str] = []
    step_seconds: list[float] = []
    keypoints: dict[str, npt.NDArray[Any]] = {}
    tracks = TrackLog()
    bar = make_progress(end - start, progress)
    for i in range(start, end):
        frame = loader[i]
        t0 = time.perf_counter()
        result = system.step(frame)
        step_seconds.append(time.perf_counter() - t0)
        states.append(result.tracking_state)
        if on_step is not None:
            on_step(i, frame, result, system)
        uv = getattr(result, "keypoints", None)
        if uv is not None:
            keypoints[f"{i:06d}_uv"] = np.asarray(uv, np.float32).reshape(-1, 2)
            ids = getattr(result, "keypoint_object_ids", None)
            if ids is not None:
                keypoints[f"{i:06d}_obj"] = np.asarray(ids, np.int32).reshape(-1)
        objects = getattr(result, "objects", None) or []
        # 3D rows in this frame's camera: T_co = inv(T_wc) @ T_wo (motslam.tracks)
        tracks.add(i, objects, np.asarray(result.T_wc, np.float64))
        bar.set_postfix(
            state=result.tracking_state,
            objects=len(objects),
            inliers=result.num_tracked,
            refresh=False,
        )
        bar.update(1)
    bar.close()

    times, poses = system.trajectory()
    write_tum_trajectory(out / "trajectory.txt", times, poses)
    write_kitti_poses(out / "trajectory_kitti.txt", poses)
    (out / "states.txt").write_text(
        "".join(f"{i} {s}\n" for i, s in zip(range(start, end), states, strict=True))
    )
    points = system.map_points()
    np.savetxt(out / "map_points.txt", points.reshape(-1, 3), fmt="%.6f")
    save_config(out / "config.yaml", cfg)
    if mode == "motslam":  # the only mode that tracks objects
        tracks.write(out / "tracks.txt")
    if keypoints:
        np.savez_compressed(out / "keypoints.npz", **keypoints)  # type: ignore[arg-type]

    gt_dir: Path | None = None
    if isinstance(loader, SequenceLoader):
        if loader.gt_poses is not None or loader.gt_labels is not None:
            gt_dir = loader.sequence.root
    else:
        gt_dir = loader.write_ground_truth(out / "ground_truth", start, end)
    info: dict[str, Any] = {
        "loader": type(loader).__name__,
        "name": loader.name,
        "frames": [start, end],
        "mode": mode,
        "frontend": getattr(loader, "frontend_name", "none"),
        "gt_dir": None if gt_dir is None else str(Path(gt_dir).resolve()),
        "num_keyframes": system.num_keyframes,
        "num_map_points": int(points.shape[0]),
        "mean_step_s": float(np.mean(step_seconds)),
    }
    info.update(source_info or {})
    (out / "run.json").write_text(json.dumps(info, indent=2) + "\n")

    metrics = None
    # (evo cannot score an empty trajectory: a run that never initialised is not scored)
    if evaluate and gt_dir is not None and loader.gt_poses is not None and len(times) > 0:
        from motslam.eval import evaluate_results

        metrics = evaluate_results(out, gt_dir)
    return RunResult(out, states, times, poses, metrics, step_seconds, gt_dir)


def run_sequence(
    seq_dir: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    frontend: str | None = None,
    mode: str | None = None,
    start: int = 0,
    end: int | None = None,
    seed: int = 0,
    progress: bool = True,
    evaluate: bool = True,
    config: Config | None = None,
    kitti_seq: int | str | None = None,
    intrinsics: str | tuple[float, float, float, float] | None = None,
    on_step: StepCallback | None = None,
) -> RunResult:
    """Run the system over frames ``[start, end)`` of a source folder (``motslam run``).

    Args:
        seq_dir: a sequence folder (docs/design.md section 4; only ``image_02/`` and ``calib.txt``
            are required), a KITTI raw drive, a KITTI tracking folder (with ``kitti_seq``) or
            a folder of images (with ``intrinsics``).
        out_dir: where the results go (created).
        frontend: ``oracle``, ``precomputed`` or ``none`` (sequence folders; the other
            layouts give images only); default :func:`default_frontend`.
        mode: ``motslam``, ``rgbd`` or ``mono``; default see :func:`run_loader`.
        start, end: the frame range (end exclusive; None = to the last frame).
        seed: seed of the oracle's noise.
        progress: show a tqdm progress bar (when stderr is a terminal).
        evaluate: write ``metrics.json`` when the source has ground-truth poses.
        config: the settings (camera replaced by the source's).
        kitti_seq: the sequence of a KITTI tracking folder.
        intrinsics: ``fx,fy,cx,cy`` of a folder of images.
        on_step: called after each step (see :func:`run_loader`).
    """
    loader = open_source(seq_dir, frontend, seed, kitti_seq, intrinsics)
    info = describe_source(seq_dir, seed, kitti_seq, intrinsics)
    return run_loader(loader, out_dir, mode, start, end, config, progress, evaluate, on_step, info)


def describe_source(
    source: str | os.PathLike[str],
    seed: int = 0,
    kitti_seq: int | str | None = None,
    intrinsics: str | tuple[float, float, float, float] | None = None,
) -> dict[str, Any]:
    """The ``run.json`` entries that let :func:`reopen_source` open the source again."""
    info: dict[str, Any] = {
        "source": str(Path(source).resolve()),
        "layout": detect_layout(source),
        "seed": seed,
    }
    if kitti_seq is not None:
        info["kitti_seq"] = str(kitti_seq)
    if intrinsics is not None:
        info["intrinsics"] = (
            intrinsics if isinstance(intrinsics, str) else ",".join(map(repr, intrinsics))
        )
    return info


def reopen_source(result_dir: str | os.PathLike[str]) -> Loader | None:
    """The loader a result folder was made from (from its ``run.json``), or None when the
    folder has no ``run.json`` or its source is gone."""
    path = Path(result_dir) / "run.json"
    if not path.is_file():
        return None
    info = json.loads(path.read_text())
    frontend = info.get("frontend", "none")
    source = info.get("source")
    if not source or not Path(source).is_dir():
        return None
    return open_loader(
        source,
        seq=info.get("kitti_seq"),
        intrinsics=info.get("intrinsics"),
        # A network front-end is not re-run for pictures: its frames come back images-only.
        frontend=frontend if frontend in FRONTENDS else "none",
        seed=int(info.get("seed", 0)),
    )
