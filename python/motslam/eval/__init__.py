"""Evaluation of motslam results (docs/design.md section 5).

* :func:`evaluate_trajectory`: APE / RPE of the camera through evo, Sim(3) and SE(3) aligned.
* :func:`clear_mot`, :func:`clear_mot_sequences`: CLEAR MOT with motmetrics, KITTI rules.
* :func:`kitti_ap`: KITTI AP|R40 (2D, BEV, 3D) for Easy / Moderate / Hard.
* :func:`evaluate_results`: all of them for a result folder, written to ``metrics.json``.
* :func:`format_metrics`: the tables as text.
"""

from __future__ import annotations

from motslam.eval.detection import kitti_ap
from motslam.eval.iou import bev_footprints, ioa_2d, iou_2d, iou_3d, iou_bev
from motslam.eval.report import format_metrics
from motslam.eval.results import evaluate_results, write_metrics_json
from motslam.eval.tracking import clear_mot, clear_mot_sequences
from motslam.eval.trajectory import evaluate_trajectory

__all__ = [
    "bev_footprints",
    "clear_mot",
    "clear_mot_sequences",
    "evaluate_results",
    "evaluate_trajectory",
    "format_metrics",
    "ioa_2d",
    "iou_2d",
    "iou_3d",
    "iou_bev",
    "kitti_ap",
    "write_metrics_json",
]
