"""What a benchmark suite runs: the sequences, modes, front-ends and settings of a YAML spec.

A spec (``motslam suite SPEC``; :data:`DEFAULT_SPEC` when none is given)::

    name: my-change
    kitti_root: ../shared/data/kitti_tracking_train   # replays read it (--kitti-root overrides)
    width: 1242                                        # image size of rendered sequences
    height: 375
    modes: [rgbd, mono, motslam]
    frontends: [oracle]                                # default of every sequence
    classes: [Car]                                     # KITTI classes of Tables II and III
    config: {min_detection_score: 0.9, sort: {max_age: 8}}   # Config overrides (config.yaml's keys)
    max_retries: 2                                     # Ray's retries of a task whose worker died
    sequences:
      - {scenario: urban, frames: 40, seeds: [0, 1, 2]}
      - {replay: "0003", frames: 144, frontends: [precomputed]}
      - {source: /data/kitti_tracking/training, seq: "0003", frontends: [neural]}
    networks: {weights: /models, networks: [maskrcnn, dd3d, bts], device: auto}

``scenario`` renders a synthetic sequence (:func:`motslam.sim.generate`), ``replay`` renders a
KITTI tracking sequence's motion with its real detections, ``source`` runs a recording with
images (a KITTI raw drive, a KITTI tracking root with ``seq``, a folder of images with
``intrinsics``: anything ``motslam run`` opens; ``options`` go to the front-end, e.g.
``detections``). ``mono`` runs on the images alone, so it runs once per sequence and seed with
the ``none`` front-end whatever ``frontends`` says. Relative paths are read from the spec
file's folder. Every error is a ``ValueError`` naming the field.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from motslam.config_file import config_from_dict
from motslam.run import MODES

#: Front-ends a suite runs (``none`` is the images-only input of ``mono``).
SUITE_FRONTENDS = ("oracle", "precomputed", "neural")
NETWORK_NAMES = ("maskrcnn", "dd3d", "bts")

#: The built-in spec: the three table-making scenarios with three seeds each, short, and a
#: replay of KITTI tracking 0003 (the paper's drive 2011_09_26_0013, docs/design.md section
#: 9) whole, with its real RRC + PointRCNN detections. About 10 minutes on one core of this
#: project's 2-core machines (docs/experiments.md, "The benchmark suite").
DEFAULT_SPEC = """\
name: default
kitti_root: ../shared/data/kitti_tracking_train
width: 1242
height: 375
modes: [rgbd, mono, motslam]
frontends: [oracle]
classes: [Car]
sequences:
  - {scenario: urban, frames: 40, seeds: [0, 1, 2]}
  - {scenario: parked, frames: 40, seeds: [0, 1, 2]}
  - {scenario: highway, frames: 40, seeds: [0, 1, 2]}
  - {replay: "0003", frames: 144, seeds: [0], frontends: [precomputed]}
"""


@dataclass(frozen=True)
class SequenceSpec:
    """One input of the suite, run once per seed."""

    name: str
    kind: str  # "scenario", "replay" or "source"
    seeds: tuple[int, ...]
    frontends: tuple[str, ...]
    frames: int | None = None
    scenario: str | None = None
    kitti_seq: str | None = None
    source: str | None = None
    seq: str | None = None
    intrinsics: str | None = None
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class NetworkSpec:
    """The networks of the ``neural`` front-end, each served by one Ray actor."""

    networks: tuple[str, ...]
    weights: str | None = None
    random_init: bool = False
    seed: int = 0
    device: str = "auto"
    options: dict[str, dict[str, Any]] = field(default_factory=dict)


@dataclass(frozen=True)
class Spec:
    """A whole suite (module docstring)."""

    name: str
    sequences: tuple[SequenceSpec, ...]
    modes: tuple[str, ...]
    classes: tuple[str, ...] = ("Car",)
    config: dict[str, Any] = field(default_factory=dict)
    width: int = 1242
    height: int = 375
    kitti_root: str | None = None
    networks: NetworkSpec | None = None
    max_retries: int = 2
    retry_exceptions: bool = False


def _check_keys(where: str, d: Mapping[str, Any], allowed: set[str]) -> None:
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise ValueError(f"{where}{unknown[0]}: unknown key (expected one of {sorted(allowed)})")


def _str_list(where: str, value: Any, choices: tuple[str, ...] | None = None) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ValueError(f"{where}: expected a non-empty list of names, got {value!r}")
    for v in value:
        if choices is not None and v not in choices:
            raise ValueError(f"{where}: expected names among {choices}, got {v!r}")
    return tuple(dict.fromkeys(value))


def _int(where: str, value: Any, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise ValueError(f"{where}: expected an integer >= {least}, got {value!r}")
    return value


def _path(value: Any, where: str, base: Path) -> str:
    if not isinstance(value, (str, os.PathLike)):
        raise ValueError(f"{where}: expected a path, got {value!r}")
    p = Path(value).expanduser()
    return os.fspath(p if p.is_absolute() else (base / p).resolve())


def _sequence(i: int, d: Any, frontends: tuple[str, ...], base: Path) -> SequenceSpec:
    from motslam.sim import SCENARIOS

    where = f"sequences[{i}]."
    if not isinstance(d, dict):
        raise ValueError(f"sequences[{i}]: expected a mapping, got {d!r}")
    _check_keys(
        where,
        d,
        {"scenario", "replay", "source", "seq", "intrinsics", "name", "frames", "seeds"}
        | {"frontends", "options"},
    )
    kinds = [k for k in ("scenario", "replay", "source") if k in d]
    if len(kinds) != 1:
        raise ValueError(f"sequences[{i}]: expected exactly one of scenario, replay, source")
    kind = kinds[0]
    seeds = d.get("seeds", [0])
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        seeds = [seeds]
    if not isinstance(seeds, list) or not seeds:
        raise ValueError(f"{where}seeds: expected a non-empty list of integers, got {seeds!r}")
    seeds_t = tuple(dict.fromkeys(_int(f"{where}seeds", s, 0) for s in seeds))
    frames = d.get("frames")
    if frames is not None:
        frames = _int(f"{where}frames", frames, 3)
    fe = _str_list(f"{where}frontends", d.get("frontends", list(frontends)), SUITE_FRONTENDS)
    options = d.get("options", {})
    if not isinstance(options, dict):
        raise ValueError(f"{where}options: expected a mapping, got {options!r}")
    if kind == "scenario":
        scenario = d["scenario"]
        if scenario not in SCENARIOS or scenario == "replay":
            names = [s for s in SCENARIOS if s != "replay"]
            raise ValueError(f"{where}scenario: expected one of {names}, got {scenario!r}")
        name = str(d.get("name", scenario))
        return SequenceSpec(name, kind, seeds_t, fe, frames, scenario=scenario)
    if kind == "replay":
        seq = d["replay"]
        if isinstance(seq, int) and not isinstance(seq, bool):
            seq = f"{seq:04d}"
        if not (isinstance(seq, str) and seq.isdigit()):
            raise ValueError(f"{where}replay: expected a KITTI tracking sequence like '0003'")
        seq = f"{int(seq):04d}"
        name = str(d.get("name", f"replay {seq}"))
        return SequenceSpec(name, kind, seeds_t, fe, frames, kitti_seq=seq)
    source = _path(d["source"], f"{where}source", base)
    seq_value = d.get("seq")
    seq_str = None if seq_value is None else str(seq_value)
    opts = {
        k: (_path(v, f"{where}options.{k}", base) if k in ("detections", "masks", "calib") else v)
        for k, v in options.items()
    }
    name = str(d.get("name", Path(source).name + (f" {seq_str}" if seq_str else "")))
    intrinsics = d.get("intrinsics")
    return SequenceSpec(
        name,
        kind,
        seeds_t,
        fe,
        frames,
        source=source,
        seq=seq_str,
        intrinsics=None if intrinsics is None else str(intrinsics),
        options=opts,
    )


def _networks(d: Any, base: Path) -> NetworkSpec:
    if not isinstance(d, dict):
        raise ValueError(f"networks: expected a mapping, got {d!r}")
    _check_keys("networks.", d, {"networks", "weights", "random_init", "seed", "device", "options"})
    nets = _str_list("networks.networks", d.get("networks", list(NETWORK_NAMES)), NETWORK_NAMES)
    random_init = d.get("random_init", False)
    if not isinstance(random_init, bool):
        raise ValueError(f"networks.random_init: expected true or false, got {random_init!r}")
    weights = d.get("weights")
    if weights is None and not random_init:
        raise ValueError("networks.weights: the neural front-end needs a folder of checkpoints")
    device = d.get("device", "auto")
    if not isinstance(device, str):
        raise ValueError(f"networks.device: expected auto, cpu or cuda, got {device!r}")
    options = d.get("options", {})
    if not isinstance(options, dict) or any(
        k not in NETWORK_NAMES or not isinstance(v, dict) for k, v in options.items()
    ):
        raise ValueError(
            f"networks.options: expected {{network: {{option: value}}}}, got {options!r}"
        )
    return NetworkSpec(
        nets,
        None if weights is None else _path(weights, "networks.weights", base),
        random_init,
        _int("networks.seed", d.get("seed", 0), 0),
        device,
        options,
    )


def parse_spec(data: Any, base: str | os.PathLike[str] = ".") -> Spec:
    """A :class:`Spec` from the parsed YAML ``data`` (relative paths under ``base``)."""
    if not isinstance(data, dict):
        raise ValueError(f"spec: expected a mapping at the top level, got {type(data).__name__}")
    allowed = {"name", "sequences", "modes", "frontends", "classes", "config", "width", "height"}
    allowed |= {"kitti_root", "networks", "max_retries", "retry_exceptions"}
    _check_keys("", data, allowed)
    root = Path(base)
    frontends = _str_list("frontends", data.get("frontends", ["oracle"]), SUITE_FRONTENDS)
    seqs = data.get("sequences")
    if not isinstance(seqs, list) or not seqs:
        raise ValueError("sequences: expected a non-empty list")
    sequences = tuple(_sequence(i, s, frontends, root) for i, s in enumerate(seqs))
    names = [s.name for s in sequences]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup is not None:
        raise ValueError(f"sequences: two sequences are named {dup!r} (give one a name:)")
    config = data.get("config", {}) or {}
    if not isinstance(config, dict):
        raise ValueError(f"config: expected a mapping of Config fields, got {config!r}")
    config_from_dict(config)  # raises ValueError naming an unknown field or a bad value
    kitti_root = data.get("kitti_root")
    networks = data.get("networks")
    spec = Spec(
        name=str(data.get("name", "suite")),
        sequences=sequences,
        modes=_str_list("modes", data.get("modes", list(MODES)), MODES),
        classes=_str_list("classes", data.get("classes", ["Car"])),
        config=config,
        width=_int("width", data.get("width", 1242), 16),
        height=_int("height", data.get("height", 375), 16),
        kitti_root=None if kitti_root is None else _path(kitti_root, "kitti_root", root),
        networks=None if networks is None else _networks(networks, root),
        max_retries=_int("max_retries", data.get("max_retries", 2), 0),
        retry_exceptions=bool(data.get("retry_exceptions", False)),
    )
    if any("neural" in s.frontends for s in spec.sequences) and spec.networks is None:
        raise ValueError("networks: a sequence uses the neural front-end; give networks:")
    return spec


def default_base() -> Path:
    """Where the default spec's relative paths start: the checkout's folder (its
    ``../shared`` is the shared data beside it), else the working directory."""
    here = Path(__file__).resolve().parents[3]
    return here if (here / "pyproject.toml").is_file() else Path.cwd()


def load_spec(
    path: str | os.PathLike[str] | None = None, kitti_root: str | os.PathLike[str] | None = None
) -> Spec:
    """The spec of the YAML file ``path`` (None: :data:`DEFAULT_SPEC`); ``kitti_root``
    replaces the spec's."""
    if path is None:
        data, base = yaml.safe_load(DEFAULT_SPEC), default_base()
    else:
        p = Path(path)
        if not p.is_file():
            raise ValueError(f"spec: no such file {p}")
        try:
            data = yaml.safe_load(p.read_text())
        except yaml.YAMLError as exc:
            raise ValueError(f"spec: {p} is not YAML: {exc}") from exc
        base = p.resolve().parent
    if kitti_root is not None and isinstance(data, dict):
        data = {**data, "kitti_root": os.fspath(Path(kitti_root).resolve())}
    return parse_spec(data, base)
