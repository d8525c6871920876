"""The neural front-end's prefetch pipeline: each network on its own worker thread, ahead of
the engine by a bounded number of frames.

:class:`NeuralFrontend` (``prefetch > 0``) hands each frame to a :class:`FramePipeline`: one
reader thread loads the image, then every network runs on its own single-thread executor, so
the three networks of a frame run at the same time, and frames ``t+1 .. t+prefetch`` run
while the engine steps frame ``t``. Threads rather than processes: torch releases the GIL
inside its operators and ``System.step`` releases it too, and measured on this CPU the three
networks side by side ran as fast in threads as in processes (docs/experiments.md, "Neural
pipeline"), without copying images and masks between processes.

Each worker sets its own torch thread count (torch's OpenMP thread count is per calling
thread); :func:`split_threads` divides the cores among the networks in proportion to their
cost. A failure in a worker (an unreadable image, a network error) is kept as that frame's
result and raised when the frame is asked for, so a bad frame is skipped exactly as without
prefetch, and the frames after it still come.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

#: CPU seconds per frame of each network at 1242x375 with one torch thread, measured by
#: benchmarks/bench_nets.py (docs/experiments.md, "Neural pipeline"): the weights of
#: :func:`split_threads`.
NETWORK_COST: dict[str, float] = {"maskrcnn": 3.4, "dd3d": 1.7, "bts": 5.0}


def split_threads(
    names: list[str], total: int | None = None, cost: Mapping[str, float] | None = None
) -> dict[str, int]:
    """Torch threads per network: ``total`` (default: the CPU count) divided in proportion to
    ``cost`` (default :data:`NETWORK_COST`), at least one each, so that on a machine with
    enough cores every network takes about the same wall time per frame.

    With no more cores than networks, every network gets all ``total`` threads and the
    operating system shares the cores: a network waiting for the engine then leaves its cores
    to the others instead of idling one (measured in docs/experiments.md, "Neural pipeline").
    """
    if not names:
        return {}
    total = (os.cpu_count() or 1) if total is None else int(total)
    if total < 1:
        raise ValueError(f"threads: expected a positive total, got {total}")
    if total <= len(names):
        return {n: total for n in names}
    weights = {n: float((cost or NETWORK_COST).get(n, 1.0)) for n in names}
    out = {n: 1 for n in names}
    # Largest-remainder on the threads beyond the first of each: the slowest network first.
    spare = total - len(names)
    if spare > 0:
        whole = sum(weights.values())
        shares = {n: total * w / whole - 1.0 for n, w in weights.items()}
        for n in names:
            add = max(0, min(spare, int(shares[n])))
            out[n] += add
            spare -= add
        for n in sorted(names, key=lambda k: shares[k] - int(shares[k]), reverse=True):
            if spare <= 0:
                break
            out[n] += 1
            spare -= 1
    return out


#: How much lower the priority of the networks off the critical path is (:func:`lower_priorities`).
NICE_INCREMENT = 5


def lower_priorities(names: list[str], threads: Mapping[str, int]) -> dict[str, int]:
    """Nice increments of the workers: where the workers' threads and the engine's outnumber
    the cores, every network but the costliest runs at nice +5 (Linux, where a thread has its
    own nice value),
    so that the slowest stage, which sets the frame rate, does not wait for a core while
    networks with time to spare hold it; else none."""
    cores = os.cpu_count() or 1
    if not names or sys.platform != "linux" or sum(threads.values()) + 1 <= cores:
        return {}
    slowest = max(names, key=lambda n: NETWORK_COST.get(n, 1.0))
    return {n: NICE_INCREMENT for n in names if n != slowest}


def _init_worker(threads: int | None, nice: int) -> None:
    if threads is not None:
        import torch

        torch.set_num_threads(threads)
    if nice:
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + nice)


class FramePipeline:
    """Frames ``start .. stop-1`` through ``read`` and the ``stages``, at most ``prefetch``
    frames ahead of the one last handed out.

    Args:
        read: frame index -> the stages' input (runs on the reader thread).
        stages: name -> function of the input (each on its own thread, frames in order).
        start, stop: the frames, in order.
        prefetch: how many frames after the one last handed out may be in flight (>= 1).
        threads: torch threads of each stage's worker (None: the stage's thread inherits
            torch's current count).
        nice: nice increment of each stage's worker thread (Linux; :func:`lower_priorities`).

    :meth:`get` must be called with ``start, start+1, ...`` in order; :meth:`close` cancels
    what has not started, waits for what has, and joins every worker.
    """

    def __init__(
        self,
        read: Callable[[int], Any],
        stages: Mapping[str, Callable[[Any], Any]],
        start: int,
        stop: int,
        prefetch: int,
        threads: Mapping[str, int] | None = None,
        nice: Mapping[str, int] | None = None,
    ) -> None:
        if prefetch < 1:
            raise ValueError(f"prefetch: expected at least 1 for a pipeline, got {prefetch}")
        self._read = read
        self._stages = dict(stages)
        self.next = start
        self._stop = stop
        self._prefetch = prefetch
        self._issued = start
        self._futures: dict[int, dict[str, Future[Any]]] = {}
        self._closed = False
        self._lock = threading.Lock()
        self._reader = ThreadPoolExecutor(1, thread_name_prefix="motslam-read")
        self._workers: dict[str, ThreadPoolExecutor] = {}
        for name in self._stages:
            count = None if threads is None else threads.get(name)
            self._workers[name] = ThreadPoolExecutor(
                1,
                thread_name_prefix=f"motslam-{name}",
                initializer=_init_worker,
                initargs=(None if count is None else int(count), int((nice or {}).get(name, 0))),
            )

    def _issue_until(self, last: int) -> None:
        while self._issued <= min(last, self._stop - 1):
            i = self._issued
            image = self._reader.submit(self._read, i)
            self._futures[i] = {
                name: pool.submit(_after, image, self._stages[name])
                for name, pool in self._workers.items()
            }
            self._issued += 1

    def accepts(self, i: int) -> bool:
        """Whether :meth:`get` takes frame ``i``: the next frame, or one of the ``prefetch``
        after it (the frames between are dropped: a frame skipped before its networks were
        asked for)."""
        return not self._closed and self.next <= i <= self.next + self._prefetch and i < self._stop

    def get(self, i: int) -> dict[str, Any]:
        """Every stage's output of frame ``i`` (see :meth:`accepts`); the first failure among
        the reader and the stages is raised instead (and frame ``i`` is done with)."""
        with self._lock:
            if self._closed:
                raise RuntimeError("pipeline: closed")
            if not self.accepts(i):
                raise ValueError(f"frame: the pipeline is at frame {self.next}, got {i}")
            self._issue_until(i + self._prefetch)
            for dropped in range(self.next, i):
                for future in self._futures.pop(dropped).values():
                    future.cancel()  # (a call already running finishes, unused)
            futures = self._futures.pop(i)
            self.next = i + 1
        # Waiting on every stage before raising keeps a failed frame from overlapping the next.
        errors: list[BaseException] = []
        outputs: dict[str, Any] = {}
        for name, future in futures.items():
            try:
                outputs[name] = future.result()
            except Exception as err:  # noqa: BLE001 (re-raised below, the first one)
                errors.append(err)
        if errors:
            raise errors[0]
        return outputs

    @property
    def threads(self) -> list[threading.Thread]:
        """The worker threads started so far (for tests: none is alive after :meth:`close`)."""
        pools = [self._reader, *self._workers.values()]
        return [t for pool in pools for t in getattr(pool, "_threads", ())]

    def close(self) -> None:
        """Cancel the frames not started, wait for the calls running, join every worker."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        for pool in (*self._workers.values(), self._reader):
            pool.shutdown(wait=True, cancel_futures=True)
        self._futures.clear()


def _after(image: Future[Any], stage: Callable[[Any], Any]) -> Any:
    """``stage`` of the reader's output (the reader's failure passes through as it is)."""
    return stage(image.result())
