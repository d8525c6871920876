"""Pictures of a run: trajectory coloured by error, top-down map, per-frame overlays, GIF, and
rerun logging (:mod:`motslam.viz.rerun_log`).

``write_plots(result_dir, out_dir, gt_dir)`` is what ``motslam plot`` does.
"""

from __future__ import annotations

from motslam.viz.overlay import draw_overlay, projected_box_edges, write_gif
from motslam.viz.report import write_plots
from motslam.viz.results import RunData, read_run
from motslam.viz.topdown import plot_topdown
from motslam.viz.trajectory import ape_per_pose, plot_trajectory

__all__ = [
    "RunData",
    "ape_per_pose",
    "draw_overlay",
    "plot_topdown",
    "plot_trajectory",
    "projected_box_edges",
    "read_run",
    "write_gif",
    "write_plots",
]
