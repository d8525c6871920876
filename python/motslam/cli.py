"""The ``motslam`` command line: ``demo``, ``run``, ``synth``, ``eval``, ``eval-tracks``,
``plot`` and ``suite``.

Each sub-command is a thin shell over a library function, so everything the command line does
can also be done from Python.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path


def _add_synth(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from motslam.sim import SCENARIOS

    p = sub.add_parser(
        "synth",
        help="render a synthetic driving sequence with full ground truth",
        description="Render a synthetic dynamic driving sequence in the motslam sequence layout "
        "(image_02/, depth/, instances/, label_02.txt, poses.txt, calib.txt, times.txt).",
    )
    p.add_argument("--scenario", required=True, choices=list(SCENARIOS), help="scene script")
    p.add_argument("--out", required=True, type=Path, help="output sequence folder")
    p.add_argument(
        "--frames", type=int, default=None, help="number of frames (default: scenario's)"
    )
    p.add_argument("--seed", type=int, default=0, help="random seed; same seed, same files")
    p.add_argument("--width", type=int, default=1242, help="image width in pixels")
    p.add_argument("--height", type=int, default=375, help="image height in pixels")
    p.add_argument(
        "--kitti-root",
        type=Path,
        default=None,
        help="replay only: folder with label_02/, oxts/, calib/, rrc_2d_dets/, pointrcnn_dets/",
    )
    p.add_argument(
        "--kitti-seq", default=None, help="replay only: KITTI tracking sequence, e.g. 0004"
    )
    p.add_argument("--preview", type=Path, default=None, help="also write preview PNGs here")
    p.set_defaults(func=_cmd_synth)


def _cmd_synth(args: argparse.Namespace) -> int:
    from motslam.sim import generate, write_preview

    kwargs: dict[str, object] = {"seed": args.seed, "width": args.width, "height": args.height}
    if args.frames is not None:
        kwargs["frames"] = args.frames
    if args.scenario == "replay":
        if args.kitti_root is None or args.kitti_seq is None:
            raise SystemExit("motslam synth: --scenario replay needs --kitti-root and --kitti-seq")
        kwargs["kitti_root"] = args.kitti_root
        kwargs["kitti_seq"] = args.kitti_seq
    out = generate(args.scenario, args.out, **kwargs)  # type: ignore[arg-type]
    print(f"wrote sequence {out}")
    if args.preview is not None:
        for path in write_preview(out, args.preview):
            print(f"wrote preview {path}")
    return 0


def _add_eval(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "eval",
        help="score a result folder against a sequence's ground truth",
        description="Camera APE/RPE (evo, Sim3 and SE3 alignment), CLEAR MOT 2D/3D and KITTI "
        "AP_bv/AP_3D of the trajectory.txt and tracks.txt in RESULT_DIR against the ground "
        "truth of the sequence folder; writes RESULT_DIR/metrics.json and prints the tables.",
    )
    p.add_argument("result_dir", type=Path, help="folder written by `motslam run`")
    p.add_argument(
        "--gt",
        type=Path,
        default=None,
        help="sequence folder with the ground truth (poses.txt, times.txt, label_02.txt); "
        "default: the one the run recorded in its run.json (the sequence folder, or the "
        "run's ground_truth/ for KITTI and image-folder sources)",
    )
    p.add_argument("--json", action="store_true", help="print metrics.json instead of tables")
    p.set_defaults(func=_cmd_eval)


def _recorded_gt(result_dir: Path) -> Path:
    path = result_dir / "run.json"
    gt = json.loads(path.read_text()).get("gt_dir") if path.is_file() else None
    if not gt:
        raise ValueError(
            f"gt: {result_dir} records no ground truth (no run.json with gt_dir); give --gt"
        )
    return Path(gt)


def _cmd_eval(args: argparse.Namespace) -> int:
    from motslam.eval import evaluate_results, format_metrics

    gt = args.gt if args.gt is not None else _recorded_gt(args.result_dir)
    traj = args.result_dir / "trajectory.txt"
    if traj.is_file() and not traj.read_text().strip():
        raise ValueError(
            f"result_dir: {traj} has no poses (the run never initialised); nothing to score"
        )
    metrics = evaluate_results(args.result_dir, gt)
    print(json.dumps(metrics, indent=2) if args.json else format_metrics(metrics))
    print(f"wrote {args.result_dir / 'metrics.json'}", file=sys.stderr)
    return 0


def _add_eval_tracks(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "eval-tracks",
        help="score a folder of KITTI-format tracks (any tracker's) against KITTI label_02",
        description="KITTI-rules MOT counted as AB3DMOT's evaluator counts it (3D IoU 0.25, "
        "2D IoU 0.5), AB3DMOT's sAMOTA/AMOTA/AMOTP score sweep and TrackEval's HOTA of "
        "TRACKS_DIR/SEQ.txt (KITTI tracking rows, the track score in the 18th column) against "
        "LABEL_DIR/SEQ.txt, pooled over the sequences and per sequence.",
    )
    p.add_argument("tracks_dir", type=Path, help="folder of SEQ.txt track files")
    p.add_argument("--labels", required=True, type=Path, help="KITTI tracking label_02 folder")
    p.add_argument(
        "--seqs",
        default=None,
        help="sequences, e.g. 0000-0010 or 0001,0005 (default: every .txt in TRACKS_DIR)",
    )
    p.add_argument("--classes", default="Car", help="KITTI classes, comma-separated (Car)")
    p.add_argument(
        "--score-cut",
        type=float,
        default=None,
        help="fixed track-score threshold evaluated beside the sweep (AB3DMOT's Car: 3.240738)",
    )
    p.add_argument(
        "--cam2-calib",
        type=Path,
        default=None,
        metavar="CALIB_DIR",
        help="the tracks' 3D boxes are in rectified camera 2 (motslam's runs of KITTI "
        "sources): move them into camera 0, label_02's frame, with CALIB_DIR/SEQ.txt",
    )
    p.add_argument("--json", type=Path, default=None, help="also write the metrics here")
    p.set_defaults(func=_cmd_eval_tracks)


def _cmd_eval_tracks(args: argparse.Namespace) -> int:
    from motslam.eval import write_metrics_json
    from motslam.eval.benchmark import evaluate_tracks_folder, parse_sequences
    from motslam.eval.report import format_benchmark

    res = evaluate_tracks_folder(
        args.tracks_dir,
        args.labels,
        None if args.seqs is None else parse_sequences(args.seqs),
        [c.strip() for c in args.classes.split(",") if c.strip()],
        args.score_cut,
        args.cam2_calib,
    )
    print(format_benchmark(res))
    if args.json is not None:
        print(f"wrote {write_metrics_json(args.json, res)}", file=sys.stderr)
    return 0


def _add_plot(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "plot",
        help="draw a run: trajectory coloured by error, top-down map, per-frame overlays",
        description="Draw the pictures of a result folder into --out: trajectory.png (the "
        "estimate against the ground truth, Sim(3)-aligned, coloured by APE as evo draws it), "
        "topdown.png (camera path, map points, object tracks and boxes seen from above), "
        "overlays/NNNNNN.png (2D boxes with ids, projected 3D boxes, keypoints where the run "
        "has them) and overlays.gif. Images come from the run's source (run.json) or --gt.",
    )
    p.add_argument("result_dir", type=Path, help="folder written by `motslam run`")
    p.add_argument(
        "--gt",
        type=Path,
        default=None,
        help="sequence folder with ground truth; default: the one recorded in run.json",
    )
    p.add_argument("--out", required=True, type=Path, help="folder for the pictures (created)")
    p.add_argument(
        "--overlays",
        type=int,
        default=8,
        metavar="N",
        help="number of evenly spaced frames drawn as overlays (0: none; default 8)",
    )
    p.add_argument(
        "--every",
        type=int,
        default=None,
        metavar="K",
        help="draw an overlay every K frames instead of N evenly spaced ones",
    )
    p.add_argument("--no-gif", action="store_true", help="no overlays.gif")
    p.add_argument("--fps", type=float, default=10.0, help="frame rate of the GIF (default 10)")
    p.set_defaults(func=_cmd_plot)


def _cmd_plot(args: argparse.Namespace) -> int:
    from motslam.viz import write_plots

    gt = args.gt
    if gt is None:
        try:
            gt = _recorded_gt(args.result_dir)
        except ValueError:
            gt = None
    paths = write_plots(
        args.result_dir,
        args.out,
        gt_dir=gt,
        overlays=args.overlays,
        every=args.every,
        gif=not args.no_gif,
        gif_fps=args.fps,
    )
    for path in paths:
        print(f"wrote {path}")
    return 0


def _add_demo(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "demo",
        help="the main job on the embedded default: render a synthetic sequence, run, score",
        description="Render the default synthetic sequence (urban scenario: oncoming and "
        "crossing traffic, pedestrians, cyclists), write preview images of it, run the system "
        "on it with the oracle front-end, and print the camera APE/RPE against ground truth. "
        "Then `motslam plot OUT/run --out OUT/plots` draws the pictures.",
    )
    p.add_argument("--out", type=Path, default=Path("demo_out"), help="output folder")
    p.add_argument("--scenario", default="urban", help="scenario to render (see `synth`)")
    p.add_argument("--frames", type=int, default=60, help="number of frames")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--quiet", action="store_true", help="no progress bar (as --no-progress)")
    p.set_defaults(func=_cmd_demo)


def _cmd_demo(args: argparse.Namespace) -> int:
    from motslam.eval import format_metrics
    from motslam.run import run_sequence
    from motslam.sim import generate, write_preview

    seq_dir = generate(args.scenario, args.out / "sequence", frames=args.frames, seed=args.seed)
    print(f"wrote synthetic sequence {seq_dir}")
    for path in write_preview(seq_dir, args.out / "preview"):
        print(f"wrote preview {path}")
    progress = not (args.no_progress or args.quiet)
    result = run_sequence(
        seq_dir, args.out / "run", frontend="oracle", seed=args.seed, progress=progress
    )
    print(f"wrote results {result.out_dir}")
    if result.metrics is not None:
        print(format_metrics(result.metrics))
    print(f"next: motslam plot {result.out_dir} --out {args.out / 'plots'}")
    return 0


def _add_run(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from motslam.run import FRONTENDS, MODES

    p = sub.add_parser(
        "run",
        help="run the SLAM system over a sequence, a KITTI drive, a folder of images or a video",
        description="Run motslam over SOURCE and write into --out: trajectory.txt (TUM, camera "
        "to world), trajectory_kitti.txt, states.txt, map_points.txt, config.yaml, run.json "
        "and, when the source has ground truth, ground_truth/ and metrics.json (printed). "
        "SOURCE is a motslam sequence folder (image_02/ + calib.txt; one holding only those "
        "runs monocular with no detections), a KITTI raw drive (image_02/data, oxts/data, "
        "calib_*.txt beside it or in its parent), a KITTI tracking folder "
        "(training/image_02/SEQ with --seq) or, with --intrinsics, a folder of images or a "
        "video file. Every front-end runs on every source. Bad detections are repaired or "
        "dropped and counted, a frame that cannot be read is skipped (its pose predicted at "
        "constant velocity, 'skipped' in states.txt); the counts are printed and kept in "
        "run.json.",
    )
    p.add_argument(
        "source",
        type=Path,
        nargs="?",
        default=None,
        help="sequence folder, KITTI raw drive, KITTI tracking folder, folder of images or "
        "video file (.mp4, .mkv, .avi, ...)",
    )
    p.add_argument("--out", required=True, type=Path, help="output folder (created)")
    p.add_argument(
        "--images",
        type=Path,
        default=None,
        help="a plain folder of images (PNG/JPEG, name order) instead of SOURCE; needs "
        "--intrinsics",
    )
    p.add_argument(
        "--intrinsics",
        default=None,
        metavar="FX,FY,CX,CY",
        help="pinhole intrinsics in pixels of a folder of images or a video, e.g. "
        "718.9,718.9,607.2,185.2",
    )
    p.add_argument("--seq", default=None, help="KITTI tracking sequence number, e.g. 0003")
    p.add_argument(
        "--frontend",
        choices=FRONTENDS,
        default=None,
        help="per-frame inputs, on any source: oracle (ground-truth objects or depth degraded "
        "to network error levels; sources with such ground truth), precomputed (detections "
        "from --detections, or a replay sequence's own), neural (Mask R-CNN, DD3D and BTS on "
        "the CPU, checkpoints from --weights), none (images only); default: oracle where a "
        "sequence folder has ground truth, else none",
    )
    p.add_argument(
        "--detections",
        type=Path,
        default=None,
        metavar="PATH",
        help="--frontend precomputed: a KITTI tracking result file, a folder of KITTI object "
        "NNNNNN.txt files, or a replay detections/ folder (formats in the README)",
    )
    p.add_argument(
        "--masks",
        type=Path,
        default=None,
        metavar="PATH",
        help="--frontend precomputed: instance masks, a folder of KITTI-MOTS NNNNNN.png or a "
        "COCO RLE .json (pycocotools); each goes to the detection its box overlaps best",
    )
    p.add_argument(
        "--detections-camera",
        type=int,
        choices=(0, 2),
        default=0,
        help="camera the 3D boxes of --detections are in: 0 (KITTI's files, moved into the "
        "camera with the calib; default) or 2 (already the camera's frame)",
    )
    p.add_argument(
        "--calib",
        type=Path,
        default=None,
        metavar="FILE",
        help="KITTI calib file to move camera-0 boxes of --detections with (default: the "
        "source's calib)",
    )
    p.add_argument(
        "--weights",
        type=Path,
        default=None,
        metavar="DIR",
        help="checkpoint folder of --frontend neural: maskrcnn_r50_fpn.pth, dd3d_dla34_kitti.pth, "
        "bts_densenet161_kitti.pth (none are shipped; see the README)",
    )
    p.add_argument(
        "--networks",
        default="maskrcnn,dd3d,bts",
        metavar="LIST",
        help="networks of --frontend neural, comma-separated (default maskrcnn,dd3d,bts); "
        "without bts there is no depth and the run is monocular",
    )
    p.add_argument(
        "--prefetch",
        type=int,
        default=2,
        metavar="N",
        help="frames the networks of --frontend neural run ahead of the engine, each network "
        "on its own thread (default 2; 0: one after another, then the engine)",
    )
    p.add_argument(
        "--mode",
        choices=MODES,
        default=None,
        help="motslam (default), rgbd (the baseline: every point from depth), mono (no depth); "
        "default: the --config file's mode, else mono when the front-end gives no depth",
    )
    p.add_argument(
        "--mapping",
        choices=("inline", "thread"),
        default=None,
        help="where a keyframe's local mapping runs: inline (inside the step: deterministic, and "
        "every BA runs in full) or thread (its own thread, as ORB-SLAM3: a step never waits for "
        "a local BA, but frames read faster than the camera rate leave BAs skipped or cut "
        "short, and a worse trajectory); default: the --config file's mapping, else inline",
    )
    p.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="FILE",
        help="settings file (.yaml or .json, as the config.yaml a run writes); keys left out "
        "keep their defaults; the camera always comes from the source",
    )
    p.add_argument("--start", type=int, default=0, help="first frame (default 0; video too)")
    p.add_argument(
        "--end", type=int, default=None, help="frame to stop before (default: all; video too)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the oracle's noise")
    p.add_argument(
        "--rerun",
        type=Path,
        default=None,
        metavar="FILE.rrd",
        help="also log images, points, boxes and poses over time to a rerun recording "
        "(needs the rerun-sdk package; open with `rerun FILE.rrd`)",
    )
    p.add_argument("--no-eval", action="store_true", help="do not score against ground truth")
    p.add_argument(
        "--profile",
        action="store_true",
        help="print milliseconds per stage of the step at the end and write timings.csv",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--quiet", action="store_true", help="no progress bar and no metric tables printed"
    )
    p.set_defaults(func=_cmd_run)


def _cmd_run(args: argparse.Namespace) -> int:
    from motslam.config_file import load_config
    from motslam.eval import format_metrics
    from motslam.run import describe_source, format_repairs, open_source, run_loader

    if args.images is not None:
        if args.source is not None:
            raise ValueError("source: give either SOURCE or --images DIR, not both")
        if args.intrinsics is None:
            raise ValueError("intrinsics: --images needs --intrinsics fx,fy,cx,cy")
        source = args.images
    elif args.source is None:
        raise ValueError("source: expected SOURCE (a folder) or --images DIR")
    else:
        source = args.source
    config = None
    mode = args.mode
    if args.config is not None:
        config = load_config(args.config)
        if mode is None and _file_sets(args.config, "mode"):
            mode = config.mode
    if args.mapping is not None:
        from motslam import _core

        config = _core.Config() if config is None else config
        config.mapping = args.mapping
    options: dict[str, object] = {}
    if args.detections is not None or args.masks is not None:
        options.update(
            detections=args.detections,
            masks=args.masks,
            detections_camera=args.detections_camera,
            calib=args.calib,
        )
    if args.frontend == "neural":
        if args.weights is None:
            raise ValueError("weights: --frontend neural needs --weights DIR (a checkpoint folder)")
        networks = [n.strip() for n in args.networks.split(",") if n.strip()]
        if args.prefetch < 0:
            raise ValueError(f"prefetch: expected an integer >= 0, got {args.prefetch}")
        options.update(weights=args.weights, networks=networks, prefetch=args.prefetch)
    loader = open_source(source, args.frontend, args.seed, args.seq, args.intrinsics, **options)
    on_step = None
    logger = None
    if args.rerun is not None:
        from motslam.viz.rerun_log import RerunLogger

        logger = RerunLogger(args.rerun, loader.camera, name=loader.name)
        on_step = logger.on_step
    info = describe_source(source, args.seed, args.seq, args.intrinsics, **options)
    try:
        result = run_loader(
            loader,
            args.out,
            mode=mode,
            start=args.start,
            end=args.end,
            config=config,
            progress=not (args.no_progress or args.quiet),
            evaluate=not args.no_eval,
            on_step=on_step,
            source_info=info,
            profile=args.profile,
        )
    finally:
        if logger is not None:
            logger.close()
    lost = sum(s == "lost" for s in result.states)
    fps = len(result.step_seconds) / max(sum(result.step_seconds), 1e-9)
    print(
        f"tracked {len(result.T_wc)} of {len(result.states)} frames ({lost} lost), "
        f"{fps:.1f} frames/s in step"
    )
    print(format_repairs(result))
    print(f"wrote {result.out_dir}")
    if logger is not None:
        print(f"wrote rerun recording {args.rerun}")
    if args.profile:
        print(f"step timings ({len(result.timings.rows)} frames; timings.csv):")
        print(result.timings.table())
    if result.metrics is not None and not args.quiet:
        print(format_metrics(result.metrics))
    return 0


def _add_suite(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "suite",
        help="the paper's three tables over a matrix of sequences, modes and front-ends, on Ray",
        description="Render, run and score every sequence x seed x mode x front-end of SPEC "
        "(a YAML file; default: the built-in spec, `--print-spec` shows it) as Ray tasks, "
        "cached in OUT/cache by a key of their inputs, settings and the package version (a "
        "re-run does what changed; an interrupted suite resumes), and write OUT/report.md, "
        "OUT/report.html and OUT/figures/: Table I (camera APE per sequence: rgbd, mono, "
        "motslam, the paper's beside), Table II (AP_bv / AP_3D of the system and its raw "
        "detections), Table III (MOTA / MOTP 2D and 3D, HOTA). Needs Ray (pip install "
        "motslam[suite]).",
    )
    p.add_argument("spec", nargs="?", type=Path, default=None, help="suite spec (YAML)")
    p.add_argument("--out", type=Path, default=None, help="suite folder (cache and report)")
    p.add_argument("--report", type=Path, default=None, help="write the report here instead of OUT")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="tasks at once (default: the cluster's CPUs; a local Ray gets this many CPUs)",
    )
    p.add_argument(
        "--address",
        default=None,
        help="join a Ray cluster: 'auto' (a `ray start` on this machine) or ray://HOST:10001",
    )
    p.add_argument(
        "--serial", action="store_true", help="run the tasks in this process, without Ray"
    )
    p.add_argument("--kitti-root", type=Path, default=None, help="replaces the spec's kitti_root")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--print-spec", action="store_true", help="print the built-in spec and exit")
    p.set_defaults(func=_cmd_suite)


def _cmd_suite(args: argparse.Namespace) -> int:
    from motslam.suite.spec import DEFAULT_SPEC, load_spec

    if args.print_spec:
        print(DEFAULT_SPEC, end="")
        return 0
    if args.out is None:
        raise ValueError("out: motslam suite needs --out DIR")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"workers: expected a positive number, got {args.workers}")
    if args.serial and args.address is not None:
        raise ValueError("address: --serial runs without Ray; give one of --serial, --address")
    spec = load_spec(args.spec, args.kitti_root)
    if not args.serial:
        try:
            import ray  # noqa: F401
        except ImportError as exc:
            raise ImportError("motslam suite needs Ray: pip install motslam[suite]") from exc
    from motslam.suite.runner import run_suite

    command = " ".join(["motslam", *sys.argv[1:]]) if sys.argv[1:2] == ["suite"] else None
    result = run_suite(
        spec,
        args.out,
        workers=args.workers,
        address=args.address,
        serial=args.serial,
        progress=not args.no_progress,
        report_dir=args.report,
        command=command or f"motslam suite {args.spec or ''} --out {args.out}".replace("  ", " "),
    )
    counts = ", ".join(
        f"{result.count(s)} {s}" for s in ("done", "cached", "failed", "skipped") if result.count(s)
    )
    print(f"{len(result.plan.tasks)} tasks: {counts}; {result.wall_s:.1f} s ({result.where})")
    for key, error in result.failures.items():
        print(f"  {result.plan.by_key()[key].label}: {error}", file=sys.stderr)
    where = args.report or result.out
    print(f"wrote {where / 'report.md'} and {where / 'report.html'}")
    return 1 if result.count("failed") or result.count("skipped") else 0


def _file_sets(path: Path, key: str) -> bool:
    """Whether a settings file sets ``key`` at its top level."""
    import yaml

    data = yaml.safe_load(path.read_text())  # JSON is YAML too
    return isinstance(data, dict) and key in data


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``motslam`` command."""
    parser = argparse.ArgumentParser(
        prog="motslam",
        description="MOTSLAM: monocular dynamic visual SLAM with multi-object tracking.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_demo(sub)
    _add_run(sub)
    _add_synth(sub)
    _add_eval(sub)
    _add_eval_tracks(sub)
    _add_plot(sub)
    _add_suite(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``motslam`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, FileNotFoundError, ImportError) as err:
        print(f"motslam {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
