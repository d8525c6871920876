"""A video file (``drive.mp4``, ``.mkv``, ``.avi``, ...) seen by a pinhole camera of given
intrinsics, decoded with PyAV (FFmpeg's libraries).

The frame count and every frame's timestamp come from the container: one pass over the
stream's packets (no decoding) gives their presentation times, which, sorted, are the
frames' times (seconds from the first frame). Frames are then decoded in order as the run
asks for them; a jump (``--start``, or going back) seeks to the key frame before the wanted one
and decodes forward. A frame the decoder cannot give raises ``ValueError`` naming the file and
frame, which ``motslam run`` turns into a skipped frame.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterator
from collections.abc import Sequence as SequenceOf
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from motslam._core import PinholeCamera
from motslam.loaders.base import Loader, read_frame_poses
from motslam.loaders.image_folder import parse_intrinsics

#: Frames decoded forward before a jump ahead seeks instead.
_SEEK_AHEAD = 50
#: File suffixes :func:`motslam.loaders.detect_layout` takes for a video.
VIDEO_SUFFIXES = (".mp4", ".m4v", ".mov", ".mkv", ".avi", ".webm", ".mpg", ".mpeg", ".ts")


def _av() -> Any:
    try:
        import av
    except ImportError as err:
        raise ImportError("video: reading a video file needs PyAV (pip install .[video])") from err
    return av


class VideoLoader(Loader):
    """The frames of one video stream.

    Args:
        path: the video file.
        intrinsics: ``(fx, fy, cx, cy)`` in pixels, or the text ``"fx,fy,cx,cy"``.
        poses: a KITTI-format file of ground-truth ``T_wc`` per frame, optional.
        stream: index of the video stream in the file.

    Raises ``ValueError`` naming the file when it is not a readable video or has no frames.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        intrinsics: SequenceOf[float] | str,
        poses: str | os.PathLike[str] | None = None,
        stream: int = 0,
    ) -> None:
        self.path = Path(path)
        self.name = self.path.stem
        if isinstance(intrinsics, str):
            self.intrinsics = parse_intrinsics(intrinsics)
        else:
            values = [float(v) for v in intrinsics]
            if len(values) != 4:
                raise ValueError(f"intrinsics: expected (fx, fy, cx, cy), got {intrinsics!r}")
            self.intrinsics = (values[0], values[1], values[2], values[3])
        self._stream_index = int(stream)
        self._poses_path = None if poses is None else Path(poses)
        av = _av()
        try:
            container = av.open(os.fspath(self.path))
        except (av.FFmpegError, OSError) as err:
            raise ValueError(f"{os.fspath(self.path)}: not a readable video ({err})") from None
        with container:
            streams = container.streams.video
            if len(streams) <= self._stream_index:
                raise ValueError(f"{os.fspath(self.path)}: no video stream {self._stream_index}")
            video = streams[self._stream_index]
            self._time_base = Fraction(video.time_base) if video.time_base else Fraction(1)
            self._size = (int(video.codec_context.width), int(video.codec_context.height))
            pts = [p.pts for p in container.demux(video) if p.pts is not None and p.size > 0]
        if not pts:
            raise ValueError(f"{os.fspath(self.path)}: no video frames")
        self._pts = np.array(sorted(pts), dtype=np.int64)
        self._index_of = {int(p): k for k, p in enumerate(self._pts)}
        self._container: Any = None
        self._frames: Iterator[Any] | None = None
        self._buffer: Any = None  # a decoded frame past the one last asked for
        self._pos = -1  # the last frame the open decoder gave
        self._last: tuple[int, npt.NDArray[np.uint8]] | None = None

    def __len__(self) -> int:
        return int(self._pts.shape[0])

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state.update(_container=None, _frames=None, _buffer=None, _pos=-1, _last=None)
        return state

    @functools.cached_property
    def camera(self) -> PinholeCamera:  # type: ignore[override]
        fx, fy, cx, cy = self.intrinsics
        return PinholeCamera(fx, fy, cx, cy, self._size[0], self._size[1])

    @functools.cached_property
    def times(self) -> npt.NDArray[np.float64]:  # type: ignore[override]
        seconds = (self._pts - self._pts[0]).astype(np.float64) * float(self._time_base)
        return np.asarray(seconds, dtype=np.float64)

    @functools.cached_property
    def gt_poses(self) -> npt.NDArray[np.float64] | None:  # type: ignore[override]
        if self._poses_path is None:
            return None
        return read_frame_poses(self._poses_path, len(self))

    def frame_file(self, i: int) -> str | None:
        return f"{os.fspath(self.path)} frame {self._index(i)}"

    def close(self) -> None:
        """Close the decoder (it is opened again when a frame is asked for)."""
        if self._container is not None:
            self._container.close()
        self._container, self._frames, self._buffer, self._pos = None, None, None, -1

    def _open_at(self, j: int) -> None:
        """A decoder whose next frame is at or before frame ``j`` (the key frame before it)."""
        av = _av()
        self.close()
        self._container = av.open(os.fspath(self.path))
        video = self._container.streams.video[self._stream_index]
        video.thread_type = "AUTO"
        if j > 0:
            self._container.seek(int(self._pts[j]), stream=video, backward=True)
        self._frames = iter(self._container.decode(video))

    def image(self, i: int) -> npt.NDArray[np.uint8]:
        j = self._index(i)
        if self._last is not None and self._last[0] == j:
            return self._last[1]  # a front-end reads its frame again (the networks' input)
        image = self._decode(j)
        self._last = (j, image)
        return image

    def _decode(self, j: int) -> npt.NDArray[np.uint8]:
        if self._frames is None or j <= self._pos or j > self._pos + _SEEK_AHEAD:
            self._open_at(j)
        assert self._frames is not None
        av = _av()
        while True:
            frame = self._buffer
            self._buffer = None
            if frame is None:
                try:
                    frame = next(self._frames)
                except StopIteration:
                    break
                except av.FFmpegError as err:
                    self.close()
                    raise ValueError(
                        f"{os.fspath(self.path)}: frame {j} could not be decoded ({err})"
                    ) from None
            k = None if frame.pts is None else self._index_of.get(int(frame.pts))
            if k is None or k < j:
                self._pos = max(self._pos, -1 if k is None else k)
                continue
            if k == j:
                self._pos = j
                return np.asarray(frame.to_ndarray(format="rgb24"), dtype=np.uint8)
            self._buffer, self._pos = frame, j  # the stream has no picture for frame j
            break
        raise ValueError(f"{os.fspath(self.path)}: frame {j} could not be decoded")
