"""Fuzzing System.load: damaged map files, and files whose damage the checksum cannot see.

Properties:

* A saved file with bytes flipped, cut, inserted or replaced is refused with ``ValueError``
  (the header's size and the CRC-32 see it); never a crash, never another exception.
* The same damage with the file size and the CRC-32 recomputed (a file written by a buggy or
  hostile tool, which the checksum cannot catch) reaches the parser: it is refused with
  ``ValueError``, or it loads; a loaded system then steps a few frames without crashing, and
  each step gives a finite pose or a ``ValueError``.

The saved files are small: a smooth random texture of 96 x 160 pixels at 8 m with two detected
boxes, a few frames into tracking, so the file holds keyframes, map points, SORT
tracks and objects.
"""

from __future__ import annotations

import struct
import zlib
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_fuzz_arrays import CASES, FUZZ, fuzz_summary, outcome  # noqa: F401  (the case count)

import motslam
from motslam import _core
from motslam.frame import Detections, FrameInput

H, W = 96, 160
CAMERA = _core.PinholeCamera(100.0, 100.0, 80.0, 48.0, W, H)
#: magic (8), format version (uint32), file size (uint64): the fixed header (system_archive.cc).
SIZE_OFFSET = 12
HEADER = 20


def _frames(n: int) -> list[FrameInput]:
    """A smooth random texture at 8 m panning 1 px a frame, with two detected cars."""
    rng = np.random.default_rng(7)
    coarse = rng.integers(0, 256, size=(H // 4, W // 4), dtype=np.uint8)
    image = cv2.resize(coarse, (W, H), interpolation=cv2.INTER_CUBIC)
    depth = np.full((H, W), 8.0, np.float32)
    frames = []
    for i in range(n):
        boxes = np.array([[20.0 + 2 * i, 30.0, 50.0 + 2 * i, 60.0], [100.0, 40.0, 130.0, 70.0]])
        masks = np.zeros((2, H, W), bool)
        for k, (x1, y1, x2, y2) in enumerate(boxes.astype(int)):
            masks[k, y1:y2, x1:x2] = True
        detections = Detections(
            boxes=boxes,
            scores=np.array([0.95, 0.97]),
            labels=np.array([1, 1], np.int32),
            masks=masks,
            boxes3d=np.array(
                [[-1.5, 0.0, 8.0, 1.5, 1.6, 3.9, 0.1], [1.5, 0.0, 8.0, 1.5, 1.6, 3.9, 0.0]]
            ),
        )
        frames.append(
            FrameInput(
                image=np.roll(image, i, axis=1),
                depth=depth,
                detections=detections,
                timestamp=0.1 * i,
            )
        )
    return frames


FRAMES = _frames(8)


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    """The bytes of a system saved after 5 frames."""
    system = motslam.System(
        _core.Config(
            camera=CAMERA,
            n_features=300,
            n_levels=3,
            init_min_depth_features=10,
            min_tracked_inliers=5,
        )
    )
    for frame in FRAMES[:5]:
        system.step(frame)
    path = tmp_path_factory.mktemp("saved") / "map.motslam"
    system.save(path)
    return path.read_bytes()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One folder for every example (hypothesis reuses a test's fixtures across examples)."""
    return tmp_path_factory.mktemp("fuzz_load")


@st.composite
def damage(draw: st.DrawFn, size: int) -> list[tuple[str, int, bytes]]:
    """1-3 edits of a file of ``size`` bytes: (kind, offset, bytes)."""
    edits = []
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["flip", "replace", "cut", "insert", "truncate"]))
        offset = draw(st.integers(0, size - 1))
        payload = draw(st.binary(min_size=1, max_size=16))
        edits.append((kind, offset, payload))
    return edits


def _apply(data: bytes, edits: list[tuple[str, int, bytes]]) -> bytes:
    out = bytearray(data)
    for kind, offset, payload in edits:
        offset = min(offset, max(len(out) - 1, 0))
        if kind == "flip":
            out[offset] ^= payload[0] or 0x01
        elif kind == "replace":
            out[offset : offset + len(payload)] = payload
        elif kind == "cut":
            del out[offset : offset + len(payload)]
        elif kind == "insert":
            out[offset:offset] = payload
        else:
            del out[offset:]
    return bytes(out)


def _reseal(data: bytes) -> bytes:
    """``data`` with the header's file size and the trailing CRC-32 made consistent again."""
    body = bytearray(data[:-4]) if len(data) > HEADER + 4 else bytearray(data)
    if len(body) < HEADER:
        return bytes(body)
    body[SIZE_OFFSET : SIZE_OFFSET + 8] = struct.pack("<Q", len(body) + 4)
    return bytes(body) + struct.pack("<I", zlib.crc32(bytes(body)))


def test_reseal_keeps_a_good_file_good(saved: bytes, tmp_path: Path) -> None:
    """The property below reaches the parser only if _reseal matches the format."""
    assert _reseal(saved) == saved
    path = tmp_path / "map.motslam"
    path.write_bytes(_reseal(saved))
    assert motslam.System.load(path).step(FRAMES[5]).tracking_state == "ok"


@FUZZ
@given(data=st.data())
def test_damaged_files_are_refused(saved: bytes, workdir: Path, data: st.DataObject) -> None:
    edits = data.draw(damage(len(saved)))
    damaged = _apply(saved, edits)
    path = workdir / "damaged.motslam"
    path.write_bytes(damaged)
    if damaged == saved:
        return
    counter = CASES.setdefault("System.load (damaged)", Counter())
    with pytest.raises(ValueError, match="damaged.motslam") as error:
        motslam.System.load(path)
    counter[type(error.value).__name__] += 1


@FUZZ
@given(data=st.data())
def test_resealed_damage_is_refused_or_loads_and_steps(
    saved: bytes, workdir: Path, data: st.DataObject
) -> None:
    damaged = _reseal(_apply(saved, data.draw(damage(len(saved)))))
    path = workdir / "resealed.motslam"
    path.write_bytes(damaged)
    system = outcome("System.load (resealed)", lambda: motslam.System.load(path))
    if system is None:
        return
    for frame in FRAMES[5:]:
        result = outcome("System.step (after a resealed load)", lambda f=frame: system.step(f))
        if result is not None:
            assert np.all(np.isfinite(np.asarray(result.T_wc)))
