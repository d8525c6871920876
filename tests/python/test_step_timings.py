"""``StepResult.timings`` and ``motslam run --profile``: the stages account for the step."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

import motslam
from motslam.cli import main
from motslam.data import Sequence
from motslam.frontends import OracleFrontend
from motslam.sim import generate
from motslam.step_timings import STAGES, StepTimingLog

FRAMES = 20


@pytest.fixture(scope="module")
def seq_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("parked")
    return generate("parked", root, frames=FRAMES, seed=2, width=621, height=188)


def test_stages_add_up_to_the_step(seq_dir: Path) -> None:
    seq = Sequence(seq_dir)
    system = motslam.System(motslam.Config(camera=seq.camera, mode="motslam"))
    frames = OracleFrontend(seq, seed=0)
    log = StepTimingLog()
    for i in range(FRAMES):
        result = system.step(frames[i])
        assert set(result.timings) == {*STAGES, "total"}
        assert all(v >= 0.0 for v in result.timings.values())
        # The engine's stages are consecutive laps of one clock inside the step's total.
        inside = sum(result.timings[s] for s in STAGES if s != "conversion")
        assert inside <= result.timings["total"] + 1e-6
        log.add(i, result)
    # What lies outside them is bookkeeping: pooled over the run, the stages are nearly all.
    engine = sum(np.sum(log.column(s)) for s in STAGES if s != "conversion")
    assert engine >= 0.8 * np.sum(log.column("total"))
    keyframes = sum(r["keyframe"] for r in log.rows)
    assert 2 <= keyframes < FRAMES
    # ORB runs on every frame and mapping only where a keyframe was made.
    assert np.all(log.column("extraction") > 0.0)
    assert np.sum(log.column("mapping", keyframes=True)) > np.sum(
        log.column("mapping", keyframes=False)
    )
    table = log.table()
    assert f"total, {keyframes} keyframes" in table
    assert all(f"| {s} |" in table for s in STAGES)


def test_run_profile_writes_timings_csv(
    seq_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    assert main(["run", str(seq_dir), "--out", str(out), "--no-progress", "--profile"]) == 0
    printed = capsys.readouterr().out
    assert f"step timings ({FRAMES} frames; timings.csv)" in printed
    with open(out / "timings.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["frame"]) for r in rows] == list(range(FRAMES))
    assert set(rows[0]) == {"frame", "keyframe", *STAGES, "total"}
    states = (out / "states.txt").read_text().split()[1::2]
    assert len(rows) == len(states)
    assert all(float(r["total"]) > 0.0 for r in rows)
