"""Local mapping on its own thread (``Config.mapping = "thread"``, issue 19 part 1) on synthetic
urban: the camera tracks within a stated factor of inline against the ground truth, a running
BA is interrupted when keyframes come fast, save/load and deletion while the mapper is busy are
clean, and inline stays the engine's deterministic default."""

from __future__ import annotations

import gc
import time
from pathlib import Path

import numpy as np
import pytest

from motslam import _core
from motslam.data import Sequence
from motslam.eval import evaluate_trajectory
from motslam.frame import FrameInput
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.system import System

FRAMES = 40


@pytest.fixture(scope="module")
def urban(tmp_path_factory: pytest.TempPathFactory) -> tuple[Sequence, list[FrameInput]]:
    root = generate(
        "urban", tmp_path_factory.mktemp("urban"), frames=FRAMES, seed=0, width=621, height=188
    )
    seq = Sequence(root)
    oracle = OracleFrontend(seq)
    return seq, [oracle[i] for i in range(len(seq))]


def _config(seq: Sequence, mapping: str, **settings: object) -> _core.Config:
    return _core.Config(camera=seq.camera, mode="motslam", mapping=mapping, **settings)


def _ape(seq: Sequence, system: System) -> float:
    """SE(3)-aligned camera APE (RMSE, % of the path) against the sequence's poses."""
    times, poses = system.trajectory()
    assert seq.poses is not None
    m = evaluate_trajectory(times, poses, seq.times, seq.poses)
    assert m["num_matched"] == len(seq)
    return float(m["se3"]["ape_rmse_percent"])


def test_inline_is_the_engine_default_and_names_are_checked() -> None:
    assert _core.Config().mapping == "inline"
    cfg = _core.Config(mapping="thread")
    assert cfg.mapping == "thread"
    with pytest.raises(ValueError, match="mapping"):
        cfg.mapping = "async"


def test_thread_tracks_urban_within_twice_the_inline_error(
    urban: tuple[Sequence, list[FrameInput]],
) -> None:
    seq, frames = urban
    results = {}
    for mapping in ("inline", "thread"):
        system = System(_config(seq, mapping))
        states = [system.step(f).tracking_state for f in frames]
        assert states.count("lost") == 0, (mapping, states)
        results[mapping] = (_ape(seq, system), system.mapping_thread_stats(), system.num_keyframes)
    ape_inline, stats_inline, _ = results["inline"]
    ape_thread, stats_thread, keyframes = results["thread"]
    # Inline measured 0.3-0.5 % here; the threaded BAs start later and may be cut short.
    assert ape_thread < max(2.0 * ape_inline, 0.5), (ape_inline, ape_thread)
    assert stats_inline["keyframes"] == 0
    assert stats_thread["keyframes"] >= keyframes  # culled ones were mapped too
    assert len(stats_thread["seconds"]) == stats_thread["keyframes"]


def test_fast_keyframes_abort_the_running_bundle_adjustment(
    urban: tuple[Sequence, list[FrameInput]],
) -> None:
    # Long BAs (many iterations) against steps that come without a pause.
    seq, frames = urban
    system = System(_config(seq, "thread", ba_iterations_robust=100, ba_iterations_refine=100))
    keyframes = sum(system.step(f).is_keyframe for f in frames)
    _ = system.num_keyframes  # waits for the mapper
    st = system.mapping_thread_stats()
    assert st["keyframes"] == keyframes
    assert st["aborted_bas"] + st["skipped_bas"] > 0, st
    assert _ape(seq, system) < 2.0


def test_save_while_busy_waits_and_the_copy_continues(
    urban: tuple[Sequence, list[FrameInput]], tmp_path: Path
) -> None:
    seq, frames = urban
    system = System(_config(seq, "thread"))
    for f in frames[:20]:
        system.step(f)
    # Straight after a step the mapper is likely busy: save waits for it to go idle.
    system.save(tmp_path / "busy.motslam")
    loaded = System.load(tmp_path / "busy.motslam")
    assert loaded.config.mapping == "thread"
    assert np.array_equal(loaded._engine.keyframe_ids(), system._engine.keyframe_ids())
    assert np.array_equal(loaded.map_points(), system.map_points())
    states = [loaded.step(f).tracking_state for f in frames[20:]]
    assert states.count("lost") == 0, states
    assert _ape(seq, loaded) < 2.0


def test_deleting_a_system_mid_run_stops_the_mapper(
    urban: tuple[Sequence, list[FrameInput]],
) -> None:
    seq, frames = urban
    for n in (3, 8, 15):
        system = System(_config(seq, "thread", ba_iterations_robust=100))
        for f in frames[:n]:
            system.step(f)
        t0 = time.perf_counter()
        del system
        gc.collect()
        # The running BA is aborted and the queue dropped: a guard against a join that hangs
        # (measured 0.1-2.1 s on a loaded 2-core machine, the time of the mapper's locked
        # bookkeeping and of one BA iteration).
        assert time.perf_counter() - t0 < 10.0
