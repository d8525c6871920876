"""``System.step`` releases the GIL: other Python threads run while the engine works.

A wall-clock "two threads beat serial" check is load-dependent (this 2-core machine is shared;
at a load of ~10 the two take the same time either way), so the release is tested directly:

* a Python thread keeps counting while ``step`` runs (it stops dead during a C call that holds
  the GIL for a second, ``sum`` over a range, the control);
* two threads stepping two systems are inside ``step`` at the same time for most of their
  step time (with the GIL held, one thread's step would exclude the other's).
"""

from __future__ import annotations

import functools
import sys
import threading
import time
from collections.abc import Callable

import pytest

import motslam
from motslam.frame import FrameInput
from motslam.loaders import SequenceLoader
from motslam.sim import generate

FRAMES = 10


@pytest.fixture(scope="module")
def inputs(
    tmp_path_factory: pytest.TempPathFactory,
) -> list[tuple[motslam.PinholeCamera, list[FrameInput]]]:
    out = []
    for seed in (0, 1):
        seq = generate(
            "static",
            tmp_path_factory.mktemp(f"s{seed}"),
            frames=FRAMES,
            seed=seed,
            width=416,
            height=128,
        )
        loader = SequenceLoader(seq, frontend="oracle", seed=seed)
        out.append((loader.camera, [loader[i] for i in range(FRAMES)]))
    return out


@pytest.fixture
def short_switch_interval() -> object:
    """A 0.1 ms GIL switch interval, so a held GIL shows as near-zero counts.

    After a call that holds the GIL returns, the waiting counter runs for one switch interval
    (5 ms by default) before the caller reads the count; on a loaded machine, for up to an OS
    time slice. Hence also a control of at least a second: its boundaries then count for little.
    """
    before = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    yield
    sys.setswitchinterval(before)


def _gil_held_call(min_seconds: float = 1.0) -> Callable[[], object]:
    """A single C call that holds the GIL for at least ``min_seconds`` on this machine."""
    n = 1 << 20
    while True:
        t0 = time.perf_counter()
        sum(range(n))
        if time.perf_counter() - t0 >= min_seconds:
            return functools.partial(sum, range(n))
        n *= 2


def _counts_during(calls: list[Callable[[], object]]) -> tuple[int, float]:
    """Increments a counting thread makes while each call runs (summed), and the calls' time."""
    stop = threading.Event()
    count = [0]

    def counter() -> None:
        while not stop.is_set():
            count[0] += 1

    thread = threading.Thread(target=counter)
    thread.start()
    time.sleep(0.05)
    inside, seconds = 0, 0.0
    try:
        for call in calls:
            before, t0 = count[0], time.perf_counter()
            call()
            seconds += time.perf_counter() - t0
            inside += count[0] - before
    finally:
        stop.set()
        thread.join()
    return inside, seconds


@pytest.mark.usefixtures("short_switch_interval")
def test_a_python_thread_runs_while_step_runs(inputs) -> None:  # type: ignore[no-untyped-def]
    camera, frames = inputs[0]
    system = motslam.System(motslam.Config(camera=camera, mode="motslam"))
    steps, step_s = _counts_during([functools.partial(system.step, f) for f in frames])
    holds, hold_s = _counts_during([_gil_held_call()])
    step_rate, hold_rate = steps / step_s, holds / hold_s
    assert steps > 10_000, (steps, step_s)
    # measured here: 3e6-1e7 counts/s during step, 4e4-9e4/s during the held call (its
    # boundaries) with three other processes on the two cores
    assert step_rate > 10 * hold_rate, (step_rate, hold_rate)


def test_two_systems_step_at_the_same_time(inputs) -> None:  # type: ignore[no-untyped-def]
    spans: list[list[tuple[float, float]]] = [[], []]
    start = threading.Barrier(2)

    def work(k: int) -> None:
        camera, frames = inputs[k]
        system = motslam.System(motslam.Config(camera=camera, mode="motslam"))
        start.wait()
        for f in frames:
            t0 = time.perf_counter()
            system.step(f)
            spans[k].append((t0, time.perf_counter()))

    threads = [threading.Thread(target=work, args=(k,)) for k in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    overlap = sum(max(0.0, min(a1, b1) - max(a0, b0)) for a0, a1 in spans[0] for b0, b1 in spans[1])
    shorter = min(sum(b - a for a, b in s) for s in spans)
    # with the GIL held during step, the two could overlap only at the call boundaries
    assert overlap > 0.5 * shorter, (overlap, shorter)
