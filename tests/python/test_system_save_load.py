"""System.save / System.load (issue 8): a system saved after N frames and loaded into a new one
continues with outputs identical (bit for bit) to a run that never stopped, in motslam mode
with moving objects (object map, SORT and the object BA), in rgbd mode right after a tracking
loss, and in mono mode before and after its two-view initialisation; saved at keyframes and at
other frames. Truncated, corrupt, foreign and newer-version files raise a clear ValueError and
leave an already loaded system working as before; every Config field survives the trip."""

from __future__ import annotations

import dataclasses
import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from motslam import _core
from motslam.config_file import config_from_dict, config_to_dict
from motslam.data import Sequence
from motslam.frame import FrameInput
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.system import System

WIDTH, HEIGHT = 621, 188


@dataclasses.dataclass
class Scene:
    seq: Sequence
    frames: list[FrameInput]


def _scene(root: Path, scenario: str, frames: int) -> Scene:
    seq = Sequence(generate(scenario, root, frames=frames, seed=0, width=WIDTH, height=HEIGHT))
    oracle = OracleFrontend(seq)
    return Scene(seq, [oracle[i] for i in range(len(seq))])


@pytest.fixture(scope="module")
def highway(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    """Moving traffic beside the camera, 24 frames: objects get points, poses and BA."""
    return _scene(tmp_path_factory.mktemp("highway"), "highway", 24)


@pytest.fixture(scope="module")
def street(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    """A static street, 22 frames (mono initialises at frame 2)."""
    return _scene(tmp_path_factory.mktemp("street"), "static", 22)


def _properties(obj: object) -> dict[str, Any]:
    """Every public property of a bound result object, by introspection (new fields too)."""
    kind = type(obj)
    return {
        name: getattr(obj, name)
        for name in dir(kind)
        if not name.startswith("_") and isinstance(getattr(kind, name), property)
    }


def _assert_same(a: Any, b: Any, where: str) -> None:
    if isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype, where
        assert np.array_equal(a, b), where
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{where}[{k}]")
    elif isinstance(a, _core.TrackedObject):
        for name, value in _properties(a).items():
            _assert_same(value, getattr(b, name), f"{where}.{name}")
    else:
        assert type(a) is type(b) and a == b, f"{where}: {a!r} != {b!r}"


#: Wall-clock measurements, not outputs: they differ between any two runs.
NOT_OUTPUTS = {"timings"}


def _assert_same_step(a: _core.StepResult, b: _core.StepResult, where: str) -> None:
    props = _properties(a)
    assert {"T_wc", "tracking_state", "num_tracked", "is_keyframe", "objects"} <= set(props)
    for name, value in props.items():
        if name in NOT_OUTPUTS:
            assert set(value) == set(getattr(b, name)), f"{where}.{name}"
            continue
        _assert_same(value, getattr(b, name), f"{where}.{name}")


def _assert_same_state(a: System, b: System) -> None:
    """Outputs that read the whole map: trajectory, points, keyframes, last mapping stats."""
    for x, y in zip(a.trajectory(), b.trajectory(), strict=True):
        assert np.array_equal(x, y)
    assert np.array_equal(a.map_points(), b.map_points())
    engine_a, engine_b = a._engine, b._engine
    assert np.array_equal(engine_a.keyframe_ids(), engine_b.keyframe_ids())
    assert np.array_equal(engine_a.keyframe_frame_ids(), engine_b.keyframe_frame_ids())
    stats_a, stats_b = engine_a.last_mapping_stats(), engine_b.last_mapping_stats()
    for wall_time in ("ba_seconds", "seconds"):
        stats_a.pop(wall_time)
        stats_b.pop(wall_time)
    assert stats_a == stats_b


def _check_continuations(
    config: _core.Config,
    frames: list[FrameInput],
    save_after: list[int],
    tmp_path: Path,
    choose: Callable[[list[_core.StepResult]], list[int]] | None = None,
) -> tuple[list[_core.StepResult], System, list[int]]:
    """One run over `frames` that saves after each frame index in `save_after`; the files of
    the indices `choose(results)` picks (all by default) are loaded into new systems that step
    the remaining frames, and must give the same results and final state as the run itself.
    Returns the run's results, the run and the indices checked."""
    run = System(config)
    outs, paths = [], {}
    for k, frame in enumerate(frames):
        outs.append(run.step(frame))
        if k in save_after:
            paths[k] = tmp_path / f"after_{k}.motslam"
            run.save(paths[k])
    checked = save_after if choose is None else choose(outs)
    assert checked and set(checked) <= set(save_after)
    for k in checked:
        loaded = System.load(paths[k])
        for j in range(k + 1, len(frames)):
            _assert_same_step(outs[j], loaded.step(frames[j]), f"saved after {k}, frame {j}")
        _assert_same_state(run, loaded)
    return outs, run, checked


def _keyframe_and_not(candidates: list[int]) -> Callable[[list[_core.StepResult]], list[int]]:
    """Picks the first candidate frame that is not a keyframe and the first that is."""

    def choose(outs: list[_core.StepResult]) -> list[int]:
        plain = [k for k in candidates if not outs[k].is_keyframe]
        keyframes = [k for k in candidates if outs[k].is_keyframe]
        assert plain and keyframes, "no keyframe / non-keyframe among the save points"
        return [plain[0], keyframes[0]]

    return choose


def test_motslam_with_moving_objects_continues_identically(highway: Scene, tmp_path: Path) -> None:
    config = _core.Config(camera=highway.seq.camera, mode="motslam")
    candidates = list(range(8, 14))
    outs, run, checked = _check_continuations(
        config, highway.frames, candidates, tmp_path, _keyframe_and_not(candidates)
    )
    # Saved at a non-keyframe and at a keyframe, with objects on their points.
    first = min(checked)
    assert outs[first].num_object_points > 0 and outs[first].objects
    sources = {o.pose_source for out in outs[first:] for o in out.objects}
    assert {"points", "optimized"} <= sources
    assert any(np.linalg.norm(o.velocity) > 1.0 for out in outs[first:] for o in out.objects)
    # Saving changed nothing: an identical run without saves gives the same outputs.
    plain = System(config)
    for k, frame in enumerate(highway.frames[: max(checked) + 2]):
        _assert_same_step(outs[k], plain.step(frame), f"unsaved run, frame {k}")


def test_rgbd_continues_identically_after_a_tracking_loss(street: Scene, tmp_path: Path) -> None:
    frames = list(street.frames)
    for k in (12, 13):  # black frames: lost, then relocalised
        frames[k] = dataclasses.replace(frames[k], image=np.zeros_like(frames[k].image))
    config = _core.Config(camera=street.seq.camera, mode="rgbd")
    outs, _, _ = _check_continuations(config, frames, [12], tmp_path)
    states = [out.tracking_state for out in outs]
    assert states[12] == "lost" and "relocalized" in states[13:16]


def test_mono_continues_identically_before_and_after_initialisation(
    street: Scene, tmp_path: Path
) -> None:
    config = _core.Config(camera=street.seq.camera, mode="mono")
    candidates = list(range(8, 14))
    choose = _keyframe_and_not(candidates)
    outs, _, _ = _check_continuations(
        config, street.frames[:18], [0, *candidates], tmp_path, lambda o: [0, *choose(o)]
    )
    assert outs[0].tracking_state == "initializing"  # a reference frame is held
    assert all(out.tracking_state == "ok" for out in outs[3:])


def test_timestamp_check_survives(highway: Scene, tmp_path: Path) -> None:
    system = System(_core.Config(camera=highway.seq.camera, mode="rgbd"))
    for frame in highway.frames[:2]:
        system.step(frame)
    system.save(tmp_path / "s.motslam")
    loaded = System.load(tmp_path / "s.motslam")
    with pytest.raises(ValueError, match="timestamp"):
        loaded.step(highway.frames[1])
    loaded.step(highway.frames[2])


@pytest.fixture(scope="module")
def saved(highway: Scene, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, System]:
    """A motslam system after 6 frames, its file, and the system itself (kept running)."""
    system = System(_core.Config(camera=highway.seq.camera, mode="motslam"))
    for frame in highway.frames[:6]:
        system.step(frame)
    path = tmp_path_factory.mktemp("saved") / "six.motslam"
    system.save(path)
    return path, system


def test_bad_files_raise_and_leave_a_loaded_system_unchanged(
    highway: Scene, saved: tuple[Path, System], tmp_path: Path
) -> None:
    path, _ = saved
    data = path.read_bytes()
    good = System.load(path)
    reference = System.load(path)
    cases = {
        "truncated": (data[: len(data) // 2], "truncated"),
        "header only": (data[:30], "truncated"),
        "corrupt": (
            data[: len(data) // 3]
            + bytes([data[len(data) // 3] ^ 0x04])
            + data[len(data) // 3 + 1 :],
            "checksum mismatch",
        ),
        "foreign": (b"\x89PNG\r\n\x1a\n" + data[8:], "not a motslam map file"),
        "newer": (
            data[:8] + (4).to_bytes(4, "little") + data[12:],
            "format version 4, this build reads 3",
        ),
        "empty": (b"", "not a motslam map file"),
    }
    for name, (content, message) in cases.items():
        bad = tmp_path / f"{name}.motslam"
        bad.write_bytes(content)
        with pytest.raises(ValueError, match=message) as info:
            System.load(bad)
        assert str(bad) in str(info.value), name
    with pytest.raises(FileNotFoundError):
        System.load(tmp_path / "missing.motslam")
    with pytest.raises(OSError):
        System.load(tmp_path)  # a folder
    with pytest.raises(FileNotFoundError):
        good.save(tmp_path / "no" / "such" / "folder.motslam")
    # The system loaded before the failures steps exactly as one that saw none of them.
    for j in range(6, 10):
        _assert_same_step(reference.step(highway.frames[j]), good.step(highway.frames[j]), str(j))


def test_save_from_another_thread_between_and_during_steps(
    highway: Scene, saved: tuple[Path, System], tmp_path: Path
) -> None:
    path, _ = saved
    system = System.load(path)
    frame = highway.frames[6]
    target = tmp_path / "threaded.motslam"
    worker = threading.Thread(target=system.save, args=(target,))
    worker.start()
    out = system.step(frame)  # runs while (or after) the other thread saves
    worker.join()
    loaded = System.load(target)
    # The file holds the state before or after that step, never a mixture.
    last = loaded._engine.last_timestamp()
    assert last in (highway.frames[5].timestamp, frame.timestamp)
    if last == highway.frames[5].timestamp:
        _assert_same_step(out, loaded.step(frame), "threaded save, the step after it")
    _assert_same_step(system.step(highway.frames[7]), loaded.step(highway.frames[7]), "next")
    assert not list(tmp_path.glob("*.tmp-*"))


_RANGES = {f["key"].split(".")[-1]: f for f in _core.config_fields() if f["type"] != "bool"}


def _changed(value: Any, name: str) -> Any:
    """Another valid value for a setting (every leaf of config_to_dict), inside its range."""
    if isinstance(value, dict):
        return {k: _changed(v, k) for k, v in value.items()}
    if isinstance(value, bool):
        return not value
    if name == "mode":
        return "rgbd"
    if name == "association":
        return "world3d"
    if name == "mapping":
        return "thread"
    if name == "max_keyframes":
        return 40
    if name in ("ini_fast", "min_fast"):  # min_fast <= ini_fast
        return value + 1
    if isinstance(value, int):
        return value + 1 if value + 1 <= _RANGES.get(name, {"hi": np.inf})["hi"] else value - 1
    if isinstance(value, float):
        field = _RANGES.get(name)
        hi = np.inf if field is None else field["hi"]
        if np.isfinite(hi):  # halfway to the upper bound, or to the lower one at it
            return (value + hi) / 2 if value < hi else (value + field["lo"]) / 2  # type: ignore[index]
        return value * 1.5 + 0.25
    raise AssertionError(f"{name}: unexpected setting type {type(value)}")


def test_every_config_field_survives(tmp_path: Path) -> None:
    default = config_to_dict(_core.Config())
    changed = {name: _changed(value, name) for name, value in default.items()}
    config = config_from_dict(changed)
    assert config_to_dict(config) == changed
    path = tmp_path / "config.motslam"
    _core.System(config).save(os.fspath(path))
    loaded = _core.System.load(os.fspath(path))
    assert config_to_dict(loaded.config) == changed
    assert loaded.last_timestamp() is None


@pytest.mark.parametrize("state_feedback", [False, True])
def test_world3d_association_continues_identically(
    highway: Scene, tmp_path: Path, state_feedback: bool
) -> None:
    config = _core.Config(camera=highway.seq.camera, mode="motslam")
    config.association = "world3d"
    config.world3d_min_hits = 1
    config.world3d_state_feedback = state_feedback
    candidates = list(range(8, 14))
    outs, _, checked = _check_continuations(
        config, highway.frames, candidates, tmp_path, _keyframe_and_not(candidates)
    )
    assert outs[min(checked)].objects
    loaded = System.load(tmp_path / f"after_{min(checked)}.motslam")
    assert loaded.config.association == "world3d"
