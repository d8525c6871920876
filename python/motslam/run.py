"""Running the system over a recording and writing the results of docs/design.md section 4.

``run_sequence(source, out_dir)`` is what ``motslam run`` does: it opens the source with a
loader (:mod:`motslam.loaders`: a sequence folder, a KITTI raw drive, a KITTI tracking
sequence or a folder of images), steps the system through the frames with a progress bar and
writes into ``out_dir``:

=========================  ==========================================================
``trajectory.txt``         TUM ``t tx ty tz qx qy qz qw``, camera to world
``trajectory_kitti.txt``   the same poses, KITTI odometry format
``states.txt``             ``frame state`` per frame (``initializing``, ``ok``, ``lost``,
                           ``skipped``: a frame rejected as a whole)
``map_points.txt``         the final map's points, world frame, ``x y z`` per line
``tracks.txt``             the tracked objects (``motslam`` mode), KITTI tracking format
                           with score; 3D fields in each frame's camera (:mod:`motslam.tracks`)
``config.yaml``            the settings used (``motslam run --config`` reads it back)
``run.json``               what was run: source, layout, frame range, front-end, mode, and
                           what the lenient layer repaired, dropped and skipped
``ground_truth/``          the source's ground truth as a sequence folder without images
                           (not for sequence folders, which are their own ground truth)
``metrics.json``           scores against the ground truth, when there is some
=========================  ==========================================================

:func:`run_loader` is the same over any :class:`~motslam.loaders.Loader` or
:class:`~motslam.frontends.Frontend`.

The run is lenient where ``System.step`` is strict: the front-ends repair and drop bad
detections (:mod:`motslam.frontends.repair`), and a frame that cannot be made or that the
engine still rejects (a corrupt image file, say) is skipped with a warning naming the file.
The trajectory stays gap-free: a skipped frame's pose is the constant-velocity prediction from
the two tracked poses before it.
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

from motslam._core import SE3
from motslam.config_file import copy_config, save_config
from motslam.data import Sequence, write_kitti_poses, write_tum_trajectory
from motslam.frame import FrameInput
from motslam.frontends import (
    FRONTEND_NAMES,
    Frontend,
    ImagesOnlyFrontend,
    NeuralFrontend,
    OracleFrontend,
    PrecomputedFrontend,
    RepairReport,
    make_frontend,
)
from motslam.loaders import Loader, SequenceLoader, detect_layout, load_source
from motslam.step_timings import StepTimingLog
from motslam.system import Config, StepResult, System
from motslam.tracks import TrackLog

FRONTENDS = FRONTEND_NAMES
MODES = ("motslam", "rgbd", "mono")
#: The state written for a frame the run skipped.
SKIPPED = "skipped"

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
    #: What the lenient layer repaired and dropped over the run.
    repairs: RepairReport = field(default_factory=RepairReport)
    #: The frames skipped as a whole: ``{"frame", "file", "reason"}`` each.
    skipped: list[dict[str, Any]] = field(default_factory=list)
    #: Milliseconds per stage of every stepped frame (``StepResult.timings``).
    timings: StepTimingLog = field(default_factory=StepTimingLog)


def frame_inputs(sequence: Sequence, frontend: str, seed: int = 0) -> Frontend:
    """The per-frame inputs of ``sequence`` from the named front-end (indexable by frame).

    ``oracle``: ground truth degraded to the networks' error levels; ``precomputed``: the real
    detections of a replay sequence; ``none``: images only (monocular, no detections).
    """
    if frontend not in ("oracle", "precomputed", "none"):
        raise ValueError(f"frontend: expected oracle, precomputed or none, got {frontend!r}")
    loader = SequenceLoader(sequence.root, sequence=sequence)
    return make_frontend(frontend, loader, seed=seed)


def default_frontend(sequence: Sequence) -> str:
    """``oracle`` where the sequence has the ground truth it needs, else ``none``."""
    has_truth = (sequence.root / "depth").is_dir() and sequence.labels is not None
    return "oracle" if has_truth else "none"


def open_source(
    source: str | os.PathLike[str],
    frontend: str | None = None,
    seed: int = 0,
    kitti_seq: int | str | None = None,
    intrinsics: str | tuple[float, float, float, float] | None = None,
    **options: Any,
) -> Frontend:
    """The front-end ``frontend`` over the loader of ``source`` (any layout:
    :func:`motslam.loaders.open_loader`); default :func:`default_frontend` for a sequence
    folder, ``none`` for the other sources. ``options`` go to
    :func:`motslam.frontends.make_frontend` (``detections``, ``masks``, ``weights``, ...)."""
    if frontend is not None and frontend not in FRONTENDS:
        raise ValueError(f"frontend: expected one of {FRONTENDS}, got {frontend!r}")
    loader = load_source(source, seq=kitti_seq, intrinsics=intrinsics)
    if frontend is None:
        sequence = getattr(loader, "sequence", None)
        frontend = default_frontend(sequence) if isinstance(sequence, Sequence) else "none"
    return make_frontend(frontend, loader, seed=seed, **options)


def open_neural_source(
    source: str | os.PathLike[str],
    weights: str | os.PathLike[str],
    networks: list[str],
    kitti_seq: int | str | None = None,
    intrinsics: str | tuple[float, float, float, float] | None = None,
) -> Frontend:
    """The paper's networks, loaded from ``weights``, over any source
    (:meth:`motslam.frontends.NeuralFrontend.from_weights`)."""
    return open_source(
        source, "neural", 0, kitti_seq, intrinsics, weights=weights, networks=networks
    )


def as_frontend(frames: Loader | Frontend) -> Frontend:
    """The front-end of ``frames``: itself, a sequence loader's own, or images only."""
    if isinstance(frames, Frontend):
        return frames
    own = getattr(frames, "frontend", None)
    if isinstance(own, Frontend):
        return own
    return ImagesOnlyFrontend(frames)


def gives_depth(frontend: Frontend) -> bool:
    """Whether the front-end's frames carry depth (images-only and a neural front-end without
    its depth network give none; the others wherever the source has depth)."""
    if isinstance(frontend, ImagesOnlyFrontend):
        return False
    if isinstance(frontend, NeuralFrontend):
        return frontend.bts is not None
    if isinstance(frontend, PrecomputedFrontend) and frontend.depth_mode is None:
        return False
    if isinstance(frontend, (OracleFrontend, PrecomputedFrontend)):
        return len(frontend) > 0 and frontend.source.depth(0) is not None
    return True


def constant_velocity_pose(
    times: npt.NDArray[np.float64], T_wc: npt.NDArray[np.float64], t: float
) -> npt.NDArray[np.float64] | None:
    """``T_wc`` at time ``t`` predicted from the two last poses before it at constant
    velocity (body-frame increment scaled by the time ratio); the last pose itself when there
    is one only; None when there is none."""
    before = np.flatnonzero(times < t)
    if before.size == 0:
        return None
    b = int(before[-1])
    if before.size == 1:
        return np.array(T_wc[b])
    a = int(before[-2])
    T_a, T_b = SE3.from_matrix(T_wc[a]), SE3.from_matrix(T_wc[b])
    ratio = (t - float(times[b])) / (float(times[b]) - float(times[a]))
    step = SE3.exp(ratio * np.asarray(T_a.inverse().__mul__(T_b).log()).reshape(6))
    return np.asarray((T_b * step).matrix(), dtype=np.float64)


def fill_skipped(
    times: npt.NDArray[np.float64],
    T_wc: npt.NDArray[np.float64],
    skipped_times: list[float],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The trajectory with a constant-velocity pose at each skipped frame's time (frames
    before the first tracked one stay without a pose, as untracked frames are)."""
    if not skipped_times:
        return times, T_wc
    extra_t, extra_T = [], []
    for t in skipped_times:
        pose = constant_velocity_pose(times, T_wc, t)
        if pose is not None:
            extra_t.append(t)
            extra_T.append(pose)
    if not extra_t:
        return times, T_wc
    all_t = np.concatenate([times, np.asarray(extra_t)])
    all_T = np.concatenate([T_wc.reshape(-1, 4, 4), np.asarray(extra_T)])
    order = np.argsort(all_t, kind="stable")
    return all_t[order], all_T[order]


def make_progress(total: int, enabled: bool, desc: str = "motslam") -> tqdm[Any]:
    """A tqdm bar in frames/s; off when ``enabled`` is False or stderr is not a terminal."""
    on = enabled and sys.stderr.isatty()
    return tqdm(total=total, desc=desc, unit="frame", disable=not on, dynamic_ncols=True)


def run_loader(
    loader: Loader | Frontend,
    out_dir: str | os.PathLike[str],
    mode: str | None = None,
    start: int = 0,
    end: int | None = None,
    config: Config | None = None,
    progress: bool = True,
    evaluate: bool = True,
    on_step: StepCallback | None = None,
    source_info: dict[str, Any] | None = None,
    profile: bool = False,
) -> RunResult:
    """Run the system over frames ``[start, end)`` and write the results.

    Args:
        loader: the frames: a :class:`~motslam.frontends.Frontend` over any source, or a
            :class:`~motslam.loaders.Loader` (images only, unless it is a sequence loader
            made with a front-end).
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
        profile: also write ``timings.csv`` (milliseconds per stage and frame).

    Where a step's result carries ``keypoints`` (K, 2) (and ``keypoint_object_ids`` (K,),
    0 = background, as ``motslam._core.label_keypoints``), they are saved in
    ``keypoints.npz`` for the overlays. A frame that cannot be made or that ``System.step``
    rejects is skipped (module docstring) and listed in ``run.json``.
    """
    frontend = as_frontend(loader)
    source = frontend.source
    if mode is None:
        if config is not None and config.mode != Config().mode:
            mode = config.mode
        else:
            mode = "motslam" if gives_depth(frontend) else "mono"
    if mode not in MODES:
        raise ValueError(f"mode: expected one of {MODES}, got {mode!r}")
    n = len(frontend)
    end = n if end is None else end
    if not 0 <= start < end <= n:
        raise ValueError(f"start, end: expected 0 <= start < end <= {n}, got {start}, {end}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    cfg = Config() if config is None else copy_config(config)
    cfg.camera = frontend.camera
    cfg.mode = mode
    system = System(cfg)
    states: list[str] = []
    step_seconds: list[float] = []
    keypoints: dict[str, npt.NDArray[Any]] = {}
    tracks = TrackLog()
    repairs = RepairReport()
    repairs.add(frontend.load_report)
    skipped: list[dict[str, Any]] = []
    timings = StepTimingLog()
    bar = make_progress(end - start, progress)
    try:
        for i in range(start, end):
            try:
                frame, report = frontend.frame(i)
                t0 = time.perf_counter()
                result = system.step(frame)  # strict: a bad field raises and changes nothing
            except ValueError as err:
                file = source.frame_file(i)
                skipped.append({"frame": i, "file": file, "reason": str(err)})
                states.append(SKIPPED)
                where = f"frame {i}" + (f" ({file})" if file else "")
                tqdm.write(f"motslam run: warning: {where} skipped: {err}", file=sys.stderr)
                bar.update(1)
                continue
            step_seconds.append(time.perf_counter() - t0)
            timings.add(i, result)
            repairs.add(report)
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
    finally:
        if isinstance(frontend, NeuralFrontend):  # its prefetch workers, however the run ends
            frontend.close()
    bar.close()

    times, poses = system.trajectory()
    times, poses = fill_skipped(times, poses, [float(frontend.times[s["frame"]]) for s in skipped])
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
    if profile:
        timings.write_csv(out / "timings.csv")

    gt_dir: Path | None = None
    if isinstance(source, SequenceLoader):
        if source.gt_poses is not None or source.gt_labels is not None:
            gt_dir = source.sequence.root
    else:
        gt_dir = source.write_ground_truth(out / "ground_truth", start, end)
    frontend_name = getattr(loader, "frontend_name", None) or frontend_label(frontend)
    info: dict[str, Any] = {
        "loader": type(source).__name__,
        "name": source.name,
        "frames": [start, end],
        "mode": mode,
        "frontend": frontend_name,
        "gt_dir": None if gt_dir is None else str(Path(gt_dir).resolve()),
        "num_keyframes": system.num_keyframes,
        "num_map_points": int(points.shape[0]),
        "mean_step_s": float(np.mean(step_seconds)) if step_seconds else float("nan"),
        "lenient": {**repairs.as_dict(), "skipped_frames": skipped},
    }
    info.update(source_info or {})
    (out / "run.json").write_text(json.dumps(info, indent=2) + "\n")

    metrics = None
    # (evo cannot score an empty trajectory: a run that never initialised is not scored)
    if evaluate and gt_dir is not None and source.gt_poses is not None and len(times) > 0:
        from motslam.eval import evaluate_results

        metrics = evaluate_results(out, gt_dir)
    return RunResult(
        out, states, times, poses, metrics, step_seconds, gt_dir, repairs, skipped, timings
    )


def frontend_label(frontend: Frontend) -> str:
    """The ``run.json`` name of a front-end (``oracle``, ``precomputed``, ``neural``, ``none``)."""
    names = {
        OracleFrontend: "oracle",
        PrecomputedFrontend: "precomputed",
        NeuralFrontend: "neural",
        ImagesOnlyFrontend: "none",
    }
    return names.get(type(frontend), type(frontend).__name__)


def format_repairs(result: RunResult) -> str:
    """One line of what the lenient layer dropped, repaired and skipped in a run."""
    dropped = ", ".join(f"{k} {v}" for k, v in sorted(result.repairs.dropped.items()) if v)
    repaired = ", ".join(f"{k} {v}" for k, v in sorted(result.repairs.repaired.items()) if v)
    return (
        f"dropped: {dropped or 'nothing'}; repaired: {repaired or 'nothing'}; "
        f"skipped frames: {len(result.skipped)}"
    )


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
    **options: Any,
) -> RunResult:
    """Run the system over frames ``[start, end)`` of a source folder (``motslam run``).

    Args:
        seq_dir: a sequence folder (docs/design.md section 4; only ``image_02/`` and ``calib.txt``
            are required), a KITTI raw drive, a KITTI tracking folder (with ``kitti_seq``) or
            a folder of images (with ``intrinsics``).
        out_dir: where the results go (created).
        frontend: ``oracle``, ``precomputed``, ``neural`` or ``none``, over any source;
            default :func:`default_frontend` (sequence folders), ``none`` (other sources).
        mode: ``motslam``, ``rgbd`` or ``mono``; default see :func:`run_loader`.
        start, end: the frame range (end exclusive; None = to the last frame).
        seed: seed of the oracle's noise.
        progress: show a tqdm progress bar (when stderr is a terminal).
        evaluate: write ``metrics.json`` when the source has ground-truth poses.
        config: the settings (camera replaced by the source's).
        kitti_seq: the sequence of a KITTI tracking folder.
        intrinsics: ``fx,fy,cx,cy`` of a folder of images.
        on_step: called after each step (see :func:`run_loader`).
        options: front-end options (:func:`motslam.frontends.make_frontend`: ``detections``,
            ``masks``, ``weights``, ``networks``, ...).
    """
    loader = open_source(seq_dir, frontend, seed, kitti_seq, intrinsics, **options)
    info = describe_source(seq_dir, seed, kitti_seq, intrinsics, **options)
    return run_loader(loader, out_dir, mode, start, end, config, progress, evaluate, on_step, info)


#: Front-end options ``run.json`` keeps so that :func:`reopen_source` makes the same frames.
REOPEN_OPTIONS = ("detections", "masks", "detections_camera", "calib")


def describe_source(
    source: str | os.PathLike[str],
    seed: int = 0,
    kitti_seq: int | str | None = None,
    intrinsics: str | tuple[float, float, float, float] | None = None,
    **options: Any,
) -> dict[str, Any]:
    """The ``run.json`` entries that let :func:`reopen_source` open the source again
    (``options``: the front-end options of :data:`REOPEN_OPTIONS` that were given)."""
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
    for key in REOPEN_OPTIONS:
        value = options.get(key)
        if value is not None:
            info[key] = value if isinstance(value, int) else str(Path(value).resolve())
    return info


def reopen_source(result_dir: str | os.PathLike[str]) -> Loader | Frontend | None:
    """The frames a result folder was made from (from its ``run.json``), or None when the
    folder has no ``run.json`` or its source is gone. The oracle and precomputed front-ends
    are made again (they are cheap and repeat exactly); a neural run's frames come back images
    only (no network is re-run for pictures)."""
    path = Path(result_dir) / "run.json"
    if not path.is_file():
        return None
    info = json.loads(path.read_text())
    source = info.get("source")
    if not source or not Path(source).exists():
        return None
    loader = load_source(source, seq=info.get("kitti_seq"), intrinsics=info.get("intrinsics"))
    frontend = info.get("frontend", "none")
    if frontend not in ("oracle", "precomputed"):
        return loader
    options = {k: info[k] for k in REOPEN_OPTIONS if info.get(k) is not None}
    return make_frontend(frontend, loader, seed=int(info.get("seed", 0)), **options)
