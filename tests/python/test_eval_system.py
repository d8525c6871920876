"""motslam.eval.evaluate_system: a run's trajectory scored against the sequence it stepped."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motslam.data import Sequence
from motslam.eval import evaluate_system, evaluate_trajectory
from motslam.sim import generate


class _Run:
    """A stand-in System: its trajectory is the truth with a drift along x."""

    def __init__(self, seq: Sequence, frames: int) -> None:
        assert seq.poses is not None
        self.poses = seq.poses[:frames].copy()
        self.poses[:, 0, 3] += 0.05 * np.arange(frames)
        self.times = seq.times[:frames]

    def trajectory(self) -> tuple[np.ndarray, np.ndarray]:
        return self.times, self.poses


def test_scores_the_first_frames_and_refuses_a_sequence_without_poses(tmp_path: Path) -> None:
    seq = Sequence(generate("urban", tmp_path / "s", frames=8, seed=0, width=320, height=96))
    run = _Run(seq, 6)
    got = evaluate_system(run, seq, 6)  # type: ignore[arg-type]
    assert seq.poses is not None
    want = evaluate_trajectory(run.times, run.poses, seq.times[:6], seq.poses[:6])
    assert got["num_gt"] == 6 and got["num_matched"] == 6
    assert got["se3"]["ape_m"]["rmse"] == pytest.approx(want["se3"]["ape_m"]["rmse"])
    assert got["se3"]["ape_m"]["rmse"] > 0.01  # the drift is seen
    assert evaluate_system(run, seq)["num_gt"] == 8  # type: ignore[arg-type]
    (seq.root / "poses.txt").unlink()
    with pytest.raises(ValueError, match="no poses.txt"):
        evaluate_system(run, Sequence(seq.root))  # type: ignore[arg-type]
