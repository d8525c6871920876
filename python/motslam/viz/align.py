"""The estimate in the ground truth's world: association by time and a Sim(3) alignment."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from evo.core.geometry import GeometryException, umeyama_alignment

FloatArray = npt.NDArray[np.float64]


@dataclass
class Alignment:
    """``x_gt = scale * R @ x_est + t``, and which poses were associated.

    Attributes:
        R, t, scale: the similarity taking estimated world points into the ground-truth world.
        est_index: (K,) indices into the estimate of the associated poses.
        gt_index: (K,) indices into the ground truth of the same poses.
        method: ``umeyama`` or ``origin`` (first pose, straight paths) or ``none``.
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


def associate(
    est_times: npt.ArrayLike, gt_times: npt.ArrayLike, max_diff: float = 0.01
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Indices ``(est, gt)`` of the nearest ground-truth time within ``max_diff`` seconds."""
    te = np.asarray(est_times, dtype=np.float64).reshape(-1)
    tg = np.asarray(gt_times, dtype=np.float64).reshape(-1)
    if te.size == 0 or tg.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    order = np.argsort(tg)
    pos = np.clip(np.searchsorted(tg[order], te), 1, tg.size - 1) if tg.size > 1 else None
    if pos is None:
        nearest = np.zeros(te.size, np.int64)
    else:
        left, right = order[pos - 1], order[pos]
        nearest = np.where(np.abs(tg[left] - te) <= np.abs(tg[right] - te), left, right)
    ok = np.abs(tg[nearest] - te) <= max_diff
    return np.flatnonzero(ok).astype(np.int64), nearest[ok].astype(np.int64)


def align_sim3(
    est_times: npt.ArrayLike,
    est_T_wc: npt.ArrayLike,
    gt_times: npt.ArrayLike,
    gt_T_wc: npt.ArrayLike,
    with_scale: bool = True,
) -> Alignment:
    """Umeyama (evo) alignment of the estimated positions to the ground truth's.

    On a straight path (rank-deficient) the estimate is aligned at its first associated pose,
    scaled by the ratio of the path lengths, as :mod:`motslam.eval` does. Raises
    ``ValueError`` when fewer than 2 poses are associated.
    """
    est = np.asarray(est_T_wc, dtype=np.float64)
    gt = np.asarray(gt_T_wc, dtype=np.float64)
    ie, ig = associate(est_times, gt_times)
    if ie.size < 2:
        raise ValueError(f"align: need 2 or more poses associated by time, got {ie.size}")
    x, y = est[ie, :3, 3], gt[ig, :3, 3]
    try:
        R, t, s = umeyama_alignment(x.T, y.T, with_scale)
        return Alignment(np.asarray(R), np.asarray(t).reshape(3), float(s), ie, ig, "umeyama")
    except GeometryException:
        pass
    len_e = float(np.sum(np.linalg.norm(np.diff(x, axis=0), axis=1)))
    len_g = float(np.sum(np.linalg.norm(np.diff(y, axis=0), axis=1)))
    s = len_g / len_e if with_scale and len_e > 0 else 1.0
    R = gt[ig[0], :3, :3] @ est[ie[0], :3, :3].T
    t = y[0] - s * R @ x[0]
    return Alignment(R, t, s, ie, ig, "origin")
