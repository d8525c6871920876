"""Frames per second of ``motslam run --frontend neural`` with and without prefetch, against
the slowest stage alone, with 1, 2 and 3 networks (random weights) at KITTI size.

Usage:
    .venv/bin/python benchmarks/bench_neural_pipeline.py [--width 1242] [--height 375]
        [--frames 4] [--prefetch 2] [--threads N] [--sets maskrcnn;maskrcnn,dd3d;...]
        [--compare-processes [--no-table]]

A synthetic ``urban`` sequence of ``frames + 1`` frames is rendered at the given size; per set
of networks, :func:`motslam.run.run_loader` runs over it with ``prefetch=0`` (the networks one
after another, then the engine) and with ``prefetch`` (each network on its own worker thread,
:mod:`motslam.frontends.neural_pipeline`). A run's period is the wall time between the first
and the last frame's step divided by ``frames`` (the first frame, which fills the pipeline, is
left out). Each stage alone: every network on the same frames in one thread with the torch
threads it gets in the pipeline, and ``System.step`` over the frames the run made. Printed:
each stage alone (ms/frame), the two runs (ms/frame, frames/s), ``ratio`` = pipelined period /
slowest stage alone (the target is at most 1.15), ``bound`` = the best ratio this many cores
allow: max(1, CPU time of all stages / cores / CPU time of the slowest), and ``cores`` = the
cores the process kept busy in each run (its CPU time over the wall time: below the CPU count
on a machine shared with other jobs, which then bounds the ratio instead), and ``busy`` = the
share of the pipelined run's timed wall time in which the slowest network was computing (1:
the pipeline never left it waiting, whatever the machine's load).

``--compare-processes`` measures what chose threads over processes: the networks of the
largest set run side by side on the same frames in threads and then in processes (one
network per process, torch threads as in the pipeline), wall time per frame.

Mask R-CNN runs as in bench_nets.py (``score_threshold=0``, ``max_detections=20``), and the
merge keeps every detection, so its mask head and the engine see a busy frame.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torchvision  # noqa: F401  (before motslam.sim's EGL context, see motslam.frontends.make)

import motslam.sim
from motslam.data import Sequence
from motslam.frame import FrameInput
from motslam.frontends.merge import MergeConfig
from motslam.frontends.neural import NETWORKS, NeuralFrontend
from motslam.frontends.neural_pipeline import split_threads
from motslam.run import run_loader
from motslam.system import Config, System


def build(name: str) -> Any:
    """A random-weight network (the weights do not change the cost)."""
    torch.manual_seed(0)
    if name == "maskrcnn":
        from motslam.nets.maskrcnn import MaskRCNN

        return MaskRCNN(random_init=True, score_threshold=0.0, max_detections=20)
    if name == "dd3d":
        from motslam.nets.dd3d import DD3D

        return DD3D(random_init=True)
    from motslam.nets.bts import BTS

    return BTS(random_init=True)


def call_of(name: str, net: Any, K: np.ndarray) -> Callable[[np.ndarray], Any]:
    if name == "bts":
        return lambda image: net.predict(image, float(K[0, 0]))
    if name == "dd3d":
        return lambda image: net.detect(image, K)
    return lambda image: net.detect(image)


def alone_ms(
    call: Callable[[np.ndarray], Any], images: list[np.ndarray], threads: int
) -> tuple[float, float]:
    """Median wall and process-CPU ms of ``call`` over ``images`` in a fresh thread with
    ``threads`` torch threads (after one warm-up call), as the pipeline's worker runs it."""
    wall: list[float] = []
    cpu: list[float] = []

    def work() -> None:
        torch.set_num_threads(threads)
        with torch.inference_mode():
            call(images[0])
            for image in images[1:]:
                start, start_cpu = time.perf_counter(), time.process_time()
                call(image)
                wall.append(1000.0 * (time.perf_counter() - start))
                cpu.append(1000.0 * (time.process_time() - start_cpu))

    worker = threading.Thread(target=work)
    worker.start()
    worker.join()
    return statistics.median(wall), statistics.median(cpu)


def run_period_ms(front: NeuralFrontend, out: Path) -> tuple[float, float, list[FrameInput]]:
    """ms per frame of a whole run (first frame excluded), the cores the process kept busy
    meanwhile (process CPU time / wall time), and the frames it stepped."""
    done: list[tuple[float, float]] = []
    frames: list[FrameInput] = []

    def on_step(i: int, frame: FrameInput, *_: Any) -> None:
        done.append((time.perf_counter(), time.process_time()))
        frames.append(frame)

    run_loader(front, out, mode="motslam", progress=False, evaluate=False, on_step=on_step)
    wall = done[-1][0] - done[0][0]
    return 1000.0 * wall / (len(done) - 1), (done[-1][1] - done[0][1]) / wall, frames


def engine_ms(frames: list[FrameInput], camera: Any) -> float:
    """Median ms of ``System.step`` over the frames (motslam mode), the first left out."""
    cfg = Config()
    cfg.camera = camera
    cfg.mode = "motslam"
    system = System(cfg)
    times = []
    for frame in frames:
        start = time.perf_counter()
        system.step(frame)
        times.append(1000.0 * (time.perf_counter() - start))
    return statistics.median(times[1:])


def _process_worker(name: str, images: list[np.ndarray], K: np.ndarray, threads: int) -> float:
    torch.set_num_threads(threads)
    call = call_of(name, build(name), K)
    with torch.inference_mode():
        call(images[0])
        start = time.perf_counter()
        for image in images[1:]:
            call(image)
    return time.perf_counter() - start


def compare_processes(
    names: list[str], images: list[np.ndarray], K: np.ndarray, threads: dict[str, int]
) -> None:
    """The networks side by side in threads, then in processes: wall ms per frame."""
    n = len(images) - 1
    calls = {name: call_of(name, build(name), K) for name in names}
    barrier = threading.Barrier(len(names) + 1)
    spans: dict[str, float] = {}

    def work(name: str) -> None:
        torch.set_num_threads(threads[name])
        with torch.inference_mode():
            calls[name](images[0])
            barrier.wait()
            start = time.perf_counter()
            for image in images[1:]:
                calls[name](image)
            spans[name] = time.perf_counter() - start

    pool = [threading.Thread(target=work, args=(name,)) for name in names]
    for t in pool:
        t.start()
    barrier.wait()
    start = time.perf_counter()
    for t in pool:
        t.join()
    threads_ms = 1000.0 * (time.perf_counter() - start) / n
    # each process times its own frames after its warm-up (its start-up is left out)
    with mp.get_context("spawn").Pool(len(names)) as procs:
        results = [
            procs.apply_async(_process_worker, (name, images, K, threads[name])) for name in names
        ]
        proc_spans = [r.get() for r in results]
    processes_ms = 1000.0 * max(proc_spans) / n
    print(
        f"side by side, {'+'.join(names)}: threads {threads_ms:.0f} ms/frame "
        f"(per network {', '.join(f'{k} {1000 * v / n:.0f}' for k, v in spans.items())}), "
        f"processes {processes_ms:.0f} ms/frame; processes/threads "
        f"{processes_ms / threads_ms:.2f}",
        flush=True,
    )


def main() -> None:
    """Parse the arguments, run every set of networks, print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--width", type=int, default=1242)
    parser.add_argument("--height", type=int, default=375)
    parser.add_argument("--frames", type=int, default=4, help="timed frames (one more is run)")
    parser.add_argument("--prefetch", type=int, default=2)
    parser.add_argument("--threads", type=int, default=None, help="total (default: CPU count)")
    parser.add_argument("--sets", default="bts;maskrcnn,bts;maskrcnn,dd3d,bts")
    parser.add_argument("--compare-processes", action="store_true")
    parser.add_argument("--no-table", action="store_true", help="only --compare-processes")
    parser.add_argument(
        "--no-nice", action="store_true", help="no lower priority off the critical path"
    )
    args = parser.parse_args()
    if args.frames < 2:
        parser.error("--frames: expected at least 2")
    sets = [[n.strip() for n in s.split(",") if n.strip()] for s in args.sets.split(";")]
    for names in sets:
        if not names or any(n not in NETWORKS for n in names):
            parser.error(f"--sets: expected networks among {NETWORKS}, got {names}")
    cores = os.cpu_count() or 1
    total = args.threads or cores

    with tempfile.TemporaryDirectory() as tmp:
        root = motslam.sim.generate(
            "urban",
            Path(tmp) / "seq",
            frames=args.frames + 1,
            width=args.width,
            height=args.height,
        )
        seq = Sequence(root)
        images = [seq.image(i) for i in range(len(seq))]
        images = [im if im.ndim == 3 else np.repeat(im[:, :, None], 3, axis=2) for im in images]
        K = np.asarray(seq.camera.K(), np.float64)
        print(
            f"torch {torch.__version__}, {cores} CPUs, load {os.getloadavg()[0]:.1f}; "
            f"{args.width}x{args.height}, {args.frames} timed frames, prefetch {args.prefetch}",
            flush=True,
        )
        if args.compare_processes:
            names = max(sets, key=len)
            compare_processes(names, images, K, split_threads(names, total))
        if args.no_table:
            return
        header = (
            f"{'networks':<20} {'threads':<18} {'niced':<10} {'alone ms (each stage)':<44} "
            f"{'sequential':>16} {'pipelined':>16} {'cores':>9} {'busy':>5} "
            f"{'ratio':>6} {'bound':>6}"
        )
        print(header, flush=True)
        merge = MergeConfig(score_threshold=0.0, iou_threshold=0.0)
        for names in sets:
            threads = split_threads(names, total)
            nets = {name: build(name) for name in names}
            measured = {
                name: alone_ms(call_of(name, nets[name], K), images, threads[name])
                for name in names
            }
            alone = {name: wall for name, (wall, _) in measured.items()}
            periods: dict[int, float] = {}
            busy: dict[int, float] = {}
            frames: list[FrameInput] = []
            for prefetch in (0, args.prefetch):
                front = NeuralFrontend(seq, merge=merge, prefetch=prefetch, threads=threads, **nets)
                if args.no_nice:
                    front.nice = {}
                if prefetch == 0:
                    torch.set_num_threads(total)
                out = Path(tmp) / f"out{prefetch}"
                periods[prefetch], busy[prefetch], frames = run_period_ms(front, out)
            # how much of the timed frames' wall time the slowest network was computing
            # (1 = it never waited for input or a core the pipeline could have given it)
            critical = max(names, key=lambda n: alone[n])
            critical_busy = sum(front.timings_ms[critical][1:]) / (
                periods[args.prefetch] * args.frames
            )
            alone["engine"] = engine_ms(frames, seq.camera)
            slowest = max(alone.values())
            # the bound in CPU time, which the other jobs on a shared machine do not inflate
            cpu = {name: c for name, (_, c) in measured.items()}
            cpu["engine"] = alone["engine"]
            bound = max(1.0, sum(cpu.values()) / cores / max(cpu.values()))
            piped = periods[args.prefetch]
            print(
                f"{'+'.join(names):<20} "
                f"{','.join(f'{n[:4]}={threads[n]}' for n in names):<18} "
                f"{','.join(n[:4] for n in front.nice) or '-':<10} "
                f"{', '.join(f'{k} {v:.0f}' for k, v in alone.items()):<44} "
                f"{periods[0]:>7.0f} {1000 / periods[0]:>4.2f}/s "
                f"{piped:>7.0f} {1000 / piped:>4.2f}/s "
                f"{busy[0]:>4.2f}/{busy[args.prefetch]:>4.2f} {critical_busy:>5.2f} "
                f"{piped / slowest:>6.2f} {bound:>6.2f}",
                flush=True,
            )
            del nets


if __name__ == "__main__":
    main()
