"""Plain-text tables of evaluation metrics, laid out as the paper prints them.

Camera: APE (translation RMSE, m), R.RPE (rotation RMSE per frame, rad; degrees beside it) and
T.RPE (translation RMSE per frame, m), for Sim(3) and SE(3) alignment. Objects: AP_bv and AP_3D
(%) Easy / Moderate / Hard; the paper's CLEAR MOT (motmetrics) MOTP (mean IoU) and MOTA in 2D
and 3D, with ID switches, FP and FN. Then the 3D MOT field's figures, in percent as the field
prints them: KITTI-rules MOT counted as AB3DMOT's evaluator counts it, AB3DMOT's score sweep
(sAMOTA, AMOTA, AMOTP) and TrackEval's HOTA.
"""

from __future__ import annotations

import math
from typing import Any


def _f(value: Any, digits: int = 4) -> str:
    if value is None:
        return "-"
    v = float(value)
    if not math.isfinite(v):
        return "-"
    return f"{v:.{digits}f}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    line = "  ".join(
        h.ljust(w) if i == 0 else h.rjust(w)
        for i, (h, w) in enumerate(zip(header, widths, strict=True))
    )
    out = [line, "-" * len(line)]
    for r in rows:
        out.append(
            "  ".join(
                c.ljust(w) if i == 0 else c.rjust(w)
                for i, (c, w) in enumerate(zip(r, widths, strict=True))
            )
        )
    return out


def _camera(traj: dict[str, Any]) -> list[str]:
    lines = [
        f"Camera trajectory (evo): {traj['num_matched']} of {traj['num_est']} estimated poses "
        f"matched to {traj['num_gt']} ground-truth poses, path {_f(traj['path_length_m'], 1)} m",
    ]
    header = [
        "alignment",
        "APE (m)",
        "APE %path",
        "R.RPE (rad)",
        "R.RPE (deg)",
        "T.RPE (m)",
        "scale",
    ]
    rows = []
    for key, name in (("sim3", "Sim(3)"), ("se3", "SE(3)")):
        a = traj[key]
        rows.append(
            [
                name,
                _f(a["ape_m"]["rmse"]),
                _f(a["ape_rmse_percent"], 2),
                _f(a["rpe"]["rot_rad"]["rmse"]),
                _f(a["rpe"]["rot_deg"]["rmse"]),
                _f(a["rpe"]["trans_m"]["rmse"]),
                _f(a["scale"]),
            ]
        )
    lines += _table(header, rows)
    lines.append("(APE: translation RMSE; RPE: RMSE over consecutive frames, delta 1)")
    return lines


def _detection(det: dict[str, Any]) -> list[str]:
    header = ["class", "AP_bv E", "AP_bv M", "AP_bv H", "AP_3D E", "AP_3D M", "AP_3D H"]
    rows = []
    thr = None
    sampling = "devkit"
    for cls, per in det.items():
        row = [cls]
        for metric in ("bev", "3d"):
            ap = per.get(metric)
            thr = ap["iou_threshold"] if ap else thr
            sampling = ap["sampling"] if ap else sampling
            row += [_f(ap[level], 2) if ap else "-" for level in ("easy", "moderate", "hard")]
        rows.append(row)
    title = (
        f"Object detection AP|R40 (%), KITTI rules, IoU {_f(thr, 2)}, {sampling} recall sampling"
    )
    return [title, *_table(header, rows)]


def _tracking(trk: dict[str, Any]) -> list[str]:
    header = [
        "class",
        "MOTP 2D",
        "MOTA 2D",
        "MOTP 3D",
        "MOTA 3D",
        "IDSW 2D",
        "IDSW 3D",
        "FP 2D",
        "FN 2D",
        "FP 3D",
        "FN 3D",
    ]
    rows = []
    for cls, per in trk.items():
        m2, m3 = per.get("2d"), per.get("3d")
        rows.append(
            [
                cls,
                _f(m2["motp_iou"]) if m2 else "-",
                _f(m2["mota"]) if m2 else "-",
                _f(m3["motp_iou"]) if m3 else "-",
                _f(m3["mota"]) if m3 else "-",
                str(m2["id_switches"]) if m2 else "-",
                str(m3["id_switches"]) if m3 else "-",
                str(m2["fp"]) if m2 else "-",
                str(m2["fn"]) if m2 else "-",
                str(m3["fp"]) if m3 else "-",
                str(m3["fn"]) if m3 else "-",
            ]
        )
    return [
        "CLEAR MOT, the paper's (motmetrics; 2D IoU >= 0.5, 3D IoU >= 0.25; MOTP = mean IoU "
        "of matches)",
        *_table(header, rows),
    ]


def _pct(value: Any) -> str:
    return "-" if value is None else _f(100.0 * float(value), 2)


def _kitti_mot(per_class: dict[str, Any]) -> list[str]:
    header = ["class", "mode", "MOTA", "MOTP", "TP", "FP", "FN", "IDS", "FRAG", "GT", "MT", "ML"]
    rows = []
    for cls, per in per_class.items():
        for mode in ("3d", "2d"):
            if mode not in per:
                continue
            m = per[mode]["overall"]
            rows.append(
                [
                    cls,
                    f"{mode.upper()} {per[mode]['iou_threshold']:g}",
                    _pct(m["mota"]),
                    _pct(m["motp"]),
                    *(str(m[k]) for k in ("tp", "fp", "fn", "id_switches", "fragmentations")),
                    str(m["num_gt"]),
                    _pct(m["mostly_tracked"]),
                    _pct(m["mostly_lost"]),
                ]
            )
    return [
        "KITTI MOT, official rules counted as AB3DMOT's evaluator (%; MOTP = mean IoU of all "
        "matches; TP includes matches on ignored objects, GT = objects after the ignore rules)",
        *_table(header, rows),
    ]


def _sweep(per_class: dict[str, Any]) -> list[str]:
    header = ["class", "sAMOTA", "AMOTA", "AMOTP", "best MOTA", "at score", "cut MOTA", "cut"]
    rows = []
    for cls, sw in per_class.items():
        best, fixed = sw["best"], sw.get("fixed")
        rows.append(
            [
                cls,
                _pct(sw["samota"]),
                _pct(sw["amota"]),
                _pct(sw["amotp"]),
                _pct(best["mota"]),
                "all" if best["threshold"] is None else _f(best["threshold"]),
                _pct(fixed["mota"]) if fixed else "-",
                _f(fixed["threshold"]) if fixed else "-",
            ]
        )
    n = next(iter(per_class.values()))["recall_points"]
    return [
        f"Score sweep, AB3DMOT's (%; 3D IoU 0.25, track mean scores at {n} recall points; best "
        "over those thresholds, cut = the fixed score cut)",
        *_table(header, rows),
    ]


def _hota(per_class: dict[str, Any]) -> list[str]:
    keys = ("hota", "deta", "assa", "detre", "detpr", "assre", "asspr", "loca", "idf1")
    names = ("HOTA", "DetA", "AssA", "DetRe", "DetPr", "AssRe", "AssPr", "LocA", "IDF1")
    rows = [[cls, *(_pct(h["overall"][k]) for k in keys)] for cls, h in per_class.items()]
    return [
        "HOTA, TrackEval's KITTI 2D evaluation (%; means over IoU 0.05 ... 0.95)",
        *_table(["class", *names], rows),
    ]


def _per_sequence(cls: str, per: dict[str, Any], hota: dict[str, Any] | None) -> list[str]:
    header = ["sequence", "MOTA 3D", "MOTP 3D", "FP 3D", "FN 3D", "IDS 3D", "GT", "MOTA 2D"]
    header += ["HOTA"] if hota else []
    rows = []
    for name, m2 in per["2d"]["sequences"].items():
        m3 = per["3d"]["sequences"][name] if "3d" in per else None
        row = [name]
        row += [_pct(m3["mota"]), _pct(m3["motp"])] if m3 else ["-", "-"]
        row += [str(m3[k]) for k in ("fp", "fn", "id_switches")] if m3 else ["-"] * 3
        row += [str(m2["num_gt"]), _pct(m2["mota"])]
        row += [_pct(hota["sequences"][name]["hota"])] if hota else []
        rows.append(row)
    return [f"{cls} per sequence (KITTI MOT as above; HOTA by TrackEval)", *_table(header, rows)]


def _blocks(metrics: dict[str, Any]) -> list[list[str]]:
    """The field's tables (KITTI MOT, score sweep, HOTA) of a metrics dict."""
    blocks = []
    if metrics.get("kitti_mot"):
        blocks.append(_kitti_mot(metrics["kitti_mot"]))
    if metrics.get("score_sweep"):
        blocks.append(_sweep(metrics["score_sweep"]))
    if metrics.get("hota"):
        blocks.append(_hota(metrics["hota"]))
    return blocks


def _join(blocks: list[list[str]], notes: list[str]) -> str:
    if notes:
        blocks.append(["Notes:", *(f"- {n}" for n in notes)])
    if not blocks:
        return "no metrics\n"
    return "\n\n".join("\n".join(b) for b in blocks) + "\n"


def format_benchmark(res: dict[str, Any]) -> str:
    """Format :func:`motslam.eval.benchmark.evaluate_tracks_folder`'s dict: the overall tables,
    then each class per sequence."""
    blocks = [
        [
            f"{res['tracks_dir']} against {res['labels_dir']}: {len(res['sequences'])} "
            f"sequences ({', '.join(res['sequences'])})"
        ],
        *_blocks(res),
    ]
    for cls, per in res.get("kitti_mot", {}).items():
        if "sequences" in per["2d"]:
            blocks.append(_per_sequence(cls, per, res.get("hota", {}).get(cls)))
    return _join(blocks, res.get("notes") or [])


def format_metrics(metrics: dict[str, Any]) -> str:
    """Format the dict of :func:`motslam.eval.evaluate_results` as text tables.

    Sections without data (``None`` or empty) are left out; ``notes`` are listed at the end.
    """
    blocks: list[list[str]] = []
    if metrics.get("trajectory"):
        blocks.append(_camera(metrics["trajectory"]))
    if metrics.get("detection"):
        blocks.append(_detection(metrics["detection"]))
    if metrics.get("tracking"):
        blocks.append(_tracking(metrics["tracking"]))
    blocks += _blocks(metrics)
    return _join(blocks, metrics.get("notes") or [])
