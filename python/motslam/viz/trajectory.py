"""The camera trajectory against the ground truth, coloured by the APE of each pose (as
``evo_ape --plot`` draws it), seen from above (x right, z forward: the camera's ground plane)."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from motslam.viz.align import align_sim3  # noqa: E402


def ape_per_pose(
    est_times: npt.ArrayLike,
    est_T_wc: npt.ArrayLike,
    gt_times: npt.ArrayLike,
    gt_T_wc: npt.ArrayLike,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``(aligned estimated positions (K, 3), their ground truth (K, 3), APE (K,) metres)``
    of the poses associated by time, after a Sim(3) alignment."""
    a = align_sim3(est_times, est_T_wc, gt_times, gt_T_wc)
    est = a.points(np.asarray(est_T_wc)[a.est_index, :3, 3])
    gt = np.asarray(gt_T_wc, dtype=np.float64)[a.gt_index, :3, 3]
    return est, gt, np.linalg.norm(est - gt, axis=1)


def plot_trajectory(
    out_path: str | os.PathLike[str],
    est_times: npt.ArrayLike,
    est_T_wc: npt.ArrayLike,
    gt_times: npt.ArrayLike | None = None,
    gt_T_wc: npt.ArrayLike | None = None,
    title: str = "camera trajectory",
) -> Path:
    """Write a PNG: left, the path seen from above (the estimate coloured by APE over the
    dashed ground truth, start marked); right, the APE over time. Without ground truth, the
    estimate alone in its own world. Returns the path."""
    out = Path(out_path)
    est_t = np.asarray(est_times, dtype=np.float64)
    est = np.asarray(est_T_wc, dtype=np.float64)
    have_gt = gt_T_wc is not None and gt_times is not None
    fig, axes = plt.subplots(1, 2 if have_gt else 1, figsize=(12 if have_gt else 6.5, 5.2))
    ax = axes[0] if have_gt else axes
    if have_gt:
        assert gt_times is not None and gt_T_wc is not None
        p_est, p_gt, err = ape_per_pose(est_t, est, gt_times, gt_T_wc)
        t_err = est_t[align_sim3(est_t, est, gt_times, gt_T_wc).est_index]
        ax.plot(p_gt[:, 0], p_gt[:, 2], "--", color="k", lw=0.9, label="ground truth", zorder=3)
        segs = np.stack([p_est[:-1, [0, 2]], p_est[1:, [0, 2]]], axis=1)
        lc = LineCollection(list(segs), cmap="jet", linewidths=2.5)
        lc.set_array(0.5 * (err[:-1] + err[1:]))
        lc.set_clim(float(err.min()), float(max(err.max(), err.min() + 1e-9)))
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, label="APE (m)")
        ax.plot(p_est[0, 0], p_est[0, 2], "ko", ms=5, label="start")
        rmse = float(np.sqrt(np.mean(err**2)))
        ax.set_title(f"{title}: Sim(3)-aligned, APE RMSE {rmse:.3f} m")
        ax2 = axes[1]
        ax2.plot(t_err - t_err[0], err, color="tab:blue", lw=1.2)
        ax2.axhline(rmse, color="tab:red", ls="--", lw=1, label=f"RMSE {rmse:.3f} m")
        ax2.axhline(
            float(np.median(err)),
            color="tab:green",
            ls=":",
            lw=1,
            label=f"median {np.median(err):.3f} m",
        )
        ax2.set_xlabel("time (s)")
        ax2.set_ylabel("APE (m)")
        ax2.set_title("APE per pose")
        ax2.legend(loc="upper left")
        ax2.grid(alpha=0.3)
    else:
        p_est = est[:, :3, 3]
        ax.plot(p_est[:, 0], p_est[:, 2], color="tab:blue", lw=2, label="estimate")
        ax.plot(p_est[0, 0], p_est[0, 2], "ko", ms=5, label="start")
        ax.set_title(f"{title} (no ground truth)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m, forward)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
