"""``motslam eval-tracks``: any tracker's KITTI-format folder scored against label_02."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from label_rows import labels_from_rows

from motslam.cli import main
from motslam.data import Calib, write_calib, write_tracking_labels
from motslam.eval.benchmark import parse_sequences


def car(frame: int, track_id: int, x: float) -> dict:
    return dict(
        frame=frame,
        track_id=track_id,
        bbox=[100 + 10 * x, 100, 200 + 10 * x, 200],
        location=[x, 1.6, 20.0],
        score=2.0,
    )


def folders(tmp_path: Path) -> tuple[Path, Path]:
    labels, tracks = tmp_path / "label_02", tmp_path / "tracks"
    labels.mkdir()
    tracks.mkdir()
    for seq, n in (("0000", 5), ("0001", 3)):
        gt = labels_from_rows([car(f, 1, float(f)) for f in range(n)])
        write_tracking_labels(labels / f"{seq}.txt", gt)
    # 0000 tracked exactly; 0001 misses its last frame and adds a false track there
    write_tracking_labels(tracks / "0000.txt", labels_from_rows([car(f, 7, f) for f in range(5)]))
    rows = [car(0, 7, 0.0), car(1, 7, 1.0), dict(car(2, 8, 30.0), score=0.5)]
    write_tracking_labels(tracks / "0001.txt", labels_from_rows(rows))
    return labels, tracks


def test_eval_tracks_scores_a_folder(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    labels, tracks = folders(tmp_path)
    out = tmp_path / "m.json"
    args = ["eval-tracks", str(tracks), "--labels", str(labels), "--seqs", "0000-0001"]
    assert main([*args, "--score-cut", "1.0", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "KITTI MOT" in text and "sAMOTA" in text and "HOTA" in text
    m = json.loads(out.read_text())
    k3 = m["kitti_mot"]["Car"]["3d"]
    # 8 cars, 7 found, 1 false positive: MOTA 1 - 2/8; 0000 alone is perfect
    assert (k3["overall"]["fp"], k3["overall"]["fn"], k3["overall"]["num_gt"]) == (1, 1, 8)
    assert k3["overall"]["mota"] == pytest.approx(0.75)
    assert k3["sequences"]["0000"]["mota"] == pytest.approx(1.0)
    # the cut at 1.0 drops the false track (score 0.5): MOTA 1 - 1/8
    assert m["score_sweep"]["Car"]["fixed"]["mota"] == pytest.approx(0.875)
    assert m["sequences"] == ["0000", "0001"]
    assert m["hota"]["Car"]["sequences"]["0000"]["hota"] == pytest.approx(1.0)


def test_camera2_tracks_are_moved_into_camera0(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    labels, tracks = folders(tmp_path)
    calib = tmp_path / "calib"
    calib.mkdir()
    # camera 2 at x_cam2 = x_cam0 + 3 m (fx 700): boxes written there overlap their cars by
    # 3D IoU 1/7 only, under the 0.25 of a match
    P2 = np.array([[700.0, 0, 600, 700.0 * 3.0], [0, 700.0, 180, 0], [0, 0, 1, 0]])
    rows = [dict(car(f, 7, f), location=[f + 3.0, 1.6, 20.0]) for f in range(5)]
    write_tracking_labels(tracks / "0000.txt", labels_from_rows(rows))
    write_calib(calib / "0000.txt", Calib(P2=P2))
    args = ["eval-tracks", str(tracks), "--labels", str(labels), "--seqs", "0000"]
    out = tmp_path / "m.json"
    assert main([*args, "--json", str(out)]) == 0
    assert json.loads(out.read_text())["kitti_mot"]["Car"]["3d"]["overall"]["tp"] == 0
    assert main([*args, "--cam2-calib", str(calib), "--json", str(out)]) == 0
    k3 = json.loads(out.read_text())["kitti_mot"]["Car"]["3d"]["overall"]
    assert (k3["tp"], k3["mota"], k3["motp"]) == (5, 1.0, pytest.approx(1.0))
    capsys.readouterr()


def test_eval_tracks_names_what_is_missing(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    labels, tracks = folders(tmp_path)
    assert main(["eval-tracks", str(tracks), "--labels", str(labels), "--seqs", "0002"]) == 2
    assert "no tracks" in capsys.readouterr().err
    assert main(["eval-tracks", str(tracks), "--labels", str(tmp_path / "none")]) == 2
    assert "labels" in capsys.readouterr().err


def test_parse_sequences() -> None:
    assert parse_sequences("0000-0002") == ["0000", "0001", "0002"]
    assert parse_sequences("0001,0005,0008-0009") == ["0001", "0005", "0008", "0009"]
    with pytest.raises(ValueError, match="seqs"):
        parse_sequences("0005-0001")
    with pytest.raises(ValueError, match="seqs"):
        parse_sequences(",")
