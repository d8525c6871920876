"""The suite's four task kinds as plain functions, the same in a Ray worker and in-process.

:func:`execute` runs one :class:`~motslam.suite.plan.Task` into the cache: it pins the
threads, logs the execution, stages the output and returns the task's summary (also its
``done.json``). The kinds:

* ``render``: :func:`motslam.sim.generate` into ``seq/``;
* ``run``: :func:`motslam.run.run_loader` into ``out/``, also writing ``detections.txt``, the
  raw input detections scoring >= 0.9 (:class:`motslam.eval.objects.ObjectBoxLog`), in
  ``motslam`` mode;
* ``score``: :func:`motslam.eval.evaluate_results` of the run (``metrics.json``) and the raw
  detections' KITTI AP;
* ``pool``: AP, CLEAR MOT and HOTA of several runs' rows together
  (:func:`motslam.eval.kitti_ap`, :func:`~motslam.eval.clear_mot_sequences`,
  :func:`~motslam.eval.hota_kitti`), as KITTI scores a set.

Summaries hold the figures the report needs (NaN as null) and paths relative to the cache
root, so a cache folder can be moved.
"""

from __future__ import annotations

import math
import os
import re
import socket
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from motslam.suite.cache import Cache
from motslam.suite.plan import Task

#: One thread per task for every library that would start one per core. Ray runs one task
#: per CPU it counts, so a task that also spreads over every core (OpenBLAS, OpenMP, MKL,
#: torch, Mesa's llvmpipe rasteriser, OpenCV) oversubscribes the machine N-fold; the engine
#: and evo are single-threaded at heart (docs/design.md section 3.6), so nothing is lost.
THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "LP_NUM_THREADS": "1",
}


def pin_threads(n: int = 1) -> None:
    """Pin the libraries of this process to ``n`` threads: the environment (for libraries
    loaded from now on), OpenCV's pool and torch's, when torch is loaded."""
    for var in THREAD_ENV:
        os.environ[var] = str(n)
    from motslam import _core

    _core.set_num_threads(n)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(n)


def _safe(value: Any) -> Any:
    """``value`` with NaN and infinities as None (strict JSON)."""
    if isinstance(value, dict):
        return {str(k): _safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_safe(v) for v in value]
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def plain_name(text: str) -> str:
    """``text`` as a plain file name (TrackEval names its files by sequence)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text)


# ----------------------------------------------------------------------------------- render


def render(cache: Cache, task: Task, inputs: dict[str, Any], out: Path, actors: Any) -> dict:
    """Render a scenario or a replay into ``out/seq``."""
    from motslam.sim import generate

    p = task.params
    kwargs: dict[str, Any] = {"seed": p["seed"], "width": p["width"], "height": p["height"]}
    if p["frames"] is not None:
        kwargs["frames"] = p["frames"]
    if p["scenario"] == "replay":
        kwargs.update(kitti_root=p["kitti_root"], kitti_seq=p["kitti_seq"])
    generate(p["scenario"], out / "seq", **kwargs)
    n = len((out / "seq" / "times.txt").read_text().split())
    return {"seq": f"{task.key.split('-', 1)[0]}/{task.key}/seq", "frames": n}


# -------------------------------------------------------------------------------------- run


def _frontend(cache: Cache, task: Task, actors: Any) -> tuple[Any, dict[str, Any]]:
    """The run's front-end and the ``run.json`` entries that say where its frames came from."""
    from motslam.frontends import NeuralFrontend
    from motslam.loaders import load_source
    from motslam.run import describe_source, open_source

    p = task.params
    fe = p["frontend"]
    if "render" in p:
        source: str = os.fspath(cache.path(p["render"]) / "seq")
        kitti_seq, intrinsics, options = None, None, {}
    else:
        source, kitti_seq, intrinsics = p["source"], p["seq"], p["intrinsics"]
        options = dict(p["options"])
    info = describe_source(source, p["seed"], kitti_seq, intrinsics, **options)
    if fe == "neural":
        from motslam.suite.actors import remote_networks

        loader = load_source(source, seq=kitti_seq, intrinsics=intrinsics)
        nets = remote_networks(actors)
        frontend = NeuralFrontend(
            loader, maskrcnn=nets.get("maskrcnn"), dd3d=nets.get("dd3d"), bts=nets.get("bts")
        )
        return frontend, info
    return open_source(source, fe, p["seed"], kitti_seq, intrinsics, **options), info


def run(cache: Cache, task: Task, inputs: dict[str, Any], out: Path, actors: Any) -> dict:
    """Run the system over the sequence into ``out/out``."""
    from motslam.config_file import config_from_dict
    from motslam.data import write_tracking_labels
    from motslam.eval.objects import ObjectBoxLog
    from motslam.run import run_loader

    p = task.params
    frontend, info = _frontend(cache, task, actors)
    log = ObjectBoxLog()

    def on_step(i: int, frame: Any, result: Any, system: Any) -> None:
        log.add(i, frame.detections, getattr(result, "objects", None) or [], result.T_wc)

    end = None if p.get("frames") is None or "render" in p else min(p["frames"], len(frontend))
    result = run_loader(
        frontend,
        out / "out",
        mode=p["mode"],
        end=end,
        config=config_from_dict(p["config"]),
        progress=False,
        evaluate=False,
        on_step=on_step if p["mode"] == "motslam" else None,
        source_info=info,
    )
    if p["mode"] == "motslam":
        write_tracking_labels(out / "out" / "detections.txt", log.detections)
    base = f"{task.key.split('-', 1)[0]}/{task.key}"
    if "render" in p:
        gt: str | None = inputs[p["render"]]["seq"]
    else:  # a recording's ground truth, written beside the run when it has some
        gt = f"{base}/out/ground_truth" if (out / "out" / "ground_truth").is_dir() else None
    return {
        "out": f"{base}/out",
        "gt": gt,
        "frames": len(result.states),
        "tracked": int(len(result.T_wc)),
        "lost": sum(s == "lost" for s in result.states),
        "step_s": float(np.sum(result.step_seconds)),
    }


# ------------------------------------------------------------------------------------ score


def _camera(traj: dict[str, Any] | None) -> dict[str, Any] | None:
    if not traj:
        return None
    return {
        "ape_sim3_m": traj["sim3"]["ape_m"]["rmse"],
        "ape_se3_m": traj["se3"]["ape_m"]["rmse"],
        "ape_sim3_pct": traj["sim3"]["ape_rmse_percent"],
        "ape_se3_pct": traj["se3"]["ape_rmse_percent"],
        "rpe_rot_rad": traj["sim3"]["rpe"]["rot_rad"]["rmse"],
        "rpe_trans_m": traj["sim3"]["rpe"]["trans_m"]["rmse"],
        "num_matched": traj["num_matched"],
        "num_gt": traj["num_gt"],
        "path_m": traj["path_length_m"],
    }


def _levels(ap: dict[str, Any] | None) -> dict[str, Any] | None:
    return None if ap is None else {k: ap[k] for k in ("easy", "moderate", "hard")}


def raw_ap(gt: Any, dets: Any, cls: str, sampling: str = "devkit") -> dict[str, Any]:
    """AP_bv and AP_3D (IoU 0.25) of raw detections (those with a 3D box), as the system's."""
    from motslam.eval import kitti_ap

    gts = gt if isinstance(gt, list) else [gt]
    ds = dets if isinstance(dets, list) else [dets]
    d3 = [d.select(d.has_box3d) for d in ds]
    return {m: _levels(kitti_ap(gts, d3, cls, metric=m, sampling=sampling)) for m in ("bev", "3d")}


def score(cache: Cache, task: Task, inputs: dict[str, Any], out: Path, actors: Any) -> dict:
    """Score one run (``metrics.json``) and its raw input detections."""
    from motslam.data import read_tracking_labels
    from motslam.eval import evaluate_results, write_metrics_json

    run_summary = inputs[task.deps[0]]
    run_dir = cache.root / run_summary["out"]
    if run_summary["gt"] is None:
        raise ValueError(f"{task.label}: the run has no ground truth to score against")
    gt_dir = cache.root / run_summary["gt"]
    classes = task.params["classes"]
    if not (run_dir / "trajectory.txt").read_text().strip():  # evo cannot score no poses
        note = f"{task.label}: the run never initialised (no poses); nothing to score"
        write_metrics_json(out / "metrics.json", {"trajectory": None, "notes": [note]})
        return {"camera": None, "objects": {}, "notes": [note]}
    metrics = evaluate_results(run_dir, gt_dir, classes=classes, write=False)
    objects: dict[str, Any] = {}
    dets_path, labels_path = run_dir / "detections.txt", gt_dir / "label_02.txt"
    gt = read_tracking_labels(labels_path) if labels_path.is_file() else None
    for cls in classes:
        system: dict[str, Any] = {}
        det = metrics["detection"].get(cls)
        if det:
            system["ap_bev"], system["ap_3d"] = _levels(det.get("bev")), _levels(det.get("3d"))
        trk = metrics["tracking"].get(cls)
        if trk:
            for mode in ("2d", "3d"):
                if mode in trk:
                    system[f"mota_{mode}"] = trk[mode]["mota"]
                    system[f"motp_{mode}"] = trk[mode]["motp_iou"]
                    system[f"idsw_{mode}"] = trk[mode]["id_switches"]
        hota = metrics.get("hota", {}).get(cls)
        if hota:
            system["hota"] = hota["overall"]["hota"]
        entry: dict[str, Any] = {"system": system}
        if dets_path.is_file() and gt is not None:
            dets = read_tracking_labels(dets_path)
            entry["raw"] = {f"ap_{k}": v for k, v in raw_ap(gt, dets, cls).items()}
        if system or "raw" in entry:
            objects[cls] = entry
    write_metrics_json(out / "metrics.json", {**metrics, "raw_detections": objects})
    return _safe(
        {"camera": _camera(metrics["trajectory"]), "objects": objects, "notes": metrics["notes"]}
    )


# ------------------------------------------------------------------------------------- pool


def pool(cache: Cache, task: Task, inputs: dict[str, Any], out: Path, actors: Any) -> dict:
    """AP, CLEAR MOT and HOTA of the member runs' rows together."""
    from motslam.data import read_tracking_labels
    from motslam.eval import clear_mot_sequences, hota_kitti, kitti_ap
    from motslam.eval.tracking import DEFAULT_IOU

    names, gts, hyps, raws = [], [], [], []
    for key, (seq, seed) in zip(task.deps, task.params["members"], strict=True):
        summary = inputs[key]
        run_dir, gt_dir = cache.root / summary["out"], cache.root / summary["gt"]
        names.append(plain_name(f"{seq}_s{seed}"))
        gts.append(read_tracking_labels(gt_dir / "label_02.txt"))
        hyps.append(read_tracking_labels(run_dir / "tracks.txt"))
        raws.append(read_tracking_labels(run_dir / "detections.txt"))
    hyps3 = [h.select(h.has_box3d) for h in hyps]
    objects: dict[str, Any] = {}
    for cls in task.params["classes"]:
        system: dict[str, Any] = {
            f"ap_{m}": _levels(kitti_ap(gts, hyps3, cls, metric=m)) for m in ("bev", "3d")
        }
        for mode, hs in (("2d", hyps), ("3d", hyps3)):
            pairs = dict(zip(names, zip(gts, hs, strict=True), strict=True))
            overall = clear_mot_sequences(pairs, mode, DEFAULT_IOU[mode], cls)["overall"]
            system[f"mota_{mode}"] = overall["mota"]
            system[f"motp_{mode}"] = overall["motp_iou"]
            system[f"idsw_{mode}"] = overall["id_switches"]
        try:
            pairs = dict(zip(names, zip(gts, hyps, strict=True), strict=True))
            system["hota"] = hota_kitti(pairs, cls)["overall"]["hota"]
        except (ImportError, ValueError):  # TrackEval missing, or a class it does not score
            system["hota"] = None
        raw = {f"ap_{k}": v for k, v in raw_ap(gts, raws, cls).items()}
        objects[cls] = {"system": system, "raw": raw}
    return _safe({"objects": objects, "members": task.params["members"]})


KIND_FUNCTIONS = {"render": render, "run": run, "score": score, "pool": pool}


def execute(
    cache_root: str, task: Task, inputs: dict[str, Any], actors: Any = None
) -> dict[str, Any]:
    """Run ``task`` into the cache (module docstring); its summary.

    Args:
        cache_root: the cache folder (the driver made it).
        task: what to do.
        inputs: the summaries of the tasks in ``task.deps``, by key.
        actors: the network actors of the ``neural`` front-end (name -> handle), or None.
    """
    cache = Cache(cache_root)
    cache.check_visible()
    pin_threads(1)
    cache.log_execution(task.key, task.label)
    start = time.perf_counter()
    with cache.staging(task.key) as folder:
        summary = KIND_FUNCTIONS[task.kind](cache, task, inputs, folder, actors)
        summary.update(
            kind=task.kind,
            key=task.key,
            label=task.label,
            host=socket.gethostname(),
            pid=os.getpid(),
            seconds=time.perf_counter() - start,
        )
        Cache.finish(folder, summary)
    return summary
