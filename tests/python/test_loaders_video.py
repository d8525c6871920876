"""A video file as a source: container timestamps, frame count, seeking, --start/--end."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from motslam.cli import main
from motslam.loaders import VideoLoader, detect_layout, open_loader

av = pytest.importorskip("av", reason="the video source needs PyAV")

W, H = 96, 64
#: Presentation times of a variable-frame-rate clip, milliseconds.
PTS_MS = [0, 100, 250, 300, 420, 500, 640, 700]


def _frames(n: int) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    base = np.kron(rng.integers(0, 256, (H // 8, W // 8, 3)), np.ones((8, 8, 1))).astype(np.uint8)
    return [np.roll(base, 8 * k, axis=1) for k in range(n)]


@pytest.fixture(scope="module")
def clip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An H.264 mp4 whose frames come at uneven times (a key frame every 3 frames)."""
    path = tmp_path_factory.mktemp("video") / "clip.mp4"
    with av.open(str(path), "w") as container:
        stream = container.add_stream("libx264", rate=10)
        stream.width, stream.height, stream.pix_fmt = W, H, "yuv444p"
        stream.time_base = Fraction(1, 1000)
        stream.codec_context.time_base = Fraction(1, 1000)
        stream.options = {"crf": "0", "g": "3", "bf": "0"}
        for ms, image in zip(PTS_MS, _frames(len(PTS_MS)), strict=True):
            frame = av.VideoFrame.from_ndarray(image, format="rgb24")
            frame.pts, frame.time_base = ms, Fraction(1, 1000)
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    return path


def test_times_and_count_come_from_the_container(clip: Path) -> None:
    assert detect_layout(clip) == "video"
    loader = open_loader(clip, intrinsics="80,80,48,32")
    assert isinstance(loader, VideoLoader) and len(loader) == len(PTS_MS)
    np.testing.assert_allclose(loader.times, np.array(PTS_MS) / 1000.0, atol=1e-9)
    assert (loader.camera.width, loader.camera.height) == (W, H)
    with pytest.raises(ValueError, match="intrinsics: a video"):
        open_loader(clip)


def test_frames_in_any_order_are_the_same_pictures(clip: Path) -> None:
    frames = _frames(len(PTS_MS))
    forward = VideoLoader(clip, (80, 80, 48, 32))
    seen = [forward.image(i) for i in range(len(forward))]
    for image, want in zip(seen, frames, strict=True):  # lossless 4:4:4 up to YUV rounding
        assert np.abs(image.astype(int) - want.astype(int)).mean() < 2.0
    jumping = VideoLoader(clip, (80, 80, 48, 32))
    for i in (6, 2, 7, 0, 4, 5):  # seeks back and ahead
        assert np.array_equal(jumping.image(i), seen[i])


def test_a_file_that_is_no_video_is_named(tmp_path: Path) -> None:
    bad = tmp_path / "broken.mp4"
    bad.write_bytes(b"\x00" * 64)
    with pytest.raises(ValueError, match="broken.mp4"):
        VideoLoader(bad, (80, 80, 48, 32))


def test_run_start_end_in_frames(clip: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    code = main(["run", str(clip), "--intrinsics", "80,80,48,32", "--out", str(out),
                 "--start", "2", "--end", "6", "--quiet"])  # fmt: skip
    assert code == 0
    states = (out / "states.txt").read_text().split()
    assert states[0::2] == ["2", "3", "4", "5"]
