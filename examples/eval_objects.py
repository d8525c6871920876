"""Issue 5's measurement: the system's 3D objects side by side with the 3D detections it was fed.

    python examples/eval_objects.py                                   # highway dense parked
    python examples/eval_objects.py --scenarios highway urban dense parked static --frames 60
    python examples/eval_objects.py --scenarios --replay 0000 --replay-frames 100 \\
        --detector oracle pointrcnn
    python examples/eval_objects.py --scenarios dense --ablation
    python examples/eval_objects.py --scenarios urban parked --replay 0003 --seeds 0 1 2 3 4
    python examples/eval_objects.py --scenarios parked --depth gt     # exact depth (diagnostic)

For each input (a synthetic scenario of :mod:`motslam.sim`, or a ``replay`` of a KITTI tracking
training sequence of ``../shared/data/kitti_tracking_train``) and each front-end:

* ``oracle``: :class:`motslam.frontends.OracleFrontend` with the default
  :class:`~motslam.frontends.OracleNoise`, the fitted monocular levels: 2D boxes, misses, false
  positives and scores fitted to RRC, 3D boxes :class:`~motslam.frontends.Box3DNoise` (the
  5 % depth and size errors of docs/design.md section 6, ray, yaw and temporal correlation
  fitted to FCOS3D on 0002), depth BTS-like (AbsRel 0.06);
* ``pointrcnn`` (replay only): :class:`motslam.frontends.PrecomputedFrontend`, the real RRC 2D
  boxes with the real PointRCNN 3D boxes attached (2D IoU >= 0.5), the oracle's depth;

``motslam.System`` runs in ``motslam`` mode frame by frame, and
:class:`motslam.eval.objects.ObjectBoxLog` collects the system's 3D boxes (``out.objects``:
``T_wo``, ``dims`` seen from ``T_wc``) and the raw input detections scoring >= 0.9. Both are
scored against ``label_02`` on the same frames (:func:`motslam.eval.objects.score_objects`,
class Car): KITTI AP_bv and AP_3D (IoU 0.25, Easy / Moderate / Hard, devkit sampling), 3D CLEAR
MOT (IoU 0.25) and 2D CLEAR MOT (IoU 0.5); the camera APE (Sim(3) and SE(3) aligned, % of the
path) is scored with :func:`motslam.eval.evaluate_system`. ``--ablation`` runs each input
once per variant of :data:`VARIANTS`: object BA off, object BA (the paper), object BA with the
detection and smoothness priors, the paper's object BA reporting its points' poses unfused
(``object_output_fusion`` off: the system before the output fusion) or standing
detection-posed objects by their last detection (``object_standing_fusion_max_speed`` 0), and
with tentative rows; ``--variants`` picks some of them. Beside the raw input detections, the
ablation gives the same raw boxes on the system's rows only
(:func:`motslam.eval.objects.detections_on_rows`: the system reports confirmed tracks, not a
track's first detection nor lone false positives), which separates the boxes' quality from the
rows reported. ``Config.object_detection_depth_sigma`` is set per front-end
(:data:`DETECTION_DEPTH_SIGMA`). ``--depth gt`` feeds the exact depth instead of the BTS-like
one, which separates the object engine's own error from the depth network's. Rendered inputs
are cached in ``--workdir``. With several ``--seeds``, each input is run once per seed (input
and front-end noise) and the table adds its AP pooled over the seeds (KITTI scores a set, not
a mean of per-sequence APs), beside the raw boxes on the system's rows. Tables are markdown;
``--json`` writes every figure. The last tables give, per run, the system's rows by
``pose_source`` with their median centre error (m, against the matched ground truth), and the
object-BA time per keyframe when the engine reports it.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections import Counter
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

import motslam.sim
from motslam import _core
from motslam.config_file import config_from_dict, settings_from_pairs
from motslam.data import Sequence, TrackingLabels
from motslam.eval import evaluate_system
from motslam.eval.objects import (
    ObjectBoxLog,
    centre_errors,
    detections_on_rows,
    frames_of,
    score_objects,
)
from motslam.eval.results import write_metrics_json
from motslam.frontends import Frontend, OracleFrontend, OracleNoise, PrecomputedFrontend
from motslam.system import System

SHARED_DATA = Path(
    os.environ.get(
        "MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[1].parent / "shared" / "data"
    )
)
KITTI = SHARED_DATA / "kitti_tracking_train"
DETECTORS = ("oracle", "pointrcnn")
#: The ablation's variants: name -> Config fields set.
VARIANTS: dict[str, dict[str, Any]] = {
    "no object BA": {"object_ba": False},
    "object BA (paper)": {"object_ba": True},
    "object BA + priors": {
        "object_ba": True,
        "object_ba_detection_prior": True,
        "object_ba_smoothness_prior": True,
    },
    # The paper's object BA reporting the points' poses as they are: the system before the
    # output fusion (Config.object_output_fusion), for the side-by-side.
    "object BA (paper), unfused": {"object_ba": True, "object_output_fusion": False},
    # ... and reporting a standing detection-posed object's last detection as it is, not the
    # fusion of its detections over time (Config.object_standing_fusion_max_speed).
    "object BA (paper), no standing fusion": {
        "object_ba": True,
        "object_standing_fusion_max_speed": 0.0,
    },
    # ... and also reporting each track's tentative first detection(s) (SORT and the paper do
    # not), which the raw input has: separates row coverage from box quality.
    "object BA (paper) + tentative rows": {"object_ba": True, "report_tentative_objects": True},
}
#: Config.object_detection_depth_sigma per front-end: the sd of a 3D detection's centre along
#: its ray as a fraction of the range. The oracle's is the monocular level it is made with
#: (Box3DNoise, 5 %); PointRCNN's LiDAR boxes were measured on replay 0000 (not a reported
#: sequence): median centre error 0.34 m, 1.75 % of the range (70 boxes), i.e. an sd along
#: the ray of about 2 %.
DETECTION_DEPTH_SIGMA = {"oracle": 0.05, "pointrcnn": 0.02}
DEFAULT_VARIANT = "object BA (paper)"
CLASS = "Car"


@dataclass
class Run:
    """One run of the system over one input."""

    name: str
    detector: str
    variant: str
    gt: TrackingLabels
    system: TrackingLabels
    detections: TrackingLabels
    ape: dict[str, Any] | None
    wall_s: float
    frames: int
    step_s: list[float] = field(default_factory=list)
    #: (number of objects in the BA, seconds) of each keyframe's object BA, when reported.
    object_ba: list[tuple[int, float]] = field(default_factory=list)
    #: The input (scenario or replay) and seed; ``name`` adds the seed when there are several.
    input: str = ""
    seed: int = 0


def sequence_folder(
    workdir: Path, name: str, frames: int, args: argparse.Namespace, seed: int
) -> Sequence:
    """The rendered input ``name`` (a scenario or ``replay:NNNN``) of ``seed``, cached in
    ``workdir``."""
    tag = f"{name.replace(':', '_')}_f{frames}_s{seed}_{args.width}x{args.height}"
    root = workdir / tag
    if not (root / "poses.txt").is_file():
        if name.startswith("replay:"):
            if not (KITTI / "label_02").is_dir():
                raise SystemExit(f"no KITTI tracking data under {KITTI} (set MOTSLAM_SHARED_DATA)")
            motslam.sim.generate(
                "replay",
                root,
                frames=frames,
                seed=seed,
                width=args.width,
                height=args.height,
                kitti_root=KITTI,
                kitti_seq=name.split(":", 1)[1],
            )
        else:
            motslam.sim.generate(
                name, root, frames=frames, seed=seed, width=args.width, height=args.height
            )
    return Sequence(root)


def make_frontend(seq: Sequence, detector: str, seed: int, depth: str = "oracle") -> Frontend:
    """The front-end of a run (module docstring); ``depth="gt"`` gives the exact depth (a
    diagnostic: the object engine without the depth network's error)."""
    if detector == "oracle":
        noise = OracleNoise() if depth == "oracle" else replace(OracleNoise(), depth=None)
        return OracleFrontend(seq, noise=noise, seed=seed)
    return PrecomputedFrontend(
        seq, detector_2d="rrc", detector_3d="pointrcnn", depth=depth, seed=seed
    )


def make_config(
    seq: Sequence,
    variant: str,
    detector: str = "oracle",
    mapping: str = "inline",
    settings: dict[str, Any] | None = None,
) -> _core.Config:
    """``motslam`` mode with the variant's object-BA settings, the front-end's 3D box
    uncertainty (:data:`DETECTION_DEPTH_SIGMA`), ``Config.mapping`` and any other ``settings``
    (``--set``)."""
    cfg = _core.Config(camera=seq.camera, mode="motslam", mapping=mapping)
    if settings:
        cfg = config_from_dict(settings, base=cfg)
    if hasattr(cfg, "object_detection_depth_sigma"):
        cfg.object_detection_depth_sigma = DETECTION_DEPTH_SIGMA[detector]
    for key, value in VARIANTS[variant].items():
        if not hasattr(cfg, key):
            if variant == DEFAULT_VARIANT:  # the paper's setting is the engine's default
                continue
            raise SystemExit(f"Config has no field {key!r}: the object engine is not built yet")
        setattr(cfg, key, value)
    return cfg


def _object_ba_stats(system: System) -> tuple[int, float] | None:
    """(objects, seconds) of the last keyframe's object local BA; None when it had no object."""
    stats = system.last_mapping_stats()
    n = int(stats["object_ba_objects"])
    return (n, float(stats["ba_seconds"])) if n > 0 else None


def run_one(
    seq: Sequence,
    name: str,
    detector: str,
    variant: str,
    seed: int,
    depth: str = "oracle",
    mapping: str = "inline",
    settings: dict[str, Any] | None = None,
) -> Run:
    """Run the system over ``seq`` with one front-end and variant, collecting the boxes."""
    frontend = make_frontend(seq, detector, seed, depth)
    system = System(make_config(seq, variant, detector, mapping, settings))
    log = ObjectBoxLog()
    step_s: list[float] = []
    object_ba: list[tuple[int, float]] = []
    t0 = time.perf_counter()
    for i in range(len(seq)):
        frame = frontend[i]
        t = time.perf_counter()
        out = system.step(frame)
        step_s.append(time.perf_counter() - t)
        log.add(i, frame.detections, out.objects, np.asarray(out.T_wc, np.float64))
        if out.is_keyframe:
            ba = _object_ba_stats(system)
            if ba is not None:
                object_ba.append(ba)
    wall = time.perf_counter() - t0
    assert seq.labels is not None and seq.poses is not None
    gt = frames_of(seq.labels, range(len(seq)))
    ape = None
    try:
        ape = evaluate_system(system, seq)
    except ValueError as exc:
        print(f"  ({name}: camera APE not scored: {exc})")
    return Run(
        name,
        detector,
        variant,
        gt,
        log.system,
        log.detections,
        ape,
        wall,
        len(seq),
        step_s,
        object_ba,
    )


# ------------------------------------------------------------------------------------ tables


def _f(v: float, digits: int = 1) -> str:
    return "-" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"


def _ap(ap: dict[str, Any]) -> str:
    return " / ".join(_f(ap[k]) for k in ("easy", "moderate", "hard"))


def _median_error(gt: TrackingLabels, hyp: TrackingLabels) -> float:
    err = centre_errors(gt, hyp, CLASS)
    return float(np.nanmedian(err)) if np.any(np.isfinite(err)) else float("nan")


HEADER = (
    "| {} | boxes | AP_bv E / M / H | AP_3D E / M / H | MOTA 3D | MOTP 3D | MOTA 2D | MOTP 2D "
    "| IDSW 2D | centre err. median (m) | rows 3D / all |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|"
)


def score_row(
    label: str, boxes: str, pairs: dict[str, tuple[TrackingLabels, TrackingLabels]]
) -> str:
    """One table line: the scores of ``pairs`` (name -> (gt, hyp))."""
    s = score_objects(pairs, CLASS)
    m3, m2 = s["mot_3d"]["overall"], s["mot_2d"]["overall"]
    err = np.concatenate([centre_errors(g, h, CLASS) for g, h in pairs.values()])
    med = float(np.nanmedian(err)) if np.any(np.isfinite(err)) else float("nan")
    return (
        f"| {label} | {boxes} | {_ap(s['ap_bev'])} | {_ap(s['ap_3d'])} | {_f(m3['mota'], 3)} | "
        f"{_f(m3['motp_iou'], 3)} | {_f(m2['mota'], 3)} | {_f(m2['motp_iou'], 3)} | "
        f"{m2['id_switches']} | {_f(med, 2)} | {s['num_rows_3d']} / {s['num_rows']} |"
    )


def object_table(runs: SequenceABC[Run], key: str) -> list[str]:
    """System and raw detections side by side per run, and over all runs of each front-end."""
    lines = [HEADER.format(key)]
    for r in runs:
        label = f"{r.name} [{r.detector}]" if key == "input" else r.variant
        lines.append(score_row(label, "system", {r.name: (r.gt, r.system)}))
        lines.append(score_row(label, "raw detections", {r.name: (r.gt, r.detections)}))
    if key == "input":
        groups: list[tuple[str, list[Run]]] = []
        seeds = sorted({r.seed for r in runs})
        if len(seeds) > 1:  # each input over its seeds, as KITTI scores a set: pooled rows
            for name in dict.fromkeys(r.input for r in runs):
                for det in DETECTORS:
                    mine = [r for r in runs if r.input == name and r.detector == det]
                    if len(mine) > 1:
                        groups.append((f"{name} [{det}], {len(mine)} seeds", mine))
        for det in DETECTORS:
            mine = [r for r in runs if r.detector == det]
            if len(mine) > 1:
                groups.append((f"overall [{det}]", mine))
        for label, mine in groups:
            lines += pooled_rows(label, mine)
    return lines


def pooled_ablation_table(runs: SequenceABC[Run]) -> list[str]:
    """Per input and front-end, then over all inputs: each variant's AP pooled over the seeds,
    with the raw detections and the raw boxes on the default variant's rows."""
    lines = [HEADER.format("input, variant")]
    keys = [(r.input, r.detector) for r in runs]
    keys += [("overall", det) for det in dict.fromkeys(r.detector for r in runs)]
    for name, det in dict.fromkeys(keys):
        mine = [r for r in runs if r.detector == det and name in ("overall", r.input)]
        for variant in dict.fromkeys(r.variant for r in mine):
            pairs = {r.name: (r.gt, r.system) for r in mine if r.variant == variant}
            lines.append(score_row(f"{name} [{det}]", variant, pairs))
        paper = [r for r in mine if r.variant == DEFAULT_VARIANT] or mine
        lines += pooled_rows(f"{name} [{det}]", paper)[1:]
    return lines


def pooled_rows(label: str, runs: SequenceABC[Run]) -> list[str]:
    """System, raw detections and raw boxes on the system's rows, pooled over ``runs``."""
    on_rows = {r.name: (r.gt, detections_on_rows(r.system, r.detections)) for r in runs}
    return [
        score_row(label, "system", {r.name: (r.gt, r.system) for r in runs}),
        score_row(label, "raw detections", {r.name: (r.gt, r.detections) for r in runs}),
        score_row(label, "raw, system's rows", on_rows),
    ]


def camera_table(runs: SequenceABC[Run]) -> list[str]:
    """Camera APE, frames and wall time per run."""
    lines = [
        "| input | front-end | variant | APE Sim3 (% path) | APE SE3 (% path) | APE SE3 RMSE (m) "
        "| frames | wall (s) | mean step (ms) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        sim3 = se3 = rmse = float("nan")
        if r.ape is not None:
            sim3 = r.ape["sim3"]["ape_rmse_percent"]
            se3 = r.ape["se3"]["ape_rmse_percent"]
            rmse = r.ape["se3"]["ape_m"]["rmse"]
        step_ms = 1e3 * float(np.mean(r.step_s))
        lines.append(
            f"| {r.name} | {r.detector} | {r.variant} | {_f(sim3, 2)} | {_f(se3, 2)} | "
            f"{_f(rmse, 3)} | {r.frames} | {_f(r.wall_s, 1)} | {_f(step_ms, 0)} |"
        )
    return lines


def source_table(runs: SequenceABC[Run]) -> list[str]:
    """Per run: rows by ``pose_source`` and their median centre error against the truth."""
    sources = ("detection", "points", "predicted", "optimized", "none")
    lines = [
        "| input | front-end | variant | "
        + " | ".join(f"{s}: rows (median err. m)" for s in sources)
        + " |",
        "|---|---|---|" + "---|" * len(sources),
    ]
    for r in runs:
        src = r.system.extra.get("pose_source", np.array([], dtype=str))
        err = centre_errors(r.gt, r.system, CLASS)
        counts = Counter(src.tolist())
        cells = []
        for s in sources:
            sel = src == s
            e = err[sel] if len(src) else np.array([])
            med = float(np.nanmedian(e)) if np.any(np.isfinite(e)) else float("nan")
            cells.append(f"{counts.get(s, 0)} ({_f(med, 2)})")
        lines.append(f"| {r.name} | {r.detector} | {r.variant} | " + " | ".join(cells) + " |")
    return lines


def ba_table(runs: SequenceABC[Run]) -> list[str]:
    """Object-BA seconds per keyframe by the number of objects in it (when reported)."""
    by_n: dict[int, list[float]] = {}
    for r in runs:
        for n, s in r.object_ba:
            by_n.setdefault(n, []).append(s)
    if not by_n:
        return ["(no keyframe's local BA had an object)"]
    lines = ["| objects in BA | keyframes | mean (ms) | max (ms) |", "|---|---|---|---|"]
    for n in sorted(by_n):
        v = np.asarray(by_n[n])
        lines.append(f"| {n} | {len(v)} | {1e3 * v.mean():.1f} | {1e3 * v.max():.1f} |")
    return lines


def summary(run: Run) -> dict[str, Any]:
    """Every figure of a run (for ``--json``)."""
    return {
        "name": run.name,
        "input": run.input,
        "seed": run.seed,
        "detector": run.detector,
        "variant": run.variant,
        "frames": run.frames,
        "wall_s": run.wall_s,
        "camera": run.ape,
        "system": score_objects({run.name: (run.gt, run.system)}, CLASS),
        "raw_detections": score_objects({run.name: (run.gt, run.detections)}, CLASS),
        "system_centre_error_median_m": _median_error(run.gt, run.system),
        "raw_centre_error_median_m": _median_error(run.gt, run.detections),
        "pose_source": dict(Counter(run.system.extra.get("pose_source", np.array([])).tolist())),
        "object_ba": run.object_ba,
    }


def main(argv: SequenceABC[str] | None = None) -> int:
    """Parse the options, run, print the tables."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument(
        "--scenarios",
        nargs="*",
        default=["highway", "dense", "parked"],
        choices=[s for s in motslam.sim.SCENARIOS if s != "replay"],
    )
    p.add_argument("--frames", type=int, default=60, help="frames of a synthetic scenario")
    p.add_argument(
        "--replay",
        nargs="*",
        default=[],
        metavar="SEQ",
        help="KITTI tracking sequences to replay (e.g. 0000 0003)",
    )
    p.add_argument("--replay-frames", type=int, default=100)
    p.add_argument(
        "--seeds",
        "--seed",
        dest="seeds",
        nargs="+",
        type=int,
        default=[0],
        help="seeds of the inputs and front-end noise; with several, the tables add each "
        "input's AP pooled over its seeds",
    )
    p.add_argument("--width", type=int, default=1242)
    p.add_argument("--height", type=int, default=375)
    p.add_argument(
        "--detector",
        nargs="+",
        default=["oracle"],
        choices=DETECTORS,
        help="front-ends (pointrcnn: replay inputs only)",
    )
    p.add_argument(
        "--ablation",
        action="store_true",
        help="object BA off / on / on with priors, on every input",
    )
    p.add_argument(
        "--variants",
        nargs="+",
        default=None,
        choices=list(VARIANTS),
        metavar="VARIANT",
        help="run only these variants (implies the ablation tables); one of: "
        + "; ".join(VARIANTS),
    )
    p.add_argument(
        "--depth",
        default="oracle",
        choices=("oracle", "gt"),
        help="depth fed to the system: the oracle's BTS-like depth (default) or the exact "
        "ground truth (a diagnostic)",
    )
    p.add_argument(
        "--workdir",
        type=Path,
        default=Path(tempfile.gettempdir()) / "motslam_eval_objects",
        help="where rendered inputs are cached",
    )
    p.add_argument(
        "--mapping",
        default="inline",
        choices=("inline", "thread"),
        help="Config.mapping of the runs (thread: local mapping on its own thread)",
    )
    p.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="FIELD=VALUE",
        help="Config fields of every run, each VALUE read as YAML (ba_iterations_refine=0)",
    )
    p.add_argument("--json", type=Path, default=None, help="write every figure here")
    args = p.parse_args(argv)
    try:
        settings = settings_from_pairs(args.set)
    except ValueError as err:
        p.error(str(err))
    if args.frames < 3 or args.replay_frames < 3:
        p.error("--frames, --replay-frames: expected at least 3 frames")
    inputs = [(s, args.frames) for s in args.scenarios]
    inputs += [(f"replay:{int(s):04d}", args.replay_frames) for s in args.replay]
    if not inputs:
        p.error("give --scenarios or --replay")
    variants = list(VARIANTS) if args.ablation else [DEFAULT_VARIANT]
    if args.variants:
        variants = list(args.variants)
        args.ablation = True
    args.workdir.mkdir(parents=True, exist_ok=True)

    several_seeds = len(set(args.seeds)) > 1
    runs: list[Run] = []
    for seed in dict.fromkeys(args.seeds):
        for name, frames in inputs:
            t = time.perf_counter()
            seq = sequence_folder(args.workdir, name, frames, args, seed)
            label = f"{name} s{seed}" if several_seeds else name
            print(
                f"input {label}: {len(seq)} frames {args.width}x{args.height} "
                f"(rendered/loaded in {time.perf_counter() - t:.1f} s)",
                flush=True,
            )
            for det in args.detector:
                if det == "pointrcnn" and not name.startswith("replay:"):
                    continue
                for variant in variants:
                    run = run_one(
                        seq, label, det, variant, seed, args.depth, args.mapping, settings
                    )
                    run.input, run.seed = name, seed
                    print(f"  {label} [{det}] {variant}: {run.wall_s:.1f} s", flush=True)
                    runs.append(run)

    print("\n## Objects (class Car): system vs raw input detections, same frames\n")
    if args.ablation:
        for name in dict.fromkeys(r.name for r in runs):
            for det in dict.fromkeys(r.detector for r in runs if r.name == name):
                mine = [r for r in runs if r.name == name and r.detector == det]
                print(f"### Ablation: {name} [{det}]\n")
                lines = [HEADER.format("variant")]
                lines += [score_row(r.variant, "system", {name: (r.gt, r.system)}) for r in mine]
                # the raw detections are the same input in every variant: one line
                first = mine[0]
                pair = {name: (first.gt, first.detections)}
                lines.append(score_row("(input)", "raw detections", pair))
                # the same raw boxes on the default variant's rows only
                paper = next((r for r in mine if r.variant == DEFAULT_VARIANT), first)
                on_rows = detections_on_rows(paper.system, paper.detections)
                lines.append(
                    score_row("(input)", "raw, system's rows", {name: (first.gt, on_rows)})
                )
                print("\n".join(lines) + "\n")
        if several_seeds:
            print("### Ablation pooled over the seeds\n")
            print("\n".join(pooled_ablation_table(runs)) + "\n")
    else:
        print("\n".join(object_table(runs, "input")) + "\n")
    print("## Camera\n")
    print("\n".join(camera_table(runs)) + "\n")
    print("## Pose sources of the system's boxes\n")
    print("\n".join(source_table(runs)) + "\n")
    print("## Object BA time per keyframe\n")
    print("\n".join(ba_table(runs)))
    if args.json is not None:
        write_metrics_json(args.json, {"args": vars(args), "runs": [summary(r) for r in runs]})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
