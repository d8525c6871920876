"""Ray on the loopback only, for the suite's tests.

By default Ray binds to the machine's network address; with
``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0`` every node, worker and object store of a local cluster
uses 127.0.0.1 (checked with ray 2.60.0). Ray reads the variable when it is imported
(``ray._private.ray_constants.ENABLE_RAY_CLUSTER``), so :func:`loopback_env` sets both the
variable (for the processes a cluster starts) and the constant (for this one, which imported
Ray at collection), and turns Ray's usage reports off; :func:`assert_loopback` checks every
node, and
:func:`raylets` lists the raylet processes so a test can check that none outlives it.
"""

from __future__ import annotations

import os
import subprocess
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

LOOPBACK = "127.0.0.1"
#: The suite tests' spec: two short, small sequences.
W, H, FRAMES = 416, 128, 10
TINY: dict[str, Any] = {
    "name": "tiny",
    "width": W,
    "height": H,
    "modes": ["rgbd", "motslam"],
    "config": {"sort": {"max_age": 6}},
    "sequences": [
        {"scenario": "urban", "frames": FRAMES, "seeds": [0]},
        {"scenario": "parked", "frames": FRAMES, "seeds": [0]},
    ],
}
#: The parts of metrics.json the tests compare.
PARTS = ("trajectory", "tracking", "detection", "kitti_mot", "score_sweep", "hota")

ENV = {
    "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",
    "RAY_USAGE_STATS_ENABLED": "0",
}


@contextmanager
def loopback_env() -> Iterator[None]:
    """The environment of a loopback-only Ray, restored afterwards."""
    from ray._private import ray_constants

    with pytest.MonkeyPatch.context() as mp:
        for k, v in ENV.items():
            mp.setenv(k, v)
        mp.setattr(ray_constants, "ENABLE_RAY_CLUSTER", False)
        yield


def assert_loopback() -> None:
    """The cluster's GCS and every node of it are on 127.0.0.1."""
    import ray

    gcs = ray.get_runtime_context().gcs_address
    assert gcs.rsplit(":", 1)[0] == LOOPBACK, gcs
    nodes = ray.nodes()
    assert nodes
    assert all(n["NodeManagerAddress"] == LOOPBACK for n in nodes), [
        n["NodeManagerAddress"] for n in nodes
    ]


def _parent(pid: int) -> int:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return 0
    return int(stat.rsplit(")", 1)[1].split()[1])


def raylets() -> set[int]:
    """The process ids of the raylets this test process started (its descendants; another
    session's Ray on the same machine is not counted)."""
    out = subprocess.run(["pgrep", "raylet"], capture_output=True, text=True).stdout
    mine = set()
    for pid in (int(p) for p in out.split()):
        q = pid
        while q > 1:
            q = _parent(q)
            if q == os.getpid():
                mine.add(pid)
                break
    return mine


def alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie does not)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def shutdown_and_check(started: set[int], stop: Callable[[], None] | None = None) -> None:
    """Disconnect from Ray, call ``stop`` (a ``Cluster``'s shutdown), and check that none of
    the raylets ``started`` is left, nor any other raylet of this process."""
    import time

    import ray

    ray.shutdown()
    if stop is not None:
        stop()
    deadline = time.monotonic() + 20.0
    left = lambda: {p for p in started if alive(p)} | raylets()  # noqa: E731
    while left() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not left(), f"raylets outlive the test: {left()}"


def local_ray(num_cpus: int) -> set[int]:
    """Start a local Ray of ``num_cpus`` CPUs on the loopback (call inside loopback_env);
    its raylets."""
    import ray

    assert os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] == "0"
    from motslam.suite.tasks import THREAD_ENV

    ray.init(
        address="local",
        num_cpus=num_cpus,
        include_dashboard=False,
        log_to_driver=False,
        runtime_env={"env_vars": dict(THREAD_ENV)},
    )
    started = raylets()
    try:
        assert started, "no raylet found for the local Ray"
        assert_loopback()
    except AssertionError:
        shutdown_and_check(started)
        raise
    return started


def shared_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The suite folder the suite tests of a session share: renders are the slow tasks, and
    a test that needs one another test made takes it from the cache."""
    return tmp_path_factory.getbasetemp() / "suite-shared"
