"""Readers of your own detections: KITTI tracking files, KITTI object folders, the README's
examples, lenient lines."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from motslam.data.detection_files import detection_format, read_kitti_detections

README = Path(__file__).resolve().parents[2] / "README.md"


def _readme_block(after: str) -> list[str]:
    text = README.read_text()
    start = text.index(after)
    block = re.search(r"```text\n(.*?)```", text[start:], re.S)
    assert block is not None
    return block.group(1).strip().split("\n")


def test_the_readme_examples_read_as_documented(tmp_path: Path) -> None:
    tracking = tmp_path / "0000.txt"
    tracking.write_text("\n".join(_readme_block("KITTI tracking result file")) + "\n")
    read = read_kitti_detections(tracking)
    assert read.bad_lines == [] and len(read.labels) == 3
    np.testing.assert_array_equal(read.labels.frame, [0, 0, 1])
    np.testing.assert_allclose(read.labels.score, [0.93, 0.88, 0.91])
    np.testing.assert_allclose(read.labels.boxes3d[0], [-4.57, 1.86, 13.51, 1.65, 1.67, 3.64, 1.59])
    assert np.isnan(read.labels.boxes3d[1]).all()  # KITTI's placeholder: no 3D box

    folder = tmp_path / "object_dets"
    folder.mkdir()
    for line in _readme_block("KITTI object format"):
        name, row = line.split(":", 1)
        with open(tmp_path / name, "a") as handle:
            handle.write(row.strip() + "\n")
    assert detection_format(folder) == "kitti_object"
    read = read_kitti_detections(folder)
    assert read.bad_lines == []
    assert list(read.labels.type) == ["Car", "Cyclist", "Car"]
    np.testing.assert_array_equal(read.labels.frame, [0, 0, 1])


def test_bad_lines_are_skipped_and_named(tmp_path: Path) -> None:
    path = tmp_path / "dets.txt"
    good = "3 7 Car 0 0 -10 10 20 50 60 1.5 1.6 3.9 1 1.6 20 0.1"  # no score: 1
    path.write_text(
        f"{good}\n3 7 Car 0 0 -10 10 20 50\nx 7 Car 0 0 -10 10 20 50 60 1 1 1 1 1 1 1\n"
    )
    read = read_kitti_detections(path)
    assert len(read.labels) == 1 and read.labels.score[0] == 1.0
    assert read.labels.frame[0] == 3 and read.labels.track_id[0] == -1  # the id is ignored
    assert [b.split(": ")[0] for b in read.bad_lines] == [f"{path}:2", f"{path}:3"]
    with pytest.raises(ValueError, match="none of"):
        detection_format(tmp_path)
