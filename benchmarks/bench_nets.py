"""CPU milliseconds per frame of the three networks (random weights) at KITTI size.

Usage:
    .venv/bin/python benchmarks/bench_nets.py [--width 1242] [--height 375] [--threads 2]
        [--repeats 3] [--scales 1.0,0.75,0.5] [--networks maskrcnn,dd3d,bts]
        [--memory-formats contiguous,channels_last] [--proposals 1000]
        [--backends eager,compile,onnxruntime]

Each network is built with random weights (``random_init=True``; the weights do not change
the cost of the convolutions) and run under ``torch.inference_mode`` on a noise image with
``torch.set_num_threads(threads)``, once to warm up and then ``repeats`` times. Printed: the
median and the minimum wall-clock time and the median process CPU time (all threads; on a busy
machine the CPU time of a one-thread run is the figure least disturbed by other jobs), per
input scale (the networks' ``input_scale`` option: the image is resized by that factor before
the network, outputs come back at full size), per memory format (contiguous NCHW or
channels-last), per backend of the convolutional trunk (eager PyTorch, ``torch.compile``, an
ONNX Runtime session: benchmarks/net_backends.py; the warm-up call compiles or exports, and
is not timed) and, for Mask R-CNN, per number of RPN proposals.

Mask R-CNN's cost depends on how many detections reach the mask head: it runs with
``score_threshold=0`` and ``max_detections=20`` (about a busy KITTI frame) and ``--proposals``
RPN proposals (default 1000, torchvision's). Networks that do not import yet are skipped with
a message.
"""

from __future__ import annotations

import argparse
import itertools
import os
import platform
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from net_backends import BACKENDS, accelerate

#: KITTI's camera-2 intrinsics (sequence 0000 of the tracking benchmark).
KITTI_K = np.array([[721.5377, 0.0, 609.5593], [0.0, 721.5377, 172.854], [0.0, 0.0, 1.0]])


def _maskrcnn(scale: float, channels_last: bool, proposals: int) -> tuple[Any, Callable[..., Any]]:
    from motslam.nets.maskrcnn import MaskRCNN

    net = MaskRCNN(
        random_init=True,
        score_threshold=0.0,
        max_detections=20,
        proposals=proposals,
        input_scale=scale,
        channels_last=channels_last,
    )
    return net, net.detect


def _dd3d(scale: float, channels_last: bool, proposals: int) -> tuple[Any, Callable[..., Any]]:
    from motslam.nets.dd3d import DD3D

    net = DD3D(random_init=True, input_scale=scale, channels_last=channels_last)
    return net, lambda image: net.detect(image, KITTI_K)


def _bts(scale: float, channels_last: bool, proposals: int) -> tuple[Any, Callable[..., Any]]:
    from motslam.nets.bts import BTS

    net = BTS(random_init=True, input_scale=scale, channels_last=channels_last)
    return net, lambda image: net.predict(image, float(KITTI_K[0, 0]))


BUILDERS: dict[str, Callable[[float, bool, int], tuple[Any, Callable[..., Any]]]] = {
    "maskrcnn": _maskrcnn,
    "dd3d": _dd3d,
    "bts": _bts,
}


def time_call(
    call: Callable[[np.ndarray], Any], image: np.ndarray, repeats: int
) -> tuple[list[float], list[float]]:
    """Wall-clock and process-CPU milliseconds of ``repeats`` calls after one warm-up call."""
    with torch.inference_mode():
        call(image)
        wall, cpu = [], []
        for _ in range(repeats):
            start, start_cpu = time.perf_counter(), time.process_time()
            call(image)
            wall.append(1000.0 * (time.perf_counter() - start))
            cpu.append(1000.0 * (time.process_time() - start_cpu))
    return wall, cpu


def main() -> None:
    """Parse the arguments, time every network/scale/format, print a table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--width", type=int, default=1242)
    parser.add_argument("--height", type=int, default=375)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--scales", default="1.0,0.75,0.5")
    parser.add_argument("--networks", default="maskrcnn,dd3d,bts")
    parser.add_argument("--memory-formats", default="contiguous,channels_last")
    parser.add_argument("--proposals", default="1000", help="Mask R-CNN's RPN proposals")
    parser.add_argument("--backends", default="eager")
    args = parser.parse_args()

    torch.set_num_threads(args.threads)
    scales = [float(s) for s in args.scales.split(",")]
    formats = [f.strip() for f in args.memory_formats.split(",")]
    for f in formats:
        if f not in ("contiguous", "channels_last"):
            parser.error(f"--memory-formats: expected contiguous or channels_last, got {f!r}")
    backends = [b.strip() for b in args.backends.split(",")]
    for b in backends:
        if b not in BACKENDS:
            parser.error(f"--backends: expected names among {BACKENDS}, got {b!r}")
    proposal_counts = [int(n) for n in args.proposals.split(",")]
    image = (np.random.default_rng(0).random((args.height, args.width, 3)) * 255).astype(np.uint8)
    print(
        f"torch {torch.__version__}, {args.threads} threads, {platform.processor() or 'cpu'}, "
        f"{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}; "
        f"image {args.width}x{args.height}, {args.repeats} runs after 1 warm-up"
    )
    print(
        f"{'network':<10} {'scale':>5} {'format':<14} {'backend':<12} {'props':>5} "
        f"{'median ms':>10} {'min ms':>10} {'cpu ms':>10}"
    )
    for name in [n.strip() for n in args.networks.split(",")]:
        builder = BUILDERS.get(name)
        if builder is None:
            print(f"{name:<10} skipped: unknown network (expected one of {sorted(BUILDERS)})")
            continue
        counts = proposal_counts if name == "maskrcnn" else [proposal_counts[0]]
        try:
            for scale, fmt, backend, proposals in itertools.product(
                scales, formats, backends, counts
            ):
                torch.manual_seed(0)
                net, call = builder(scale, fmt == "channels_last", proposals)
                accelerate(name, net, backend)
                wall, cpu = time_call(call, image, args.repeats)
                print(
                    f"{name:<10} {scale:>5.2f} {fmt:<14} {backend:<12} "
                    f"{proposals if name == 'maskrcnn' else '':>5} "
                    f"{statistics.median(wall):>10.0f} {min(wall):>10.0f} "
                    f"{statistics.median(cpu):>10.0f}",
                    flush=True,
                )
                del net, call
        except ImportError as exc:
            print(f"{name:<10} skipped: does not import yet ({exc})")


if __name__ == "__main__":
    main()
