"""Camera trajectory errors (APE, RPE) through evo's Python API (docs/design.md section 5).

The estimate is associated with the ground truth by timestamp (``evo.core.sync``), aligned to
it with Umeyama's method (``PoseTrajectory3D.align``), once with scale (Sim(3), as the paper
evaluates a monocular system) and once without (SE(3), since our map is metric), and then
scored with ``evo.core.metrics.APE`` (translation part, metres) and ``evo.core.metrics.RPE``
with a delta of 1 frame: translation (metres) and rotation angle, reported both in radians
and in degrees (the paper's R.RPE column, 0.0016 on average, reads as radians per frame).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import numpy.typing as npt
from evo.core import metrics, sync
from evo.core.geometry import GeometryException
from evo.core.trajectory import PoseTrajectory3D
from evo.core.units import Unit

#: The statistics reported for each error.
STATISTICS = ("rmse", "mean", "median", "max", "std")


def _trajectory(times: npt.ArrayLike, poses: npt.ArrayLike, name: str) -> PoseTrajectory3D:
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    p = np.asarray(poses, dtype=np.float64)
    if p.ndim != 3 or p.shape[1:] != (4, 4):
        raise ValueError(f"{name}_poses must have shape (N, 4, 4), got {p.shape}")
    if t.shape[0] != p.shape[0]:
        raise ValueError(
            f"{name}_times must have one entry per pose: {t.shape[0]} times, {p.shape[0]} poses"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
        raise ValueError(f"{name}_times and {name}_poses must be finite")
    return PoseTrajectory3D(poses_se3=list(p), timestamps=t)


def _stats(metric: metrics.PE) -> dict[str, float]:
    all_stats = metric.get_all_statistics()
    return {k: float(all_stats[k]) for k in STATISTICS}


def _rpe(ref: PoseTrajectory3D, est: PoseTrajectory3D) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    relations = {
        "trans_m": metrics.PoseRelation.translation_part,
        "rot_rad": metrics.PoseRelation.rotation_angle_rad,
        "rot_deg": metrics.PoseRelation.rotation_angle_deg,
    }
    for key, relation in relations.items():
        rpe = metrics.RPE(relation, delta=1, delta_unit=Unit.frames, all_pairs=False)
        rpe.process_data((ref, est))
        out[key] = _stats(rpe)
    return out


def evaluate_trajectory(
    est_times: npt.ArrayLike,
    est_poses: npt.ArrayLike,
    gt_times: npt.ArrayLike,
    gt_poses: npt.ArrayLike,
    max_time_diff: float = 0.01,
) -> dict[str, Any]:
    """APE and RPE of an estimated camera trajectory against the ground truth.

    Args:
        est_times: (N,) timestamps of the estimate, seconds.
        est_poses: (N, 4, 4) estimated ``T_wc`` (camera to world).
        gt_times: (M,) ground-truth timestamps, seconds.
        gt_poses: (M, 4, 4) ground-truth ``T_wc``.
        max_time_diff: the largest timestamp difference (s) at which an estimated and a
            ground-truth pose are associated (evo's nearest-time association).

    Returns:
        A dict with ``num_est``, ``num_gt``, ``num_matched``; ``path_length_m`` (the associated
        ground truth's path length); for each alignment ``sim3`` and ``se3`` a dict with
        ``ape_m`` (statistics ``rmse mean median max std`` of the translation error, metres),
        ``ape_rmse_percent`` (APE RMSE as a percentage of the path length), ``rpe``
        (``trans_m``, ``rot_rad``, ``rot_deg`` statistics, delta 1 associated frame) and the
        alignment's ``scale`` (1 for SE(3)).

    Raises:
        ValueError: bad shapes, or fewer than 3 associated poses.
    """
    est = _trajectory(est_times, est_poses, "est")
    ref = _trajectory(gt_times, gt_poses, "gt")
    if max_time_diff <= 0:
        raise ValueError(f"max_time_diff must be a positive number of seconds, got {max_time_diff}")
    try:
        ref_sync, est_sync = sync.associate_trajectories(ref, est, max_diff=max_time_diff)
    except sync.SyncException as exc:
        raise ValueError(
            f"no estimated pose lies within {max_time_diff} s of a ground-truth pose: {exc}"
        ) from None
    n = ref_sync.num_poses
    if n < 3:
        raise ValueError(f"need at least 3 associated poses to align, got {n}")
    path_length = float(ref_sync.path_length)
    result: dict[str, Any] = {
        "num_est": est.num_poses,
        "num_gt": ref.num_poses,
        "num_matched": n,
        "max_time_diff_s": max_time_diff,
        "path_length_m": path_length,
        "rpe_delta_frames": 1,
        "ape_pose_relation": "translation part",
    }
    for key, with_scale in (("sim3", True), ("se3", False)):
        aligned, scale, method = _aligned(est_sync, ref_sync, with_scale)
        ape = metrics.APE(metrics.PoseRelation.translation_part)
        ape.process_data((ref_sync, aligned))
        ape_stats = _stats(ape)
        result[key] = {
            "scale": float(scale),
            "ape_m": ape_stats,
            "ape_rmse_percent": 100.0 * ape_stats["rmse"] / path_length
            if path_length > 0
            else float("nan"),
            "rpe": _rpe(ref_sync, aligned),
            "alignment": method,
        }
    return result


def _aligned(
    est: PoseTrajectory3D, ref: PoseTrajectory3D, with_scale: bool
) -> tuple[PoseTrajectory3D, float, str]:
    """``est`` aligned to ``ref`` by Umeyama (evo), its scale, and the method used.

    On a straight path the positions' covariance has rank 1 and Umeyama is undefined (evo
    raises); the trajectories are then aligned at their first pose (evo's ``align_origin``),
    with the scale, for Sim(3), the ratio of the path lengths.
    """
    aligned = copy.deepcopy(est)
    try:
        _, _, scale = aligned.align(ref, correct_scale=with_scale)
        return aligned, float(scale), "umeyama"
    except GeometryException:
        aligned = copy.deepcopy(est)
        scale = 1.0
        if with_scale and aligned.path_length > 0:
            scale = float(ref.path_length / aligned.path_length)
            aligned.scale(scale)
        aligned.align_origin(ref)
        return aligned, scale, "origin (straight path)"
