"""The task graph of a spec: render, run, score and pool tasks, each named by a cache key.

* ``render``: one sequence folder per scenario or replay and seed (a ``source`` needs none);
* ``run``: ``motslam run`` of one rendered sequence (or source) in one mode with one
  front-end (``mono``: the images only, once per sequence and seed);
* ``score``: ``motslam eval`` of one run, and the raw input detections' AP;
* ``pool``: the ``motslam``-mode runs of one sequence and front-end pooled over their seeds,
  and of all sequences per front-end (KITTI scores a set: AP, MOTA and HOTA of the union).

A key is a hash of everything that makes the task's output: its kind and parameters (the
inputs: scenario, seed, frames, image size, the digest of the KITTI files a replay reads or of
a source's files; the full ``Config`` after the spec's overrides; the networks), the keys of
the tasks it reads, and ``motslam.__version__``. Equal keys, equal outputs, so a re-run does
only the tasks whose keys changed.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import motslam
from motslam.config_file import config_from_dict, config_to_dict
from motslam.suite.spec import NetworkSpec, SequenceSpec, Spec

KINDS = ("render", "run", "score", "pool")


@dataclass(frozen=True)
class Task:
    """One node of the graph."""

    kind: str
    key: str
    label: str
    params: dict[str, Any]
    deps: tuple[str, ...] = ()


@dataclass
class Plan:
    """The tasks in an order where every task follows the ones it reads."""

    tasks: list[Task] = field(default_factory=list)

    def by_key(self) -> dict[str, Task]:
        """Task of each key."""
        return {t.key: t for t in self.tasks}

    def add(self, task: Task) -> Task:
        """Append ``task`` unless a task of the same key is already there; the one kept."""
        known = self.by_key().get(task.key)
        if known is not None:
            return known
        self.tasks.append(task)
        return task

    def of_kind(self, kind: str) -> list[Task]:
        """The tasks of one kind, in plan order."""
        return [t for t in self.tasks if t.kind == kind]


def task_key(kind: str, params: dict[str, Any], deps: tuple[str, ...] = ()) -> str:
    """The cache key of a task (module docstring)."""
    blob = json.dumps(
        {"kind": kind, "params": params, "deps": list(deps), "version": motslam.__version__},
        sort_keys=True,
        default=str,
    )
    return f"{kind}-{hashlib.sha256(blob.encode()).hexdigest()[:20]}"


def files_digest(paths: list[Path], contents: bool = True) -> str:
    """A hash of files: their bytes (``contents``) or their names, sizes and times."""
    h = hashlib.sha256()
    for p in sorted(paths):
        h.update(os.fspath(p).encode())
        if not p.is_file():
            h.update(b"missing")
        elif contents:
            h.update(p.read_bytes())
        else:
            st = p.stat()
            h.update(f"{st.st_size} {st.st_mtime_ns}".encode())
    return h.hexdigest()[:20]


def replay_files(kitti_root: Path, seq: str) -> list[Path]:
    """The files :func:`motslam.sim.generate` reads for a replay of ``seq``."""
    files = [kitti_root / d / f"{seq}.txt" for d in ("label_02", "oxts", "calib")]
    for det in ("rrc_2d_dets", "pointrcnn_dets"):
        files += sorted((kitti_root / det).glob(f"*/{seq}.txt"))
    if seq == "0002":
        files += sorted((kitti_root / "fcos3d_mono3d_dets_0002").glob("*.txt"))
    return files


def source_digest(source: Path, options: dict[str, Any]) -> str:
    """A hash of a recording's files by name, size and time (images are too many to read)."""
    paths = [p for p in source.rglob("*") if p.is_file()] if source.is_dir() else [source]
    for key in ("detections", "masks", "calib"):
        if key in options:
            q = Path(options[key])
            paths += [p for p in q.rglob("*") if p.is_file()] if q.is_dir() else [q]
    return files_digest(paths, contents=False)


def network_digest(net: NetworkSpec) -> dict[str, Any]:
    """What makes the networks' outputs: names, checkpoint bytes (or the random seed), options."""
    from motslam.frontends.neural import WEIGHT_FILES

    out: dict[str, Any] = {"networks": list(net.networks), "options": net.options}
    if net.random_init:
        out["random_init_seed"] = net.seed
    else:
        assert net.weights is not None
        paths = [Path(net.weights) / WEIGHT_FILES[n] for n in net.networks]
        out["weights"] = files_digest(paths)
    return out


def resolved_config(spec: Spec) -> dict[str, Any]:
    """Every ``Config`` field after the spec's overrides (camera and mode set per run)."""
    cfg = config_to_dict(config_from_dict(spec.config))
    cfg.pop("camera", None)
    cfg.pop("mode", None)
    return cfg


def _render_params(spec: Spec, seq: SequenceSpec, seed: int) -> dict[str, Any]:
    params: dict[str, Any] = {
        "seed": seed,
        "frames": seq.frames,
        "width": spec.width,
        "height": spec.height,
    }
    if seq.kind == "scenario":
        params["scenario"] = seq.scenario
        return params
    if spec.kitti_root is None:
        raise ValueError(f"kitti_root: sequence {seq.name!r} replays KITTI; give kitti_root")
    root = Path(spec.kitti_root)
    assert seq.kitti_seq is not None
    if not (root / "label_02" / f"{seq.kitti_seq}.txt").is_file():
        raise ValueError(f"kitti_root: no {root / 'label_02' / (seq.kitti_seq + '.txt')}")
    params.update(
        scenario="replay",
        kitti_root=os.fspath(root),
        kitti_seq=seq.kitti_seq,
        kitti_digest=files_digest(replay_files(root, seq.kitti_seq)),
    )
    return params


def _frontends(seq: SequenceSpec) -> list[str]:
    """The spec's front-ends that apply: ``precomputed`` needs a replay's detections or a
    source's ``detections`` option, ``oracle`` a rendered sequence's ground truth."""
    out = []
    for fe in seq.frontends:
        if fe == "precomputed" and seq.kind == "scenario":
            continue
        if fe == "precomputed" and seq.kind == "source" and "detections" not in seq.options:
            continue
        if fe == "oracle" and seq.kind == "source":
            continue
        out.append(fe)
    return out


def build_plan(spec: Spec) -> Plan:
    """Every task of ``spec`` (module docstring)."""
    plan = Plan()
    config = resolved_config(spec)
    classes = list(spec.classes)
    nets = None if spec.networks is None else network_digest(spec.networks)
    groups: dict[str, list[tuple[str, str, int]]] = {}  # frontend -> (run key, seq, seed)
    for seq in spec.sequences:
        for seed in seq.seeds:
            tag = f"{seq.name} s{seed}"
            if seq.kind == "source":
                src = Path(seq.source or "")
                where: dict[str, Any] = {
                    "source": os.fspath(src),
                    "seq": seq.seq,
                    "intrinsics": seq.intrinsics,
                    "options": seq.options,
                    "frames": seq.frames,
                    "digest": source_digest(src, seq.options),
                }
                deps: tuple[str, ...] = ()
            else:
                rp = _render_params(spec, seq, seed)
                render = plan.add(Task("render", task_key("render", rp), f"render {tag}", rp))
                where, deps = {"render": render.key}, (render.key,)
            runs = [("mono", "none")] if "mono" in spec.modes else []
            runs += [(m, fe) for fe in _frontends(seq) for m in spec.modes if m != "mono"]
            for mode, fe in runs:
                params = {
                    **where,
                    "sequence": seq.name,
                    "seed": seed,
                    "mode": mode,
                    "frontend": fe,
                    "config": config,
                }
                if fe == "neural":
                    params["networks"] = nets
                run = plan.add(
                    Task(
                        "run", task_key("run", params, deps), f"run {tag} {mode}/{fe}", params, deps
                    )
                )
                sp = {
                    "sequence": seq.name,
                    "seed": seed,
                    "mode": mode,
                    "frontend": fe,
                    "classes": classes,
                }
                plan.add(
                    Task(
                        "score",
                        task_key("score", sp, (run.key,)),
                        f"score {tag} {mode}/{fe}",
                        sp,
                        (run.key,),
                    )
                )
                if mode == "motslam":
                    groups.setdefault(fe, []).append((run.key, seq.name, seed))
    for fe, members in groups.items():
        by_seq: dict[str, list[tuple[str, str, int]]] = {}
        for m in members:
            by_seq.setdefault(m[1], []).append(m)
        pools = [(name, ms) for name, ms in by_seq.items() if len(ms) > 1]
        if len(by_seq) > 1:
            pools.append(("all", members))
        for name, ms in pools:
            runs_keys = tuple(m[0] for m in ms)
            pp = {
                "group": name,
                "frontend": fe,
                "classes": classes,
                "members": [[m[1], m[2]] for m in ms],
            }
            plan.add(
                Task(
                    "pool",
                    task_key("pool", pp, runs_keys),
                    f"pool {name} motslam/{fe}",
                    pp,
                    runs_keys,
                )
            )
    return plan
