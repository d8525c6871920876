"""The estimate in the ground truth's world: association by time and a Sim(3) alignment,
both computed by :mod:`motslam.eval.trajectory`, so the pictures show what ``motslam eval``
scores."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from motslam.eval.trajectory import align_poses, associate

FloatArray = npt.NDArray[np.float64]


@dataclass
class Alignment:
    """``x_gt = scale * R @ x_est + t``, and which poses were associated.

    Attributes:
        R, t, scale: the similarity taking estimated world points into the ground-truth world.
        est_index: (K,) indices into the estimate of the associated poses.
        gt_index: (K,) indices into the ground truth of the same poses.
        method: the alignment's method (:class:`motslam.eval.trajectory.Similarity`), or
            ``none``.
    """

    R: FloatArray
    t: FloatArray
    scale: float
    est_index: npt.NDArray[np.int64]
    gt_index: npt.NDArray[np.int64]
    method: str

    def points(self, p_w: npt.ArrayLike) -> FloatArray:
        """(N, 3) estimated-world points in the ground-truth world."""
        p = np.asarray(p_w, dtype=np.float64).reshape(-1, 3)
        return np.asarray(self.scale * p @ self.R.T + self.t, dtype=np.float64)

    def poses(self, T_wc: npt.ArrayLike) -> FloatArray:
        """(N, 4, 4) estimated ``T_wc`` in the ground-truth world (rotation, scaled position)."""
        T = np.array(T_wc, dtype=np.float64).reshape(-1, 4, 4)
        out = T.copy()
        out[:, :3, :3] = self.R[None] @ T[:, :3, :3]
        out[:, :3, 3] = self.points(T[:, :3, 3])
        return out


def identity_alignment(n: int) -> Alignment:
    """No ground truth: the estimate stays in its own world."""
    idx = np.arange(n, dtype=np.int64)
    return Alignment(np.eye(3), np.zeros(3), 1.0, idx, idx, "none")


def align_sim3(
    est_times: npt.ArrayLike,
    est_T_wc: npt.ArrayLike,
    gt_times: npt.ArrayLike,
    gt_T_wc: npt.ArrayLike,
    with_scale: bool = True,
) -> Alignment:
    """The alignment ``motslam eval`` scores with (:func:`motslam.eval.trajectory.associate`
    and :func:`~motslam.eval.trajectory.align_poses`). Raises ``ValueError`` when fewer than
    2 poses are associated."""
    est = np.asarray(est_T_wc, dtype=np.float64)
    gt = np.asarray(gt_T_wc, dtype=np.float64)
    ie, ig = associate(est_times, gt_times)
    if ie.size < 2:
        raise ValueError(f"align: need 2 or more poses associated by time, got {ie.size}")
    sim = align_poses(est[ie], gt[ig], with_scale)
    return Alignment(sim.R, sim.t, sim.scale, ie, ig, sim.method)
