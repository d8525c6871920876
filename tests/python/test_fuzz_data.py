"""Fuzzing the data readers with random files: bytes, near-valid text, broken PNGs.

Property (the house rule for files): a reader returns, or raises ``ValueError`` whose message
names the file; never another exception (``UnicodeDecodeError``, ``OSError`` from Pillow,
``OverflowError``, ``IndexError``, ...). Text files are made from the tokens the formats use
(keys, numbers, NaN / inf / huge, type names) so that many lines parse and the checks after
parsing are reached, not only the tokenizer.
"""

from __future__ import annotations

import io
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image
from test_fuzz_arrays import FUZZ, fuzz_summary, outcome  # noqa: F401  (the case count)

from motslam import data

NUMBERS = [
    "0",
    "1",
    "-1",
    "0.5",
    "1e-3",
    "721.5377",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e309",
    "-1e309",
    "1e308",
    "9" * 30,
    "-" + "9" * 25,
    "3.0",
    "1e20",
    "+2",
    "0x10",
    "1_000",
]
WORDS = [
    "P0:",
    "P1:",
    "P2:",
    "P3:",
    "R0_rect:",
    "R_rect",
    "Tr_velo_to_cam:",
    "Tr_velo_cam",
    "Tr_imu_to_velo:",
    "Tr:",
    "calib_time:",
    "Car",
    "Pedestrian",
    "Cyclist",
    "DontCare",
    "Van",
    "averyveryverylongtypename",
    "#",
    "\u00e9",
    ",",
    ";",
    "",
]


@st.composite
def text_lines(draw: st.DrawFn, sep: str = " ") -> str:
    """Lines of format-like tokens; often the field count a format wants."""
    lines = []
    for _ in range(draw(st.integers(0, 6))):
        count = draw(st.sampled_from([1, 6, 8, 10, 12, 13, 15, 16, 17, 18, 30, 0, 3]))
        tokens = draw(
            st.lists(
                st.one_of(st.sampled_from(NUMBERS), st.sampled_from(WORDS)),
                min_size=count,
                max_size=count,
            )
        )
        lead: bool = draw(st.booleans())
        if tokens and lead:
            tokens[0] = draw(st.sampled_from(["P2:", "0", "1", "2", "3", "12", "Tr:"]))
        lines.append(sep.join(tokens))
    return "\n".join(lines) + draw(st.sampled_from(["", "\n", "\n\n  \n"]))


#: One valid line of each text format (tokens), to be mutated.
TEMPLATES: list[tuple[list[str], str]] = [
    ("P2: 721.5 0 609.5 44.8 0 721.5 172.8 0.2 0 0 1 0.002".split(), " "),
    ("R0_rect: 1 0 0 0 1 0 0 0 1".split(), " "),
    ("1 0 0 0.5 0 1 0 0.1 0 0 1 2.0".split(), " "),  # poses
    ("0 2 Car 0 0 -1.57 296.7 161.7 455.2 292.9 2.0 1.8 4.4 -4.5 1.9 13.4 -1.9".split(), " "),
    ("3 -1 Pedestrian 0 1 0.2 1 2 30 60 1.7 0.6 0.8 1 1.6 8 0.1 0.93".split(), " "),
    ("0.1 1 2 3 0 0 0 1".split(), " "),  # TUM
    (["0.25"], " "),  # times
    (
        (
            "49.01 8.43 112.9 0.02 0.01 -1.3 -2.4 4.7 5.3 0.3 -0.1 0.3 0.5 9.8 0.1 0.4 9.8 "
            "-0.02 0.01 0.003 -0.02 0.01 0.004 0.3 0.1 4 10 4 4 0"
        ).split(),
        " ",
    ),  # oxts
    ("0,296.7,161.7,455.2,292.9,0.98".split(","), ","),  # RRC
    ("0,2,296.7,161.7,455.2,292.9,3.2,1.5,1.6,3.9,1,1.6,13,-1.5,-1.6".split(","), ","),
    ("0 0 0.62 1.2 1.6 14.5 4.1 1.7 1.5 -1.6".split(), " "),  # FCOS3D
]


#: Reader -> the templates of its format.
FORMATS: dict[str, list[int]] = {
    "read_calib": [0, 1],
    "read_kitti_poses": [2],
    "read_tracking_labels": [3, 4],
    "read_tum_trajectory": [5],
    "read_times": [6],
    "read_oxts": [7],
    "read_rrc_detections": [8],
    "read_pointrcnn_detections": [9],
    "read_fcos3d_file": [10],
}


@st.composite
def template_lines(draw: st.DrawFn, formats: list[int] | None = None) -> str:
    """Valid lines of one format with a few tokens replaced, dropped or added."""
    index = draw(st.sampled_from(formats or list(range(len(TEMPLATES)))))
    tokens, sep = TEMPLATES[index]
    lines = []
    for _ in range(draw(st.integers(1, 5))):
        line = list(tokens)
        for _ in range(draw(st.integers(0, 2))):
            # the leading (often integer) columns half the time
            k = draw(
                st.one_of(st.integers(0, min(2, len(line) - 1)), st.integers(0, len(line) - 1))
            )
            action = draw(st.sampled_from(["replace", "replace", "drop", "add"]))
            token = draw(st.one_of(st.sampled_from(NUMBERS), st.sampled_from(WORDS)))
            if action == "replace":
                line[k] = token
            elif action == "drop":
                del line[k]
            else:
                line.insert(k, token)
            if not line:
                line = [token]
        lines.append(sep.join(line))
    return "\n".join(lines) + "\n"


def _png(draw: st.DrawFn) -> bytes:
    mode = draw(st.sampled_from(["L", "RGB", "RGBA", "I;16", "I", "F", "1", "P", "LA", "CMYK"]))
    h, w = draw(st.integers(1, 6)), draw(st.integers(1, 6))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if mode in ("I;16",):
        image = Image.fromarray(rng.integers(0, 65536, (h, w), dtype=np.uint16))
    elif mode == "I":
        image = Image.fromarray(rng.integers(-(2**31), 2**31, (h, w), dtype=np.int32))
    elif mode == "F":
        image = Image.fromarray(rng.normal(0, 1e3, (h, w)).astype(np.float32))
    else:
        image = Image.new(mode, (w, h))
    out = io.BytesIO()
    fmt = "TIFF" if mode in ("I", "F", "CMYK") else "PNG"
    image.save(out, format=fmt)
    raw = out.getvalue()
    damage = draw(st.sampled_from(["none", "none", "truncate", "flip", "header"]))
    if damage == "truncate":
        raw = raw[: draw(st.integers(0, len(raw)))]
    elif damage == "flip" and raw:
        k = draw(st.integers(0, len(raw) - 1))
        raw = raw[:k] + bytes([raw[k] ^ 0xFF]) + raw[k + 1 :]
    elif damage == "header":
        raw = raw[:8] + draw(st.binary(max_size=40))
    return raw


@st.composite
def file_contents(draw: st.DrawFn) -> bytes:
    kind = draw(
        st.sampled_from(["template", "template", "text", "csv", "bytes", "png", "utf8-junk"])
    )
    if kind == "template":
        return draw(template_lines()).encode()
    if kind == "text":
        return draw(text_lines()).encode()
    if kind == "csv":
        return draw(text_lines(",")).encode()
    if kind == "png":
        return _png(draw)
    if kind == "utf8-junk":
        return draw(st.text(max_size=200)).encode("utf-8", "surrogatepass")
    return draw(st.binary(max_size=300))


READERS: dict[str, Callable[[Path], Any]] = {
    "read_calib": data.read_calib,
    "read_kitti_poses": data.read_kitti_poses,
    "read_tracking_labels": data.read_tracking_labels,
    "read_times": data.read_times,
    "read_tum_trajectory": data.read_tum_trajectory,
    "read_oxts": data.read_oxts,
    "read_rrc_detections": lambda p: data.read_rrc_detections(p, "Car"),
    "read_pointrcnn_detections": data.read_pointrcnn_detections,
    "read_fcos3d_file": lambda p: data.read_fcos3d_file(p, 0),
    "read_depth_png": data.read_depth_png,
    "read_instance_png": data.read_instance_png,
    "read_image": data.read_image,
    "image_size": data.image_size,
}


def _read(name: str, path: Path) -> Any:
    """The reader's result, or None after a ValueError that names the file."""
    try:
        return READERS[name](path)
    except ValueError as error:
        assert path.name in str(error), f"{name}: the error does not name the file: {error}"
        raise


def _check_result(name: str, result: Any) -> None:
    if name in ("read_kitti_poses", "read_oxts", "read_times"):
        assert isinstance(result, np.ndarray)
    if name == "read_kitti_poses":
        assert result.ndim == 3 and result.shape[1:] == (4, 4)
        assert np.all(result[:, 3] == [0, 0, 0, 1])
    if name == "read_depth_png":
        assert result.dtype == np.float32 and result.ndim == 2
    if name == "read_image":
        assert result.dtype == np.uint8 and result.ndim in (2, 3)


@FUZZ
@given(name=st.sampled_from(sorted(FORMATS)), data=st.data())
def test_text_readers_on_near_valid_files(name: str, data: st.DataObject) -> None:
    """Each text reader on lines of its own format, a few tokens changed."""
    content = data.draw(template_lines(FORMATS[name])).encode()
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzzed_input.txt"
        path.write_bytes(content)
        result = outcome(f"{name} (its format)", lambda: _read(name, path))
        if result is not None:
            _check_result(name, result)


@st.composite
def images(draw: st.DrawFn) -> bytes:
    return _png(draw)


@FUZZ
@given(content=images())
def test_image_readers_on_damaged_images(content: bytes) -> None:
    """PNG / TIFF files of every mode, some truncated or with a flipped byte."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzzed_input.png"
        path.write_bytes(content)
        for name in ("read_depth_png", "read_instance_png", "read_image", "image_size"):
            result = outcome(f"{name} (images)", lambda name=name: _read(name, path))  # type: ignore[misc]
            if result is not None:
                _check_result(name, result)


@FUZZ
@given(content=file_contents())
def test_readers_on_random_files(content: bytes) -> None:
    """Every reader on the same random file."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzzed_input.txt"
        path.write_bytes(content)
        for name in sorted(READERS):
            result = outcome(name, lambda name=name: _read(name, path))  # type: ignore[misc]
            if result is not None:
                _check_result(name, result)


@FUZZ
@given(content=file_contents())
def test_sequence_folder_with_random_files(content: bytes) -> None:
    """A sequence folder whose calib.txt and poses.txt are random: Sequence raises
    ValueError (or FileNotFoundError for what is missing: the folder has no images)."""
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "image_02").mkdir()
        Image.new("L", (4, 3)).save(root / "image_02" / "000000.png")
        calib = b"P2: 100 0 2 0 0 100 1.5 0 0 0 1 0\n"
        (root / "calib.txt").write_bytes(content if len(content) % 2 else calib)
        pose = b"1 0 0 0 0 1 0 0 0 0 1 0\n"
        (root / "poses.txt").write_bytes(content if len(content) % 3 else pose)

        def load() -> Any:
            seq = data.Sequence(root)
            return len(seq), seq.K, seq.poses, seq.image_size, seq.times

        try:
            outcome("Sequence", load)
        except FileNotFoundError as error:
            assert os.fspath(root) in str(error) or error.filename


# --- what the fuzzing found (fixed in motslam.data), as plain regression tests -----------------


def test_non_utf8_text_names_the_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "poses.txt"
    path.write_bytes(b"1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 \x80\n")
    with pytest.raises(ValueError, match=r"poses.txt:2: not UTF-8 text \(byte 0x80"):
        data.read_kitti_poses(path)


@pytest.mark.parametrize("content", [b"", b"not an image", b"\x89PNG\r\n\x1a\n\x00\x00"])
def test_unreadable_images_raise_value_error_naming_the_file(
    tmp_path: Path, content: bytes
) -> None:
    path = tmp_path / "broken.png"
    path.write_bytes(content)
    for reader in (data.read_image, data.read_depth_png, data.read_instance_png, data.image_size):
        with pytest.raises(ValueError, match=r"broken.png: not a readable"):
            reader(path)
    with pytest.raises(FileNotFoundError):
        data.read_image(tmp_path / "absent.png")


def test_integers_beyond_int64_name_the_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "label.txt"
    row = "2 Car 0 0 -1.57 296.7 161.7 455.2 292.9 2.0 1.8 4.4 -4.5 1.9 13.4 -1.9"
    path.write_text(f"0 {row}\n{'9' * 30} {row}\n")
    with pytest.raises(ValueError, match=r"label.txt:2: expected an integer frame \(int64\)"):
        data.read_tracking_labels(path)
    path.write_text("1e20,296.7,161.7,455.2,292.9,0.98\n")
    with pytest.raises(ValueError, match=r"label.txt:1: expected an integer frame \(int64\)"):
        data.read_rrc_detections(path, "Car")
