"""The suite's cache: one folder per task key, made whole or not at all.

``ROOT/<kind>/<key>/`` holds a task's output and ``done.json`` (its summary, written last). A
task writes into ``<key>.partial-<pid>`` and renames it into place, so a folder with
``done.json`` is complete and an interrupted suite finds every finished task there and redoes
only the others. ``executions.log`` gets one line per task execution (retries included):
what the cache saved is counted from it, not assumed. On a cluster the root must be on a
filesystem every node mounts (tasks check it and say so).
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

DONE = "done.json"
#: The file every worker looks for to know that it sees the driver's cache.
MARKER = "suite-cache"
LOG = "executions.log"


class Cache:
    """The cache folder ``root`` (created)."""

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root).resolve()

    def create(self) -> None:
        """Make the folder and its marker (the driver does this before any task runs)."""
        self.root.mkdir(parents=True, exist_ok=True)
        (self.root / MARKER).write_text("motslam suite cache\n")

    def check_visible(self) -> None:
        """Raise ``ValueError`` when this node does not see the driver's cache folder."""
        if not (self.root / MARKER).is_file():
            raise ValueError(
                f"out: the suite's cache {self.root} is not visible on node "
                f"{socket.gethostname()}; on a cluster --out must be on a filesystem every "
                "node mounts"
            )

    def path(self, key: str) -> Path:
        """The folder of task ``key`` (``<kind>-<hash>``)."""
        return self.root / key.split("-", 1)[0] / key

    def done(self, key: str) -> bool:
        """Whether task ``key`` has finished."""
        return (self.path(key) / DONE).is_file()

    def summary(self, key: str) -> dict[str, Any]:
        """The summary a finished task returned."""
        return dict(json.loads((self.path(key) / DONE).read_text()))

    def clean_partial(self) -> int:
        """Remove what interrupted tasks left; the number of folders removed."""
        n = 0
        for p in self.root.glob("*/*.partial-*"):
            shutil.rmtree(p, ignore_errors=True)
            n += 1
        return n

    def log_execution(self, key: str, label: str) -> None:
        """Append ``time host pid key label`` to the execution log (one write: atomic)."""
        line = f"{time.time():.3f} {socket.gethostname()} {os.getpid()} {key} {label}\n"
        with open(self.root / LOG, "a") as f:
            f.write(line)

    def executions(self) -> list[str]:
        """The keys of every execution logged, in order."""
        path = self.root / LOG
        if not path.is_file():
            return []
        return [line.split()[3] for line in path.read_text().splitlines() if line.strip()]

    @contextmanager
    def staging(self, key: str) -> Iterator[Path]:
        """A fresh folder to write task ``key``'s output into; moved into place when the
        block ends without an error (the block writes ``done.json`` through :meth:`finish`),
        removed when it raises."""
        final = self.path(key)
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = final.parent / f"{key}.partial-{os.getpid()}"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        (tmp / "worker.json").write_text(
            json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "start": time.time()})
        )
        try:
            yield tmp
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        if not (tmp / DONE).is_file():
            shutil.rmtree(tmp, ignore_errors=True)
            raise RuntimeError(f"task {key}: finished without its {DONE}")
        if final.exists():  # the same task finished elsewhere first: same key, same output
            shutil.rmtree(tmp, ignore_errors=True)
            return
        os.replace(tmp, final)

    @staticmethod
    def finish(folder: Path, summary: dict[str, Any]) -> None:
        """Write the summary that marks a staged folder complete."""
        (folder / DONE).write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
