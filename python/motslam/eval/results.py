"""Score a ``motslam run`` result folder against a sequence folder (docs/design.md sections 4, 5).

Reads from the result folder ``trajectory.txt`` (TUM, ``T_wc``) and ``tracks.txt`` (KITTI
tracking format with score, camera frame of each frame), and from the sequence folder
``poses.txt`` (``T_wc``), ``times.txt`` (or frame index x 0.1 s when absent) and
``label_02.txt``. Whatever is missing is skipped, with a line in ``metrics["notes"]``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from motslam.data import read_kitti_poses, read_times, read_tracking_labels, read_tum_trajectory
from motslam.eval.benchmark import MOTSLAM_SCORE_CUT, benchmark_tracks
from motslam.eval.detection import kitti_ap
from motslam.eval.tracking import DEFAULT_IOU, clear_mot
from motslam.eval.trajectory import evaluate_trajectory

#: Classes evaluated by default (those of the paper's object tables and KITTI tracking).
DEFAULT_CLASSES = ("Car", "Pedestrian")
#: Frame period used when a sequence has no ``times.txt`` (docs/design.md section 4).
DEFAULT_FRAME_PERIOD_S = 0.1


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (np.floating, float)):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, Path):
        return str(value)
    return value


def write_metrics_json(path: str | Path, metrics: dict[str, Any]) -> Path:
    """Write metrics as strict JSON (NaN and infinities become ``null``)."""
    out = Path(path)
    out.write_text(json.dumps(_json_safe(metrics), indent=2, sort_keys=False) + "\n")
    return out


def _trajectory_metrics(result: Path, seq: Path, notes: list[str]) -> dict[str, Any] | None:
    est_path, gt_path = result / "trajectory.txt", seq / "poses.txt"
    if not est_path.is_file():
        notes.append(f"trajectory skipped: no {est_path}")
        return None
    if not gt_path.is_file():
        notes.append(f"trajectory skipped: no ground truth {gt_path}")
        return None
    est_times, est_poses = read_tum_trajectory(est_path)
    gt_poses = read_kitti_poses(gt_path)
    times_path = seq / "times.txt"
    if times_path.is_file():
        gt_times = read_times(times_path)
        if len(gt_times) != len(gt_poses):
            notes.append(
                f"trajectory skipped: {times_path} has {len(gt_times)} lines, "
                f"{gt_path} {len(gt_poses)}"
            )
            return None
    else:
        gt_times = np.arange(len(gt_poses), dtype=np.float64) * DEFAULT_FRAME_PERIOD_S
        notes.append(f"no {times_path}: ground-truth times are frame index x 0.1 s")
    try:
        return evaluate_trajectory(est_times, est_poses, gt_times, gt_poses)
    except ValueError as exc:
        notes.append(f"trajectory skipped: {exc}")
        return None


def evaluate_results(
    result_dir: str | Path,
    seq_dir: str | Path,
    classes: Sequence[str] = DEFAULT_CLASSES,
    write: bool = True,
    ap_sampling: str = "devkit",
    score_cut: float | None = MOTSLAM_SCORE_CUT,
) -> dict[str, Any]:
    """All metrics of one run: camera trajectory, CLEAR MOT, KITTI AP and the 3D MOT field's
    figures (:func:`motslam.eval.benchmark.benchmark_tracks`).

    Args:
        result_dir: a ``motslam run`` output folder (``trajectory.txt``, ``tracks.txt``).
        seq_dir: the sequence folder with the ground truth.
        classes: KITTI classes evaluated for tracking and detection; a class absent from both
            the ground truth and the tracks is skipped with a note.
        write: write ``metrics.json`` into ``result_dir``.
        ap_sampling: ``"devkit"`` or ``"exact"`` recall sampling of :func:`kitti_ap`; a note
            warns when a level has fewer than 40 ground-truth boxes, where the devkit's
            sampling under-reports.
        score_cut: the fixed track-score threshold of the score sweep (None: none).

    Returns:
        ``{"result_dir", "seq_dir", "trajectory": evaluate_trajectory(...) or None,
        "tracking": {class: {"2d": clear_mot(...), "3d": clear_mot(...)}},
        "detection": {class: {"bev": kitti_ap(...), "3d": ..., "2d": ...}},
        "kitti_mot", "score_sweep", "hota": as benchmark_tracks(...) gives them (overall
        figures), "notes": [...]}``. ``tracking`` is the paper's CLEAR MOT (motmetrics),
        ``kitti_mot`` the same rules counted as AB3DMOT's evaluator counts them.
        Detection uses IoU 0.25 for ``bev`` and ``3d`` and 0.5 for ``2d``; tracking 0.5 in 2D
        and 0.25 in 3D. 3D metrics (``3d`` tracking, ``bev`` and ``3d`` AP) score the rows
        of ``tracks.txt`` that give a 3D box (KITTI's -1 dimensions mark a 2D-only row, e.g. an
        object without a 3D state in that frame); 2D metrics score every row. In the written
        file NaN values are ``null``.
    """
    result, seq = Path(result_dir), Path(seq_dir)
    if not result.is_dir():
        raise ValueError(f"result_dir must be an existing folder, got {result}")
    if not seq.is_dir():
        raise ValueError(f"seq_dir must be an existing folder, got {seq}")
    notes: list[str] = []
    metrics: dict[str, Any] = {
        "result_dir": str(result),
        "seq_dir": str(seq),
        "trajectory": _trajectory_metrics(result, seq, notes),
        "tracking": {},
        "detection": {},
        "kitti_mot": {},
        "score_sweep": {},
        "hota": {},
        "notes": notes,
    }
    tracks_path, labels_path = result / "tracks.txt", seq / "label_02.txt"
    if not tracks_path.is_file():
        notes.append(f"objects skipped: no {tracks_path}")
    elif not labels_path.is_file():
        notes.append(f"objects skipped: no ground truth {labels_path}")
    else:
        hyp = read_tracking_labels(tracks_path)
        gt = read_tracking_labels(labels_path)
        has_scores = len(hyp) > 0 and bool(np.all(np.isfinite(hyp.score)))
        if not has_scores:
            notes.append(f"detection AP skipped: {tracks_path} has no score on some row")
        # Tracks without 3D states (KITTI's -1 dimensions) are scored in 2D only.
        with_3d = bool(np.any(hyp.has_box3d))
        if not with_3d:
            notes.append(f"3D metrics skipped: {tracks_path} has no 3D boxes")
        # A row without a 3D box (an object without a 3D state) makes no 3D claim: 3D
        # metrics score the rows that give one, 2D metrics every row.
        hyp3 = hyp.select(hyp.has_box3d)
        modes = {m: t for m, t in DEFAULT_IOU.items() if with_3d or m == "2d"}
        ap_metrics = ("bev", "3d", "2d") if with_3d else ("2d",)
        for cls in classes:
            if not (np.any(gt.type == cls) or np.any(hyp.type == cls)):
                notes.append(f"{cls}: neither ground truth nor tracks, skipped")
                continue
            metrics["tracking"][cls] = {
                mode: clear_mot(
                    gt, hyp if mode == "2d" else hyp3, mode=mode, iou_threshold=thr, class_name=cls
                )
                for mode, thr in modes.items()
            }
            if has_scores:
                per = {
                    metric: kitti_ap(
                        gt,
                        hyp if metric == "2d" else hyp3,
                        cls,
                        metric=metric,
                        sampling=ap_sampling,
                    )
                    for metric in ap_metrics
                }
                metrics["detection"][cls] = per
                few = [k for k, v in per[ap_metrics[0]]["num_gt"].items() if 0 < v < 40]
                if few and ap_sampling == "devkit":
                    notes.append(
                        f"{cls}: fewer than 40 ground-truth boxes for {', '.join(few)}; the "
                        "devkit's AP sampling under-reports there (ap_sampling='exact' does not)"
                    )
        present = [c for c in classes if np.any(gt.type == c) or np.any(hyp.type == c)]
        field = benchmark_tracks(
            {"seq": (gt, hyp)}, present, score_cut=score_cut, per_sequence=False
        )
        notes += field.pop("notes")
        metrics.update(field)
    if write:
        write_metrics_json(result / "metrics.json", metrics)
    return metrics
