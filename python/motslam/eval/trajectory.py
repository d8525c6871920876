"""Camera trajectory errors (APE, RPE) through evo's Python API (docs/design.md section 5).

The estimate is associated with the ground truth by timestamp (:func:`associate`, evo's
nearest-time matching), aligned to it (:func:`align_poses`: Umeyama's method as evo computes
it), once with scale (Sim(3), as the paper evaluates a monocular system) and once without
(SE(3), since our map is metric), and then scored with ``evo.core.metrics.APE`` (translation
part, metres) and ``evo.core.metrics.RPE`` with a delta of 1 frame: translation (metres) and
rotation angle, reported both in radians and in degrees (the paper's R.RPE column, 0.0016 on
average, reads as radians per frame). ``motslam.viz`` draws with the same two functions.

On a straight path the positions alone leave the rotation about the path undetermined and
Umeyama fails (rank-deficient covariance). The rotation then comes from each pose's position
plus the points 1 m along its three axes, and translation and scale from the positions under
that rotation; both alignments share the rotation, so the Sim(3) error never exceeds the
SE(3) error.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from evo.core import lie_algebra, metrics, sync
from evo.core.geometry import GeometryException, umeyama_alignment
from evo.core.trajectory import PoseTrajectory3D
from evo.core.units import Unit

if TYPE_CHECKING:
    from motslam.data import Sequence
    from motslam.system import System

FloatArray = npt.NDArray[np.float64]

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


@dataclass(frozen=True)
class Similarity:
    """``x_gt = scale * R @ x_est + t``: the estimate's world in the ground truth's.

    ``method`` is ``umeyama`` (positions) or ``umeyama (positions + pose axes, straight
    path)``.
    """

    R: FloatArray
    t: FloatArray
    scale: float
    method: str


#: The alignment's name when positions alone are rank-deficient.
STRAIGHT_PATH_METHOD = "umeyama (positions + pose axes, straight path)"


def associate(
    est_times: npt.ArrayLike, gt_times: npt.ArrayLike, max_diff: float = 0.01
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Indices ``(est, gt)`` of the poses associated by time: evo's nearest-time matching
    (``sync.matching_time_indices``) within ``max_diff`` seconds, from the shorter list."""
    te = np.asarray(est_times, dtype=np.float64).reshape(-1)
    tg = np.asarray(gt_times, dtype=np.float64).reshape(-1)
    if te.size == 0 or tg.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if te.size > tg.size:
        ig, ie = sync.matching_time_indices(tg, te, max_diff)
    else:
        ie, ig = sync.matching_time_indices(te, tg, max_diff)
    return np.asarray(ie, np.int64), np.asarray(ig, np.int64)


def _axis_points(T: FloatArray, scale: float) -> FloatArray:
    """(4N, 3) each pose's position and the points ``scale`` along its three axes."""
    p = T[:, :3, 3]
    axes = [p + scale * T[:, :3, k] for k in range(3)]
    return np.concatenate([p, *axes])


def align_poses(est_T: npt.ArrayLike, gt_T: npt.ArrayLike, with_scale: bool) -> Similarity:
    """The similarity (rigid with ``with_scale=False``) that best maps the estimated
    positions onto the ground truth's, for associated poses ``est_T``, ``gt_T`` (N, 4, 4).

    Umeyama's least squares over the positions where it is defined; on a straight path
    (module docstring) the rotation from positions and pose axes (the estimate's axis points
    at 1 m in the ground truth's units, by the ratio of the positions' spreads), then the
    positions' least-squares scale and translation under it.
    """
    est = np.asarray(est_T, dtype=np.float64).reshape(-1, 4, 4)
    gt = np.asarray(gt_T, dtype=np.float64).reshape(-1, 4, 4)
    x, y = est[:, :3, 3], gt[:, :3, 3]
    try:
        R, t, s = umeyama_alignment(x.T, y.T, with_scale)
        return Similarity(np.asarray(R), np.asarray(t).reshape(3), float(s), "umeyama")
    except GeometryException:
        pass
    dx, dy = x - x.mean(axis=0), y - y.mean(axis=0)
    spread_x, spread_y = float(np.sum(dx**2)), float(np.sum(dy**2))
    unit = float(np.sqrt(spread_x / spread_y)) if spread_x > 0 and spread_y > 0 else 1.0
    # The same rotation for Sim(3) and SE(3), whichever is asked: s = 1 is then a choice the
    # Sim(3) fit has, so its error is never larger.
    R, _, _ = umeyama_alignment(_axis_points(est, unit).T, _axis_points(gt, 1.0).T, True)
    R = np.asarray(R)
    s = 1.0
    if with_scale and spread_x > 0:
        s = max(float(np.sum((dx @ R.T) * dy) / spread_x), 0.0) or 1.0
    t = y.mean(axis=0) - s * R @ x.mean(axis=0)
    return Similarity(R, t, s, STRAIGHT_PATH_METHOD)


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
    ie, ig = associate(est.timestamps, ref.timestamps, max_time_diff)
    if ie.size == 0:
        raise ValueError(f"no estimated pose lies within {max_time_diff} s of a ground-truth pose")
    est_sync, ref_sync = copy.deepcopy(est), copy.deepcopy(ref)
    est_sync.reduce_to_ids(ie)
    ref_sync.reduce_to_ids(ig)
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


def evaluate_system(system: System, seq: Sequence, frames: int | None = None) -> dict[str, Any]:
    """:func:`evaluate_trajectory` of ``system``'s refined trajectory against the first
    ``frames`` poses of ``seq`` (default: all of them), the sequence a run stepped through.

    Raises:
        ValueError: ``seq`` has no ``poses.txt``, or as :func:`evaluate_trajectory`.
    """
    gt = seq.poses
    if gt is None:
        raise ValueError(f"{seq.root}: no poses.txt to score the trajectory against")
    n = len(seq) if frames is None else frames
    times, poses = system.trajectory()
    return evaluate_trajectory(times, poses, seq.times[:n], gt[:n])


def _aligned(
    est: PoseTrajectory3D, ref: PoseTrajectory3D, with_scale: bool
) -> tuple[PoseTrajectory3D, float, str]:
    """``est`` aligned to ``ref`` (:func:`align_poses`), its scale, and the method used."""
    sim = align_poses(np.asarray(est.poses_se3), np.asarray(ref.poses_se3), with_scale)
    aligned = copy.deepcopy(est)
    if with_scale:
        aligned.scale(sim.scale)
    aligned.transform(lie_algebra.se3(sim.R, sim.t))
    return aligned, sim.scale, sim.method
