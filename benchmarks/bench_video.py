"""Frames per second of video decoding through :class:`motslam.loaders.VideoLoader` (PyAV).

Usage:
    .venv/bin/python benchmarks/bench_video.py [--seq DIR] [--frames 300] [--codec libx264]
        [--opencv]

Writes an mp4 of ``--frames`` frames at the frames' size (1242x375 for a KITTI-size sequence
folder given by ``--seq``, e.g. ``motslam synth --scenario urban --frames 50 --out DIR``;
textured noise otherwise), H.264 in 4:4:4 (an odd height has no 4:2:0 form), then decodes it
front to back as ``motslam run`` does and prints frames/s. ``--opencv`` also times OpenCV's
``VideoCapture`` on the same file (the alternative decoder), with its colour conversion.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from motslam.data import Sequence
from motslam.loaders import VideoLoader


def frames_of(seq: Path | None, n: int) -> list[np.ndarray]:
    if seq is not None:
        s = Sequence(seq)
        images = [s.image(i) for i in range(len(s))]
        return [images[k % len(images)] for k in range(n)]
    rng = np.random.default_rng(0)
    base = np.kron(rng.integers(0, 256, (48, 156, 3)), np.ones((8, 8, 1)))[:375, :1242]
    return [np.roll(base, 4 * k, axis=1).astype(np.uint8) for k in range(n)]


def write_mp4(path: Path, frames: list[np.ndarray], codec: str) -> None:
    import av

    h, w = frames[0].shape[:2]
    with av.open(str(path), "w") as container:
        stream = container.add_stream(codec, rate=10)
        stream.width, stream.height = w, h
        stream.pix_fmt = "yuv444p" if h % 2 or w % 2 else "yuv420p"
        for image in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(image, format="rgb24")):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seq", type=Path, default=None)
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--codec", default="libx264")
    parser.add_argument("--opencv", action="store_true")
    args = parser.parse_args()
    frames = frames_of(args.seq, args.frames)
    h, w = frames[0].shape[:2]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mp4"
        write_mp4(path, frames, args.codec)
        t0 = time.perf_counter()
        loader = VideoLoader(path, (700.0, 700.0, w / 2, h / 2))
        t_index = time.perf_counter() - t0
        t0 = time.perf_counter()
        for i in range(len(loader)):
            loader.image(i)
        t_decode = time.perf_counter() - t0
        fps = len(loader) / t_decode
        print(
            f"{w}x{h}, {len(loader)} frames, {args.codec}: index (container timestamps) "
            f"{1000 * t_index:.0f} ms, PyAV decode {fps:.1f} frames/s"
        )
        if args.opencv:
            import cv2

            t0 = time.perf_counter()
            cap = cv2.VideoCapture(str(path))
            n = 0
            while True:
                ok, bgr = cap.read()
                if not ok:
                    break
                cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
                n += 1
            dt = time.perf_counter() - t0
            print(f"OpenCV VideoCapture decode {n / dt:.1f} frames/s ({n} frames)")


if __name__ == "__main__":
    main()
