"""``times.txt``: one timestamp in seconds a line (KITTI odometry / tracking style)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from motslam.data._text import PathLike, fmt, iter_lines, location, parse_floats, write_text


def read_times(path: PathLike) -> npt.NDArray[np.float64]:
    """Read one number a line as (N,) float64 seconds.

    The times must be finite and increase line by line, as ``System.step`` requires of its
    frames: a file that breaks this raises ``ValueError`` naming the file and the line here,
    rather than failing frames later in a run.
    """
    values: list[float] = []
    for lineno, fields in iter_lines(path):
        t = float(parse_floats(fields, path, lineno, count=1, what="a timestamp")[0])
        check_next_time(t, values[-1] if values else None, path, lineno)
        values.append(t)
    return np.array(values, dtype=np.float64)


def check_next_time(t: float, previous: float | None, path: PathLike, lineno: int) -> None:
    """Raise ``ValueError`` at ``path:lineno`` unless ``t`` is finite and after ``previous``."""
    if not np.isfinite(t):
        raise ValueError(f"{location(path, lineno)}: expected a finite timestamp, got {t!r}")
    if previous is not None and not t > previous:
        raise ValueError(
            f"{location(path, lineno)}: timestamps must increase: {t!r} follows {previous!r}"
        )


def write_times(path: PathLike, times: npt.ArrayLike) -> None:
    """Write (N,) seconds, one a line (they read back exactly)."""
    array = np.asarray(times, dtype=np.float64)
    if array.ndim != 1:
        raise ValueError(f"times: expected shape (N,), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError("times: expected finite numbers")
    write_text(path, [fmt(t) for t in array])
