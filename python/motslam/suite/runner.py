"""Running a suite's task graph on Ray (or in this process), with its cache and one progress bar.

:func:`run_suite` builds the plan (:mod:`motslam.suite.plan`), takes every finished task from
the cache, and hands the rest to Ray as their inputs finish: a local Ray on this machine's
cores by default (``workers`` of them), or the cluster at ``address`` (``auto``, or
``ray://HOST:10001`` through Ray Client). Each task reserves one CPU and runs with one thread
per library (:data:`motslam.suite.tasks.THREAD_ENV`). A task whose worker dies is retried
``max_retries`` times by Ray; a task that still fails is reported, the tasks that read it are
skipped, and the rest goes on. Interrupting the driver (Ctrl-C) cancels the running tasks;
the next call resumes from the cache. ``serial=True`` runs the same tasks in order in this
process, without Ray.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from motslam.suite.cache import Cache
from motslam.suite.plan import Plan, Task, build_plan
from motslam.suite.spec import Spec
from motslam.suite.tasks import THREAD_ENV, execute

#: Ready tasks start downstream first, so that started sequences finish before new ones start.
PRIORITY = {"pool": 0, "score": 1, "run": 2, "render": 3}
#: Called after each task ends with (task, status): ``done``, ``failed`` or ``skipped``.
TaskCallback = Callable[[Task, str], None]


@dataclass
class SuiteResult:
    """What a suite call did."""

    out: Path
    plan: Plan
    #: key -> ``cached``, ``done``, ``failed`` or ``skipped``.
    status: dict[str, str]
    #: key -> the task's summary (finished tasks only).
    summaries: dict[str, dict[str, Any]]
    #: key -> the error of a failed task, or the failed task a skipped one read.
    failures: dict[str, str] = field(default_factory=dict)
    wall_s: float = 0.0
    #: Where it ran: ``serial``, ``local`` (with its CPU count) or the address.
    where: str = ""

    def count(self, status: str) -> int:
        """Tasks with ``status``."""
        return sum(s == status for s in self.status.values())


def connect(address: str | None, workers: int | None) -> bool:
    """Connect to Ray unless connected: a local cluster of ``workers`` CPUs (default: the
    machine's cores) or ``address``. True when this call started the connection."""
    import ray

    if ray.is_initialized():
        return False
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no reports leave the machine
    runtime_env = {"env_vars": dict(THREAD_ENV)}
    if address is None:
        # "local": a new Ray of its own, never another session's found on this machine
        ray.init(
            address="local",
            num_cpus=workers or os.cpu_count() or 1,
            include_dashboard=False,
            log_to_driver=False,
            runtime_env=runtime_env,
        )
    else:
        ray.init(address=address, log_to_driver=False, runtime_env=runtime_env)
    return True


def _error(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    last = next((line for line in reversed(text) if line.strip()), type(exc).__name__)
    return f"{type(exc).__name__}: {last.strip()}"


class _Progress:
    """The one bar: tasks done of all, failures in its postfix."""

    def __init__(self, total: int, initial: int, name: str, enabled: bool) -> None:
        on = enabled and sys.stderr.isatty()
        self.bar = tqdm(
            total=total, initial=initial, desc=f"suite {name}", unit="task", disable=not on
        )
        self.failed = 0

    def step(self, status: str) -> None:
        self.failed += status in ("failed", "skipped")
        if self.failed:
            self.bar.set_postfix(failed=self.failed, refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()


def run_suite(
    spec: Spec,
    out: str | os.PathLike[str],
    *,
    workers: int | None = None,
    address: str | None = None,
    serial: bool = False,
    progress: bool = True,
    report: bool = True,
    report_dir: str | os.PathLike[str] | None = None,
    command: str | None = None,
    on_task_done: TaskCallback | None = None,
) -> SuiteResult:
    """Run ``spec`` into ``out`` (``out/cache``, ``out/report.md``, ``out/report.html``).

    Args:
        spec: the suite.
        out: its folder (created; a second call on it reuses its cache).
        workers: tasks at once (default: the cluster's CPUs); the CPUs of a local Ray.
        address: a Ray cluster to join (``auto``, ``ray://...``); None: a local one.
        serial: run in this process without Ray.
        progress: the progress bar (on a terminal).
        report: write the report at the end.
        report_dir: where the report goes (default ``out``).
        command: the command line recorded in the report.
        on_task_done: called after each task ends (tests interrupt through it).
    """
    start = time.perf_counter()
    out_dir = Path(out).resolve()
    cache = Cache(out_dir / "cache")
    cache.create()
    cache.clean_partial()
    plan = build_plan(spec)
    status: dict[str, str] = {}
    summaries: dict[str, dict[str, Any]] = {}
    for t in plan.tasks:
        if cache.done(t.key):
            status[t.key] = "cached"
            summaries[t.key] = cache.summary(t.key)
    result = SuiteResult(out_dir, plan, status, summaries)
    bar = _Progress(len(plan.tasks), len(status), spec.name, progress)
    try:
        if serial:
            result.where = "serial"
            _serial(spec, plan, cache, result, bar, on_task_done)
        else:
            result.where = _on_ray(spec, plan, cache, result, bar, workers, address, on_task_done)
    finally:
        bar.close()
        result.wall_s = time.perf_counter() - start
        _write_status(out_dir, result)
    if report:
        from motslam.suite.report import write_report

        write_report(spec, result, command=command, folder=report_dir)
    return result


def _skip_orphans(pending: list[Task], result: SuiteResult, bar: _Progress) -> list[Task]:
    """Mark the pending tasks that read a failed or skipped task as skipped."""
    changed = True
    while changed:
        changed = False
        for t in list(pending):
            bad = next((d for d in t.deps if result.status.get(d) in ("failed", "skipped")), None)
            if bad is not None:
                result.status[t.key] = "skipped"
                result.failures[t.key] = f"skipped: it reads {result.plan.by_key()[bad].label}"
                pending.remove(t)
                bar.step("skipped")
                changed = True
    return pending


def _ready(pending: list[Task], result: SuiteResult) -> list[Task]:
    ok = ("cached", "done")
    ready = [t for t in pending if all(result.status.get(d) in ok for d in t.deps)]
    return sorted(ready, key=lambda t: PRIORITY[t.kind])


def _finish(
    task: Task,
    summary: dict[str, Any] | None,
    error: BaseException | None,
    result: SuiteResult,
    bar: _Progress,
    on_task_done: TaskCallback | None,
) -> None:
    if error is None:
        assert summary is not None
        result.status[task.key] = "done"
        result.summaries[task.key] = summary
    else:
        result.status[task.key] = "failed"
        result.failures[task.key] = _error(error)
    bar.step(result.status[task.key])
    if on_task_done is not None:
        on_task_done(task, result.status[task.key])


def _serial(
    spec: Spec,
    plan: Plan,
    cache: Cache,
    result: SuiteResult,
    bar: _Progress,
    on_task_done: TaskCallback | None,
) -> None:
    actors: dict[str, Any] | None = None
    pending = [t for t in plan.tasks if t.key not in result.status]
    if spec.networks is not None and any(t.params.get("frontend") == "neural" for t in pending):
        raise ValueError("serial: the neural front-end's networks run as Ray actors; use Ray")
    while pending:
        pending = _skip_orphans(pending, result, bar)
        ready = _ready(pending, result)
        if not ready:
            break
        task = ready[0]
        pending.remove(task)
        inputs = {d: result.summaries[d] for d in task.deps}
        try:
            summary, error = execute(os.fspath(cache.root), task, inputs, actors), None
        except Exception as exc:  # reported with the others; the rest goes on
            summary, error = None, exc
        _finish(task, summary, error, result, bar, on_task_done)


def _on_ray(
    spec: Spec,
    plan: Plan,
    cache: Cache,
    result: SuiteResult,
    bar: _Progress,
    workers: int | None,
    address: str | None,
    on_task_done: TaskCallback | None,
) -> str:
    import ray

    started = connect(address, workers)
    actors: dict[str, Any] = {}
    inflight: dict[Any, Task] = {}
    cpus = 0
    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        limit = max(1, workers or cpus)
        pending = [t for t in plan.tasks if t.key not in result.status]
        if spec.networks is not None and any(t.params.get("frontend") == "neural" for t in pending):
            from motslam.suite.actors import start_actors

            actors = start_actors(spec.networks)
        remote = ray.remote(execute).options(
            num_cpus=1,
            max_retries=spec.max_retries,
            retry_exceptions=spec.retry_exceptions,
        )
        while pending or inflight:
            pending = _skip_orphans(pending, result, bar)
            for task in _ready(pending, result)[: max(0, limit - len(inflight))]:
                inputs = {d: result.summaries[d] for d in task.deps}
                nets = actors if task.params.get("frontend") == "neural" else None
                inflight[remote.remote(os.fspath(cache.root), task, inputs, nets)] = task
                pending.remove(task)
            if not inflight:
                break
            done, _ = ray.wait(list(inflight), num_returns=1)
            for ref in done:
                task = inflight.pop(ref)
                try:
                    summary, error = ray.get(ref), None
                except Exception as exc:  # RayTaskError, WorkerCrashedError after retries
                    summary, error = None, exc
                _finish(task, summary, error, result, bar, on_task_done)
    except KeyboardInterrupt:
        for ref in inflight:
            ray.cancel(ref, force=True)
        raise
    finally:
        if actors:
            from motslam.suite.actors import stop_actors

            stop_actors(actors)
        where = f"ray {address}" if address else f"local ray, {workers or cpus} CPUs"
        if started:
            ray.shutdown()
    return where


def _write_status(out: Path, result: SuiteResult) -> None:
    """``suite.json``: each task's label, status, seconds and host, and the failures."""
    by_key = result.plan.by_key()
    tasks = []
    for key, task in by_key.items():
        s = result.summaries.get(key, {})
        tasks.append(
            {
                "key": key,
                "label": task.label,
                "status": result.status.get(key, "not run"),
                "seconds": s.get("seconds"),
                "host": s.get("host"),
                "error": result.failures.get(key),
            }
        )
    info = {"wall_s": result.wall_s, "where": result.where, "tasks": tasks}
    (out / "suite.json").write_text(json.dumps(info, indent=1) + "\n")
