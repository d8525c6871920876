"""Evaluation of motslam results (docs/design.md section 5).

* :func:`evaluate_trajectory`: APE / RPE of the camera through evo, Sim(3) and SE(3) aligned;
  :func:`evaluate_system` scores a run's System against its Sequence.
* :func:`clear_mot`, :func:`clear_mot_sequences`: CLEAR MOT with motmetrics, KITTI rules.
* :class:`KittiMot`, :func:`kitti_mot`: the same rules counted as AB3DMOT's evaluator counts
  them, with its score sweep (sAMOTA, AMOTA, AMOTP); :func:`hota_kitti`: TrackEval's HOTA;
  :func:`benchmark_tracks`: all three, as ``motslam eval`` and ``motslam eval-tracks`` report.
* :func:`kitti_ap`: KITTI AP|R40 (2D, BEV, 3D) for Easy / Moderate / Hard.
* :func:`evaluate_results`: all of them for a result folder, written to ``metrics.json``.
* :func:`format_metrics`: the tables as text.
"""

from __future__ import annotations

from motslam.eval.benchmark import benchmark_tracks
from motslam.eval.detection import kitti_ap
from motslam.eval.hota import hota_kitti
from motslam.eval.iou import bev_footprints, ioa_2d, iou_2d, iou_3d, iou_bev
from motslam.eval.kitti_mot import KittiMot, kitti_mot
from motslam.eval.report import format_metrics
from motslam.eval.results import evaluate_results, write_metrics_json
from motslam.eval.tracking import clear_mot, clear_mot_sequences
from motslam.eval.trajectory import evaluate_system, evaluate_trajectory

__all__ = [
    "KittiMot",
    "benchmark_tracks",
    "bev_footprints",
    "clear_mot",
    "clear_mot_sequences",
    "evaluate_results",
    "evaluate_system",
    "evaluate_trajectory",
    "format_metrics",
    "hota_kitti",
    "ioa_2d",
    "iou_2d",
    "iou_3d",
    "iou_bev",
    "kitti_ap",
    "kitti_mot",
    "write_metrics_json",
]
