"""Long runs (issue 8): Config.max_keyframes bounds the map. On an exploring urban drive the
oldest keyframes outside the local window are forgotten with the points only they saw; the
map stays at its bound while the camera keeps tracking, about as well as with the whole map."""

from __future__ import annotations

import pytest

from motslam import _core
from motslam.data import Sequence
from motslam.eval import evaluate_trajectory
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.system import System

FRAMES = 150
BOUND = 20


@pytest.fixture(scope="module")
def seq(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    root = tmp_path_factory.mktemp("urban")
    return Sequence(generate("urban", root, frames=FRAMES, seed=0, width=621, height=188))


def _run(seq: Sequence, max_keyframes: int) -> tuple[System, list[_core.StepResult], list[int]]:
    config = _core.Config(camera=seq.camera, mode="motslam")
    config.max_keyframes = max_keyframes
    system = System(config)
    frontend = OracleFrontend(seq, seed=0)
    outs, sizes = [], []
    for i in range(len(seq)):
        outs.append(system.step(frontend[i]))
        sizes.append(system.num_keyframes)
    return system, outs, sizes


def test_bounded_map_keeps_its_bound_and_tracks(seq: Sequence) -> None:
    assert seq.poses is not None
    bounded, outs, sizes = _run(seq, BOUND)
    full, _, full_sizes = _run(seq, 0)
    # The drive makes about one keyframe every three frames: the bound bites.
    assert full_sizes[-1] > 2 * BOUND
    assert max(sizes) <= BOUND and sizes[-1] == BOUND
    assert bounded._engine.num_map_points < 0.7 * full._engine.num_map_points
    assert all(o.tracking_state == "ok" for o in outs[1:]), [o.tracking_state for o in outs]
    times, poses = bounded.trajectory()
    assert len(times) == FRAMES  # every frame has a pose, forgotten references included
    ape = evaluate_trajectory(times, poses, seq.times, seq.poses)["se3"]["ape_rmse_percent"]
    ape_full = evaluate_trajectory(*full.trajectory(), seq.times, seq.poses)["se3"][
        "ape_rmse_percent"
    ]
    # Margins: over 800 frames of this drive (benchmarks/bench_soak.py, max_keyframes=50)
    # the bounded map measured SE3 APE 0.24 % of path, the whole map 0.23 %.
    assert ape < 3.0, (ape, ape_full)
    assert ape < 1.5 * ape_full + 0.2, (ape, ape_full)


def test_max_keyframes_below_the_local_window_is_refused(seq: Sequence) -> None:
    config = _core.Config(camera=seq.camera, mode="motslam")
    config.max_keyframes = config.max_local_keyframes_ba - 1
    with pytest.raises(ValueError, match="max_keyframes"):
        System(config)
