"""Tracking loss and wrong motion priors: repeated, skipped and blank frames, a sudden large
motion, relocalisation and new maps, on short synthetic sequences against poses.txt."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from motslam import _core
from motslam.data import Sequence
from motslam.frontends import OracleFrontend
from motslam.sim import generate

WIDTH, HEIGHT = 640, 192


@pytest.fixture(scope="module")
def seq(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    root = tmp_path_factory.mktemp("static")
    return Sequence(generate("static", root, frames=30, seed=0, width=WIDTH, height=HEIGHT))


@pytest.fixture(scope="module")
def other(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    """Another street (seed 1): its frames cannot be relocalised in the first one's map."""
    root = tmp_path_factory.mktemp("other")
    return Sequence(generate("static", root, frames=20, seed=1, width=WIDTH, height=HEIGHT))


def _system(seq: Sequence, mode: str) -> _core.System:
    K = seq.K
    cam = _core.PinholeCamera(K[0, 0], K[1, 1], K[0, 2], K[1, 2], WIDTH, HEIGHT)
    return _core.System(_core.Config(camera=cam, mode=mode))


def _run(
    seq: Sequence,
    order: list[int],
    mode: str = "rgbd",
    blank: frozenset[int] = frozenset(),
    depths: list[npt.NDArray[np.float32] | None] | None = None,
) -> tuple[list[str], npt.NDArray[np.float64]]:
    """Steps the frames `order` (indices into seq); frames at positions in `blank` are black.
    Returns the states and each step's camera-position error against the ground truth."""
    assert seq.poses is not None
    system = _system(seq, mode)
    states, errors = [], []
    for k, i in enumerate(order):
        image = seq.image(i)
        if k in blank:
            image = np.zeros_like(image)
        depth = None if mode == "mono" else (seq.depth(i) if depths is None else depths[i])
        out = system.step(image, depth=depth, timestamp=0.1 * k)
        states.append(out.tracking_state)
        errors.append(float(np.linalg.norm(out.T_wc[:3, 3] - seq.poses[i][:3, 3])))
    return states, np.asarray(errors)


# The camera moves about 1.1 m per frame. Before the prior check, a repeated frame or three
# skipped ones were tracked "ok" metres off (3.5 m for three skipped frames, kept ever after).


def test_repeated_frame_keeps_the_pose(seq: Sequence) -> None:
    states, err = _run(seq, list(range(15)) + [14] + list(range(15, 22)))
    assert states == ["ok"] * len(states)
    assert err.max() < 0.15, err  # measured 0.06 m


def test_three_skipped_frames_are_found_along_the_motion(seq: Sequence) -> None:
    states, err = _run(seq, list(range(15)) + list(range(18, 26)))
    assert states == ["ok"] * len(states)
    assert err.max() < 0.2, err  # measured 0.12 m


def test_sudden_large_motion_is_found(seq: Sequence) -> None:
    # Four frames skipped: 5.5 m at once. (Five or more alias: this street's facades repeat every
    # 7.8 m, so a jump of 6.6 m looks like a step back of 1.2 m, as the images agree.)
    states, err = _run(seq, list(range(15)) + list(range(19, 27)))
    assert states == ["ok"] * len(states)
    assert err.max() < 0.2, err  # measured 0.10 m


def test_skipped_frames_with_oracle_depth_in_motslam_mode(seq: Sequence) -> None:
    frontend = OracleFrontend(seq)
    depths = [frontend[i].depth for i in range(len(seq))]
    order = list(range(15)) + list(range(18, 26))
    states, err = _run(seq, order, "motslam", depths=depths)
    _, err_normal = _run(seq, list(range(order[-1] + 1)), "motslam", depths=depths)
    assert states == ["ok"] * len(states)
    # The oracle depth's scale error alone gives about 0.55 m by frame 25 without the skip;
    # measured 0.61 m with it.
    assert err.max() < err_normal.max() + 0.2, (err, err_normal)


def test_a_black_frame_is_lost_then_relocalised(seq: Sequence) -> None:
    states, err = _run(seq, list(range(20)), blank=frozenset({14}))
    assert states == ["ok"] * 14 + ["lost", "relocalized"] + ["ok"] * 4
    assert err[14] < 0.2 and err[15:].max() < 0.15, err


def test_lost_frames_then_a_new_map_keeps_the_trajectory(seq: Sequence, other: Sequence) -> None:
    system = _system(seq, "rgbd")
    assert seq.poses is not None and other.poses is not None
    states, positions = [], []
    for k in range(25):
        s, i = (seq, k) if k < 15 else (other, k - 10)
        out = system.step(s.image(i), depth=s.depth(i), timestamp=0.1 * k)
        states.append(out.tracking_state)
        positions.append(out.T_wc[:3, 3])
    # relocalization_max_frames = 5: four lost frames, then a new map at the fifth.
    assert states == ["ok"] * 15 + ["lost"] * 4 + ["new_map"] + ["ok"] * 5
    times, poses = system.trajectory()
    assert len(times) == 25  # no gap
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    # Lost frames hold the constant-velocity prediction and the new map starts where it ends:
    # every step stays the street's 1.1 m per frame.
    np.testing.assert_allclose(steps, 1.1, atol=0.15)


def test_mono_reinitialises_a_new_map_after_blank_frames(seq: Sequence) -> None:
    order = list(range(28))
    states, _ = _run(seq, order, "mono", blank=frozenset(range(12, 18)))
    start = states.index("ok")
    assert "lost" in states and states.count("new_map") == 1, states
    recovered = states.index("new_map")
    assert recovered > 17 and states[recovered + 1 :] == ["ok"] * (len(order) - recovered - 1)
    system = _system(seq, "mono")
    for k, i in enumerate(order):
        image = np.zeros_like(seq.image(i)) if 12 <= k < 18 else seq.image(i)
        system.step(image, timestamp=0.1 * k)
    times, poses = system.trajectory()
    assert len(times) == len(order) - start + 1  # every frame after the initialisation
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    # The new map is scaled by the last velocity: its steps match the old map's.
    before, after = np.median(steps[2:10]), np.median(steps[-5:])
    assert 0.7 < after / before < 1.4, (before, after)


def test_an_unrelated_frame_never_crashes(seq: Sequence) -> None:
    system = _system(seq, "motslam")
    rng = np.random.default_rng(0)
    for k in range(8):
        image = seq.image(k) if k % 3 else rng.integers(0, 256, (HEIGHT, WIDTH, 3), np.uint8)
        depth = seq.depth(k) if k != 4 else np.full((HEIGHT, WIDTH), np.nan, np.float32)
        out = system.step(image, depth=depth, timestamp=0.1 * k)
        assert out.tracking_state in {"initializing", "ok", "lost", "relocalized", "new_map"}
        assert np.all(np.isfinite(out.T_wc))
