"""``motslam eval`` and ``motslam plot`` on a run, and ``--help`` of every sub-command."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from motslam.cli import build_parser, main
from motslam.data import read_tracking_labels, write_tracking_labels
from motslam.sim import generate
from motslam.viz.overlay import id_colour

FRAMES = 12
W, H = 416, 128


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("evalplot")
    seq = generate("urban", base / "seq", frames=FRAMES, seed=2, width=W, height=H)
    out = base / "run"
    assert main(["run", str(seq), "--out", str(out), "--quiet"]) == 0
    return out


def test_eval_finds_the_ground_truth_from_run_json(run_dir: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    before = json.loads((run_dir / "metrics.json").read_text())
    (run_dir / "metrics.json").unlink()
    assert main(["eval", str(run_dir)]) == 0
    text = capsys.readouterr().out
    assert "Camera trajectory (evo)" in text and "Sim(3)" in text and "APE (m)" in text
    after = json.loads((run_dir / "metrics.json").read_text())
    assert after["trajectory"]["sim3"]["ape_m"] == before["trajectory"]["sim3"]["ape_m"]


def test_eval_prints_object_tables_when_there_are_tracks(
    run_dir: Path, tmp_path: Path, capsys
) -> None:  # type: ignore[no-untyped-def]
    res = tmp_path / "res"
    shutil.copytree(run_dir, res)
    info = json.loads((res / "run.json").read_text())
    gt = read_tracking_labels(Path(info["gt_dir"]) / "label_02.txt")
    tracked = gt.select(np.isin(gt.type, ["Car", "Pedestrian"]))
    tracked.score[:] = 0.9
    write_tracking_labels(res / "tracks.txt", tracked)  # a perfect tracker
    assert main(["eval", str(res)]) == 0
    text = capsys.readouterr().out
    assert "CLEAR MOT" in text and "AP_bv" in text
    metrics = json.loads((res / "metrics.json").read_text())
    assert metrics["tracking"]["Car"]["2d"]["mota"] == pytest.approx(1.0)
    # plot draws the tracks: the top-down title counts them, overlays have their colours
    out = tmp_path / "plots"
    assert main(["plot", str(res), "--out", str(out), "--overlays", "1", "--no-gif"]) == 0
    frame0 = tracked.for_frame(0)
    k = int(np.argmax((frame0.bbox[:, 2] - frame0.bbox[:, 0]) * (frame0.type == "Car")))
    x1, y1, x2, y2 = (int(round(v)) for v in frame0.bbox[k])
    over = np.asarray(Image.open(out / "overlays" / "000000.png"))
    edge = over[min(max(y1, 0), H - 1) : min(y2, H - 1), min(max(x1, 0), W - 1)]
    colour = np.array(id_colour(int(frame0.track_id[k])))
    assert np.any(np.all(edge == colour, axis=1))


def test_eval_without_ground_truth_is_an_error(tmp_path: Path, run_dir: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    res = tmp_path / "res"
    shutil.copytree(run_dir, res)
    (res / "run.json").unlink()
    assert main(["eval", str(res)]) == 2
    assert "give --gt" in capsys.readouterr().err


def test_plot_writes_the_pictures(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "plots"
    assert main(["plot", str(run_dir), "--out", str(out), "--overlays", "4"]) == 0
    for name in ("trajectory.png", "topdown.png"):
        with Image.open(out / name) as im:
            assert im.width > 500 and im.height > 400
            # a drawn figure, not a blank canvas
            assert len(np.unique(np.asarray(im.convert("L")))) > 20
    overlays = sorted((out / "overlays").glob("*.png"))
    assert [p.name for p in overlays] == ["000000.png", "000004.png", "000007.png", "000011.png"]
    for p in overlays:
        with Image.open(p) as im:
            assert im.size == (W, H)
    with Image.open(out / "overlays.gif") as gif:
        assert getattr(gif, "n_frames", 1) == 4
    assert main(["plot", str(run_dir), "--out", str(tmp_path / "p2"), "--overlays", "0"]) == 0
    assert sorted(p.name for p in (tmp_path / "p2").iterdir()) == ["topdown.png", "trajectory.png"]


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    raise AssertionError("no sub-commands")


def test_every_option_of_every_command_is_explained(capsys) -> None:  # type: ignore[no-untyped-def]
    subs = _subcommands()
    assert set(subs) >= {"demo", "run", "synth", "eval", "plot"}
    for name, sub in subs.items():
        assert sub.description, name
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help and len(action.help) > 8, f"{name} {action.dest}"
        with pytest.raises(SystemExit) as exit_:
            main([name, "--help"])
        assert exit_.value.code == 0
        text = capsys.readouterr().out
        for action in sub._actions:
            for flag in action.option_strings:
                assert flag in text, f"{name} {flag}"
