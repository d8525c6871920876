"""Fit the oracle's error levels to the real detector outputs of ``kitti_tracking_train``.

Run as::

    python -m motslam.frontends.fit_noise --kitti-root /work/shared/data/kitti_tracking_train

It prints the fitted figures (the defaults of :mod:`motslam.frontends.noise` quote them):

* RRC 2D car detections (score >= 0.9) against label_02 Car/Van, sequences 0000-0010, matched
  per frame by the Hungarian algorithm on IoU (>= 0.5): recall by height / truncation /
  occlusion bucket, false-positive rate, IoU, box-edge errors as fractions of the box height,
  their lag-1 autocorrelation over each track's consecutive frames, miss runs, scores.
* FCOS3D monocular 3D boxes against label_02 on sequence 0002, matched by viewing direction:
  the column conventions tried (bottom vs centre, yaw offsets, dims orders), depth ratio by
  range, direction error in pixels, yaw error, dims ratios.
"""

from __future__ import annotations

import argparse
import math
from collections import defaultdict
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter

from motslam.data import (
    read_fcos3d_detections,
    read_rrc_detections,
    read_tracking_labels,
)
from motslam.frontends.boxes import box_iou, match_boxes
from motslam.frontends.noise import OracleNoise, make_track_noise, miss_runs
from motslam.geometry import wrap_angle

FloatArray = npt.NDArray[np.float64]

#: Label types an RRC "Car" detection may match.
CAR_TYPES = ("Car", "Van")


def lag1_per_track(
    keys: SequenceABC[tuple[int, int]],
    frames: npt.NDArray[np.int64],
    values: FloatArray,
    min_frames: int = 10,
) -> FloatArray:
    """Lag-1 autocorrelation of ``values`` within each track (pairs of consecutive frames)."""
    groups: dict[tuple[int, int], list[int]] = defaultdict(list)
    for i, key in enumerate(keys):
        groups[key].append(i)
    out = []
    for index in groups.values():
        ix = np.array(sorted(index, key=lambda i: frames[i]))
        if ix.size < min_frames:
            continue
        v = values[ix] - values[ix].mean()
        pairs = np.flatnonzero(np.diff(frames[ix]) == 1)
        den = float((v * v).sum())
        if pairs.size < 5 or den <= 0:
            continue
        out.append(float((v[pairs] * v[pairs + 1]).sum() / den))
    return np.asarray(out)


def fit_ar1_rho(
    keys: SequenceABC[tuple[int, int]],
    frames: npt.NDArray[np.int64],
    target: float,
    repeats: int = 4,
    seed: int = 0,
) -> float:
    """The AR(1) rho whose :func:`lag1_per_track` median, on the same tracks' frame sets, is
    ``target`` (the per-track estimate is biased low on short tracks; this undoes it)."""
    rng = np.random.default_rng(seed)
    groups: dict[tuple[int, int], list[int]] = defaultdict(list)
    for i, key in enumerate(keys):
        groups[key].append(i)
    best, best_err = 0.0, float("inf")
    for rho in np.arange(0.30, 0.80, 0.01):
        medians = []
        for _ in range(repeats):
            values = np.zeros(len(frames))
            for index in groups.values():
                ix = np.asarray(index)
                f0 = int(frames[ix].min())
                span = int(frames[ix].max()) - f0 + 1
                innovations = rng.standard_normal(span)
                innovations[1:] *= math.sqrt(1.0 - rho * rho)
                series = lfilter([1.0], [1.0, -rho], innovations)
                values[ix] = series[frames[ix] - f0]
            medians.append(float(np.median(lag1_per_track(keys, frames, values))))
        err = abs(float(np.mean(medians)) - target)
        if err < best_err:
            best, best_err = float(rho), err
    return best


def robust_sd(x: FloatArray, axis: int | None = None) -> FloatArray:
    """1.4826 * median absolute deviation."""
    med = np.median(x, axis=axis, keepdims=True)
    return np.asarray(1.4826 * np.median(np.abs(x - med), axis=axis), dtype=np.float64)


def fit_geometric_mixture(
    runs: npt.NDArray[np.int64], iterations: int = 500
) -> tuple[float, float, float]:
    """EM fit of two geometric run-length laws: ``(share of short, short mean, long mean)``."""
    L = runs.astype(np.float64)
    share, m1, m2 = 0.6, 1.5, max(float(L.mean()) * 2.0, 3.0)
    for _ in range(iterations):
        p1 = share * (1 / m1) * (1 - 1 / m1) ** (L - 1)
        p2 = (1 - share) * (1 / m2) * (1 - 1 / m2) ** (L - 1)
        r = p1 / (p1 + p2)
        share = float(r.mean())
        m1 = max(float((r * L).sum() / r.sum()), 1.0 + 1e-6)
        m2 = max(float(((1 - r) * L).sum() / (1 - r).sum()), 1.0 + 1e-6)
    return share, m1, m2


def scale_mixture_sd(ratio: float, seed: int = 0) -> float:
    """Per-track log-scale sd tau making (sd / robust sd) of a Gaussian scale mixture = ratio."""
    rng = np.random.default_rng(seed)
    n = rng.standard_normal(200000)
    g = rng.standard_normal(200000)
    best, best_err = 0.0, float("inf")
    for tau in np.linspace(0.0, 1.2, 121):
        x = np.exp(tau * n - tau * tau) * g
        err = abs(float(x.std() / robust_sd(x)) - ratio)
        if err < best_err:
            best, best_err = float(tau), err
    return best


@dataclass
class _Match:
    seq: int
    frame: int
    track: int
    gt: FloatArray
    det: FloatArray
    score: float
    iou: float
    truncated: float
    occluded: int


def fit_rrc(root: Path, sequences: SequenceABC[int]) -> dict[str, float]:
    """RRC Car (score >= 0.9) vs label_02 Car/Van: the figures of Box2D/Miss/FP/ScoreNoise."""
    matches: list[_Match] = []
    status: list[tuple[int, int, int, float, int, float, bool]] = []
    fp_boxes: list[FloatArray] = []
    fp_scores: list[float] = []
    n_frames = 0
    n_dets = 0
    n_misses = 0
    n_low = 0
    image_height = 375.0
    for s in sequences:
        labels = read_tracking_labels(root / "label_02" / f"{s:04d}.txt")
        dets = read_rrc_detections(root / "rrc_2d_dets" / "Car" / f"{s:04d}.txt", "Car")
        cars = labels.select(np.isin(labels.type, CAR_TYPES))
        frames = int(labels.frame.max()) + 1
        n_frames += frames
        for f in range(frames):
            g = cars.for_frame(f)
            d = dets.for_frame(f)
            hi = d.select(d.score >= 0.9)
            lo = d.select(d.score < 0.9)
            n_dets += len(hi)
            pairs = match_boxes(g.bbox, hi.bbox)
            matched_gt = {p[0] for p in pairs}
            matched_det = {p[1] for p in pairs}
            for gi, di, iou in pairs:
                matches.append(
                    _Match(
                        s,
                        f,
                        int(g.track_id[gi]),
                        g.bbox[gi],
                        hi.bbox[di],
                        float(hi.score[di]),
                        iou,
                        float(g.truncated[gi]),
                        int(g.occluded[gi]),
                    )
                )
            for gi in range(len(g)):
                h = float(g.bbox[gi, 3] - g.bbox[gi, 1])
                status.append(
                    (
                        s,
                        f,
                        int(g.track_id[gi]),
                        float(g.truncated[gi]),
                        int(g.occluded[gi]),
                        h,
                        gi in matched_gt,
                    )
                )
            for di in range(len(hi)):
                if di not in matched_det:
                    fp_boxes.append(hi.bbox[di])
                    fp_scores.append(float(hi.score[di]))
            missed = np.array([gi not in matched_gt for gi in range(len(g))], dtype=bool)
            n_misses += int(missed.sum())
            if missed.any() and len(lo):
                overlap = box_iou(g.bbox[missed], lo.bbox)
                n_low += int((overlap.max(axis=1) >= 0.5).sum())
    out: dict[str, float] = {}
    st = np.array([(t, o, h, m) for _, _, _, t, o, h, m in status], dtype=np.float64)
    t, o, h, m = st.T
    buckets = {
        "recall_visible": (t == 0) & (o == 0) & (h >= 25),
        "recall_visible_small": (t == 0) & (o == 0) & (h < 25),
        "recall_partly_occluded": (t == 0) & (o == 1) & (h >= 25),
        "recall_partly_occluded_small": (t == 0) & (o == 1) & (h < 25),
        "recall_largely_occluded": (t == 0) & (o >= 2),
        "recall_truncated": t == 1,
        "recall_heavily_truncated": t >= 2,
        "recall_source_md_truncated_or_occluded": (t > 0) | (o >= 2),
    }
    for name, sel in buckets.items():
        out[name] = float(m[sel].mean())
        out[name.replace("recall_", "count_")] = float(sel.sum())
    out["false_positives"] = float(len(fp_boxes))
    out["detections"] = float(n_dets)
    out["false_positive_share"] = len(fp_boxes) / max(n_dets, 1)
    out["false_positive_rate_per_frame"] = len(fp_boxes) / max(n_frames, 1)
    out["low_score_share_of_misses"] = n_low / max(n_misses, 1)
    fb = np.asarray(fp_boxes).reshape(-1, 4)
    fh = fb[:, 3] - fb[:, 1]
    out["fp_height_median_px"] = float(np.median(fh))
    out["fp_height_log_sd"] = float(robust_sd(np.log(fh)))
    out["fp_aspect_median"] = float(np.median((fb[:, 2] - fb[:, 0]) / fh))
    out["fp_aspect_log_sd"] = float(robust_sd(np.log((fb[:, 2] - fb[:, 0]) / fh)))
    out["fp_bottom_mean"] = float(np.median(fb[:, 3]) / image_height)
    out["fp_bottom_sd"] = float(robust_sd(fb[:, 3]) / image_height)

    def u_of(scores: FloatArray) -> FloatArray:
        return np.asarray(-np.log10(np.clip(1.0 - scores, 1e-6, None)))

    u_true = u_of(np.array([mm.score for mm in matches]))
    u_false = u_of(np.asarray(fp_scores))
    out["true_u_mean"], out["true_u_sd"] = float(u_true.mean()), float(u_true.std())
    out["false_u_mean"], out["false_u_sd"] = float(u_false.mean()), float(u_false.std())

    gt = np.stack([mm.gt for mm in matches])
    det = np.stack([mm.det for mm in matches])
    height = gt[:, 3] - gt[:, 1]
    err = (det - gt) / height[:, None]
    clean = np.array([mm.truncated == 0 and mm.occluded == 0 for mm in matches])
    out["matches"] = float(len(matches))
    out["mean_iou"] = float(np.mean([mm.iou for mm in matches]))
    for k, edge in enumerate(("x1", "y1", "x2", "y2")):
        out[f"edge_{edge}_median_abs"] = float(np.median(np.abs(err[clean, k])))
        out[f"edge_{edge}_bias"] = float(np.median(err[clean, k]))
        out[f"edge_{edge}_sd"] = float(err[clean, k].std())
        out[f"edge_{edge}_robust_sd"] = float(robust_sd(err[clean, k]))
        out[f"edge_{edge}_sd_all"] = float(err[:, k].std())
    out["vertical_corr"] = float(np.corrcoef(err[clean, 1], err[clean, 3])[0, 1])
    ratio = float(np.mean(err[clean].std(axis=0) / robust_sd(err[clean], axis=0)))
    out["sd_over_robust_sd"] = ratio
    out["track_scale_sd"] = scale_mixture_sd(ratio)
    out["occluded_scale"] = float(
        np.mean(robust_sd(err[~clean], axis=0) / robust_sd(err[clean], axis=0))
    )
    keys = [(mm.seq, mm.track) for mm in matches]
    frames_m = np.array([mm.frame for mm in matches], dtype=np.int64)
    cx = 0.5 * (err[:, 0] + err[:, 2])
    lag = lag1_per_track(keys, frames_m, cx)
    out["lag1_centre_x_median"] = float(np.median(lag))
    out["lag1_tracks"] = float(lag.size)
    out["rho_fitted_to_lag1_median"] = fit_ar1_rho(keys, frames_m, float(np.median(lag)))
    for k, edge in enumerate(("x1", "y1", "x2", "y2")):
        out[f"lag1_{edge}_median"] = float(np.median(lag1_per_track(keys, frames_m, err[:, k])))

    # miss runs over untruncated, unoccluded or partly occluded frames of each track
    tracks: dict[tuple[int, int], list[tuple[int, bool, bool]]] = defaultdict(list)
    for s, f, tid, tt, oo, _, matched in status:
        tracks[(s, tid)].append((f, tt == 0 and oo <= 1, not matched))
    runs: list[int] = []
    for rows in tracks.values():
        rows.sort()
        flags: list[bool] = []
        for _, eligible, miss in rows:
            if not eligible:
                runs.extend(miss_runs(np.array(flags, dtype=bool)).tolist())
                flags = []
                continue
            flags.append(miss)
        runs.extend(miss_runs(np.array(flags, dtype=bool)).tolist())
    r = np.asarray(runs, dtype=np.int64)
    out["miss_runs"] = float(r.size)
    out["miss_run_mean"] = float(r.mean())
    out["miss_run_median"] = float(np.median(r))
    out["missed_frames_in_runs_of_3_or_more"] = float(r[r >= 3].sum() / r.sum())
    share, m1, m2 = fit_geometric_mixture(r)
    out["short_run_share"], out["short_run_mean"], out["long_run_mean"] = share, m1, m2
    return out


def fit_fcos3d(root: Path, seq: int = 2, fx: float = 721.5377) -> dict[str, float]:
    """FCOS3D (nuScenes car class) vs label_02 Car/Van of one sequence, matched by direction.

    Each label's box centre is paired with the car detection whose viewing direction is the
    nearest (within 1.5 degrees): the direction of a monocular detection is its best-known
    part, while its depth may carry a scale error (which this pairing lets us measure).
    """
    labels = read_tracking_labels(root / "label_02" / f"{seq:04d}.txt")
    cars = labels.select(np.isin(labels.type, CAR_TYPES))
    dets = read_fcos3d_detections(root / f"fcos3d_mono3d_dets_{seq:04d}")
    raw = dets.extra["fcos3d_raw"]
    car = dets.extra["fcos3d_class"] == 0
    rows = []
    for f in np.unique(cars.frame):
        g = cars.for_frame(int(f))
        sel = car & (dets.frame == f)
        d = raw[sel]
        if len(d) == 0:
            continue
        for k in range(len(g)):
            h, w, length = g.dims[k]
            x, y, z = g.location[k]
            az_g, el_g = math.atan2(x, z), math.atan2(y - h / 2, z)
            az_d = np.arctan2(d[:, 3], d[:, 5])
            el_d = np.arctan2(d[:, 4] - d[:, 7] / 2, d[:, 5])
            ang = np.hypot(az_d - az_g, el_d - el_g)
            j = int(np.argmin(ang))
            if ang[j] > math.radians(1.5):
                continue
            rows.append((f, g.track_id[k], x, y, z, h, w, length, g.ry[k], *d[j, 2:10]))
    a = np.asarray(rows, dtype=np.float64)
    f, tid, x, y, z, h, w, length, ry, score, bx, by, bz, dx, dy, dz, yaw = a.T
    out: dict[str, float] = {"pairs": float(len(a)), "labels": float(len(cars))}
    ratio = np.log(bz / z)
    out["depth_ratio_median"] = float(np.exp(np.median(ratio)))
    for lo, hi in ((0, 20), (20, 30), (30, 45), (45, 100)):
        sel = (z >= lo) & (z < hi)
        if sel.sum() >= 5:
            out[f"depth_ratio_median_z{lo}_{hi}"] = float(np.exp(np.median(ratio[sel])))
            out[f"depth_log_robust_sd_z{lo}_{hi}"] = float(robust_sd(ratio[sel]))
            out[f"pairs_z{lo}_{hi}"] = float(sel.sum())
    coef = np.polyfit(np.log(z), ratio, 1)
    residual = ratio - np.polyval(coef, np.log(z))
    out["depth_residual_log_robust_sd"] = float(robust_sd(residual))
    keys_all = [(0, int(t)) for t in tid]
    frames_all = f.astype(np.int64)
    out["depth_residual_lag1"] = float(np.median(lag1_per_track(keys_all, frames_all, residual)))
    out["depth_rho_fitted_to_lag1"] = fit_ar1_rho(keys_all, frames_all, out["depth_residual_lag1"])
    # (bx, by, bz): bottom centre or geometric centre? compare y/z directions
    out["by_dir_error_if_bottom"] = float(np.median(by / bz - y / z))
    out["by_dir_error_if_centre"] = float(np.median(by / bz - (y - h / 2) / z))
    direction_px = (bx / bz - x / z) * fx
    out["direction_error_px_median"] = float(np.median(direction_px))
    out["direction_error_px_robust_sd"] = float(robust_sd(direction_px))
    out["lateral_rel_sd"] = float(robust_sd(direction_px) / fx)
    for name, cand in (
        ("yaw", yaw),
        ("minus_yaw", -yaw),
        ("yaw_plus_half_pi", yaw + math.pi / 2),
        ("yaw_minus_half_pi", yaw - math.pi / 2),
        ("minus_yaw_plus_half_pi", -yaw + math.pi / 2),
        ("minus_yaw_minus_half_pi", -yaw - math.pi / 2),
    ):
        out[f"yaw_hypothesis_{name}_median_abs_deg"] = float(
            np.degrees(np.median(np.abs(wrap_angle(cand - ry))))
        )
    dyaw = wrap_angle(yaw - ry)
    out["yaw_flip_share"] = float((np.abs(dyaw) > math.pi / 2).mean())
    for min_score in (0.0, 0.1):
        sel = score >= min_score
        out[f"yaw_median_abs_deg_score_ge_{min_score}"] = float(
            np.degrees(np.median(np.abs(dyaw[sel])))
        )
        out[f"pairs_score_ge_{min_score}"] = float(sel.sum())
    ok = np.abs(dyaw) < math.pi / 2
    keys_ok = [(0, int(t)) for t in tid[ok]]
    frames_ok = f[ok].astype(np.int64)
    out["yaw_lag1"] = float(np.median(lag1_per_track(keys_ok, frames_ok, dyaw[ok])))
    out["yaw_rho_fitted_to_lag1"] = fit_ar1_rho(keys_ok, frames_ok, out["yaw_lag1"])
    for name, (num, den) in {
        "dx_over_l": (dx, length),
        "dy_over_h": (dy, h),
        "dz_over_w": (dz, w),
        "dx_over_w": (dx, w),
        "dz_over_l": (dz, length),
    }.items():
        out[f"dims_{name}_median"] = float(np.median(num / den))
    for name, (num, den) in {"l": (dx, length), "h": (dy, h), "w": (dz, w)}.items():
        out[f"dims_{name}_log_robust_sd"] = float(robust_sd(np.log(num / den)))
    return out


def check_defaults(
    noise: OracleNoise | None = None, tracks: int = 400, frames: int = 60, seed: int = 0
) -> dict[str, float]:
    """The same figures measured on the oracle's own noise (defaults), for comparison.

    ``tracks`` unoccluded tracks of ``frames`` frames at the visible bucket's recall.
    """
    noise = noise if noise is not None else OracleNoise()
    assert noise.misses is not None and noise.boxes2d is not None
    recall = np.full(frames, noise.misses.recall_visible)
    errs, runs, missed = [], [], 0
    keys: list[tuple[int, int]] = []
    frame_list: list[npt.NDArray[np.int64]] = []
    cx_list: list[FloatArray] = []
    for tid in range(tracks):
        tn = make_track_noise(noise, seed, tid, frames, np.arange(frames), recall)
        errs.append(tn.box2d)
        runs.extend(miss_runs(tn.missed).tolist())
        missed += int(tn.missed.sum())
        seen = np.flatnonzero(~tn.missed)  # measured like RRC: on detected frames only
        keys.extend([(0, tid)] * seen.size)
        frame_list.append(seen)
        cx_list.append(0.5 * (tn.box2d[seen, 0] + tn.box2d[seen, 2]))
    lags = lag1_per_track(keys, np.concatenate(frame_list), np.concatenate(cx_list))
    e = np.concatenate(errs)
    r = np.asarray(runs)
    out: dict[str, float] = {"recall": 1.0 - missed / (tracks * frames)}
    for k, edge in enumerate(("x1", "y1", "x2", "y2")):
        out[f"edge_{edge}_median_abs"] = float(np.median(np.abs(e[:, k])))
        out[f"edge_{edge}_sd"] = float(e[:, k].std())
    out["lag1_centre_x_median_detected_frames"] = float(np.median(lags))
    out["miss_runs"] = float(r.size)
    out["miss_run_mean"] = float(r.mean())
    out["miss_run_median"] = float(np.median(r))
    out["missed_frames_in_runs_of_3_or_more"] = float(r[r >= 3].sum() / r.sum())
    return out


def _print(title: str, figures: dict[str, float]) -> None:
    print(f"== {title}")
    for key, value in figures.items():
        print(f"  {key:48s} {value:.4g}")


def main(argv: SequenceABC[str] | None = None) -> int:
    """Command line entry point; prints the fitted figures."""
    parser = argparse.ArgumentParser(
        prog="python -m motslam.frontends.fit_noise", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "--kitti-root",
        type=Path,
        required=True,
        help="folder laid out as shared/data/kitti_tracking_train",
    )
    parser.add_argument("--sequences", default="0-10", help="RRC sequences, 'A-B' (default 0-10)")
    args = parser.parse_args(argv)
    try:
        lo, hi = (int(v) for v in args.sequences.split("-"))
    except ValueError:
        parser.error("--sequences: expected the form A-B, e.g. 0-10")
    root: Path = args.kitti_root
    if not (root / "label_02").is_dir():
        parser.error(f"--kitti-root: {root} has no label_02/ folder")
    _print(
        f"RRC Car (score >= 0.9) vs label_02 Car/Van, sequences {lo:04d}-{hi:04d}",
        fit_rrc(root, range(lo, hi + 1)),
    )
    if (root / "fcos3d_mono3d_dets_0002").is_dir():
        _print(
            "FCOS3D car vs label_02 Car/Van, sequence 0002 (matched by direction)", fit_fcos3d(root)
        )
    _print(
        "The oracle's default noise, same figures (400 visible tracks x 60 frames)",
        check_defaults(),
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
