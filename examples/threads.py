"""Several ``System`` s in threads: one per sequence, stepping at the same time.

    python examples/threads.py --sequences 2 --frames 20

``System.step`` releases the GIL while the C++ engine runs, so systems in different threads
track their frames concurrently (each system is used by one thread only). The script runs the
same work serially and then in threads and prints the wall times and how much of the step time
the threads spent inside ``step`` simultaneously. On an idle machine with 2 or more cores the
threaded run is faster; on a busy one the two take about the same wall time, but the overlap
still shows the engines running side by side.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import motslam
from motslam.frame import FrameInput
from motslam.loaders import SequenceLoader
from motslam.sim import generate

Span = tuple[float, float]


def track(camera: motslam.PinholeCamera, frames: list[FrameInput]) -> tuple[str, list[Span]]:
    """Track every frame with a new system; the last state and each step's (start, end)."""
    system = motslam.System(motslam.Config(camera=camera, mode="motslam"))
    spans: list[Span] = []
    state = ""
    for frame in frames:
        t0 = time.perf_counter()
        state = system.step(frame).tracking_state
        spans.append((t0, time.perf_counter()))
    return state, spans


def overlap(a: list[Span], b: list[Span]) -> float:
    """Seconds during which a step of ``a`` and a step of ``b`` ran at the same time."""
    return sum(max(0.0, min(a1, b1) - max(a0, b0)) for a0, a1 in a for b0, b1 in b)


def main() -> None:
    """Render the sequences, track them serially and in threads, print the timings."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sequences", type=int, default=2, help="number of systems")
    parser.add_argument("--frames", type=int, default=20, help="frames per sequence")
    args = parser.parse_args()

    root = Path(tempfile.mkdtemp(prefix="motslam_threads_"))
    work = []
    for k in range(args.sequences):
        seq = generate(
            "static", root / f"seq{k}", frames=args.frames, seed=k, width=621, height=188
        )
        loader = SequenceLoader(seq, frontend="oracle", seed=k)
        work.append((loader.camera, [loader[i] for i in range(len(loader))]))  # in memory

    t0 = time.perf_counter()
    for camera, frames in work:
        track(camera, frames)
    serial = time.perf_counter() - t0

    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=args.sequences) as pool:
        results = list(pool.map(lambda w: track(*w), work))
    threaded = time.perf_counter() - t0

    print(
        f"{args.sequences} systems x {args.frames} frames: serial {serial:.2f} s, "
        f"threads {threaded:.2f} s ({serial / threaded:.2f}x)"
    )
    print("last states:", [state for state, _ in results])
    if len(results) >= 2:
        a, b = results[0][1], results[1][1]
        shorter = min(sum(e - s for s, e in a), sum(e - s for s, e in b))
        print(f"threads 0 and 1 were inside step together {overlap(a, b):.2f} s of {shorter:.2f} s")


if __name__ == "__main__":
    main()
