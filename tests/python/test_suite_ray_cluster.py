"""``motslam suite`` on a 2-node Ray cluster on this machine (``ray.cluster_utils.Cluster``,
loopback only), with the worker of a running task killed: Ray retries the task, the suite
completes, and the retried run scores as the same run made without interruption."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path
from typing import Any

import pytest

ray = pytest.importorskip("ray", reason="the suite runs on Ray (pip install .[suite])")

from ray_fixtures import (  # noqa: E402
    PARTS,
    TINY,
    assert_loopback,
    loopback_env,
    raylets,
    shared_out,
    shutdown_and_check,
)

from motslam.config_file import config_from_dict  # noqa: E402
from motslam.eval import evaluate_results, write_metrics_json  # noqa: E402
from motslam.run import run_sequence  # noqa: E402
from motslam.suite import parse_spec, run_suite  # noqa: E402
from motslam.suite.cache import Cache  # noqa: E402
from motslam.suite.tasks import THREAD_ENV  # noqa: E402

# Another setting than the local tests' (their render is reused, the run is this test's own).
SPEC: dict[str, Any] = {
    **TINY,
    "modes": ["motslam"],
    "config": {"sort": {"max_age": 4}},
    "sequences": [TINY["sequences"][0]],
}


class Killer(threading.Thread):
    """Kills, once, the worker of the first run task caught inside its frame loop.

    The loop starts once ``run_loader`` has made ``out/`` and ends before it writes
    ``trajectory.txt``; a fixed delay instead missed a 10-frame run that had already finished.
    """

    def __init__(self, cache: Cache) -> None:
        super().__init__(daemon=True)
        self.cache = cache
        self.killed: dict[str, Any] = {}
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            for info in self.cache.root.glob("run/*.partial-*/worker.json"):
                out = info.parent / "out"
                if not out.is_dir() or (out / "trajectory.txt").exists():
                    continue
                try:
                    pid = json.loads(info.read_text())["pid"]
                except FileNotFoundError:  # finished and moved into place meanwhile
                    continue
                os.kill(pid, signal.SIGKILL)
                self.killed = {"key": info.parent.name.split(".partial-")[0], "pid": pid}
                return
            time.sleep(0.002)


def test_a_killed_worker_task_is_retried_on_a_two_node_cluster(
    tmp_path_factory: pytest.TempPathFactory, tmp_path: Path
) -> None:
    from ray.cluster_utils import Cluster

    out = shared_out(tmp_path_factory)
    with loopback_env():
        cluster = Cluster(
            initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False}
        )
        started: set[int] = set()
        try:
            cluster.add_node(num_cpus=1)
            ray.init(address=cluster.address, log_to_driver=False,
                     runtime_env={"env_vars": dict(THREAD_ENV)})  # fmt: skip
            started = raylets()
            assert len(ray.nodes()) == 2 and len(started) == 2
            assert_loopback()
            cache = Cache(out / "cache")
            cache.create()
            killer = Killer(cache)
            killer.start()
            res = run_suite(parse_spec(SPEC), out, progress=False, report=False)
            killer.stop.set()
            killer.join()
        finally:
            shutdown_and_check(started, cluster.shutdown)
    assert killer.killed, "no run task was killed"
    assert res.count("done") + res.count("cached") == len(res.plan.tasks), res.failures
    key = killer.killed["key"]
    # the killed run was executed twice (Ray's retry), by another worker the second time
    assert cache.executions().count(key) == 2
    assert res.summaries[key]["pid"] != killer.killed["pid"]
    # ... and scores as the same run made without interruption
    run = res.plan.by_key()[key]
    seq = cache.root / res.summaries[run.deps[0]]["seq"]
    direct_dir = tmp_path / "direct"
    run_sequence(seq, direct_dir, frontend="oracle", mode="motslam", seed=0, progress=False,
                 evaluate=False, config=config_from_dict(SPEC["config"]))  # fmt: skip
    direct = evaluate_results(direct_dir, seq, classes=["Car"], write=False)
    direct = json.loads(write_metrics_json(tmp_path / "m.json", direct).read_text())
    score = next(t for t in res.plan.of_kind("score") if t.deps == (key,))
    suite = json.loads((cache.path(score.key) / "metrics.json").read_text())
    assert direct["trajectory"] is not None and direct["tracking"]
    for part in PARTS:
        assert suite[part] == direct[part], part
