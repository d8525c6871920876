"""Shared helpers of the text readers and writers: line splitting, number parsing, formatting.

Every reader reports a malformed line as ``ValueError("<file>:<line>: <what is wrong>")`` so the
user can open the file at the right place.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import numpy.typing as npt

PathLike = str | os.PathLike[str]


def location(path: PathLike, lineno: int) -> str:
    """``"<path>:<lineno>"``, the prefix of every parse error."""
    return f"{os.fspath(path)}:{lineno}"


def read_text(path: PathLike) -> str:
    """The whole file as UTF-8 text; bytes that are not UTF-8 raise ``ValueError`` naming the
    file and the line (``UnicodeDecodeError`` names neither)."""
    raw = Path(path).read_bytes()
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as error:
        lineno = raw.count(b"\n", 0, error.start) + 1
        raise ValueError(
            f"{location(path, lineno)}: not UTF-8 text (byte {raw[error.start]:#04x}: "
            f"{error.reason})"
        ) from None


def iter_lines(path: PathLike, sep: str | None = None) -> Iterator[tuple[int, list[str]]]:
    """Yield ``(line number, fields)`` for each non-blank line of a text file.

    ``sep`` None splits on runs of whitespace; otherwise on that separator (fields stripped).
    Line numbers start at 1 and count blank lines too. A file that is not UTF-8 raises
    ``ValueError`` naming the file and the line.
    """
    for lineno, line in enumerate(io.StringIO(read_text(path), newline=None), start=1):
        text = line.strip()
        if not text:
            continue
        if sep is None:
            yield lineno, text.split()
        else:
            yield lineno, [field.strip() for field in text.split(sep)]


def parse_float(token: str, path: PathLike, lineno: int, what: str = "a number") -> float:
    """``float(token)`` or a ``ValueError`` naming the file, line and field."""
    try:
        return float(token)
    except ValueError:
        raise ValueError(f"{location(path, lineno)}: expected {what}, got {token!r}") from None


_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1


def parse_int(token: str, path: PathLike, lineno: int, what: str = "an integer") -> int:
    """``int(token)`` or a ``ValueError`` naming the file, line and field.

    Integral floats written as ``"3.0"`` or ``"3.000000"`` are accepted too. The value must
    fit an int64 (the readers store integer columns as int64).
    """
    value: int | None = None
    try:
        value = int(token)
    except ValueError:
        try:
            number = float(token)
        except ValueError:
            number = math.nan
        if math.isfinite(number) and number == int(number):
            value = int(number)
    if value is None or not _INT64_MIN <= value <= _INT64_MAX:
        raise ValueError(f"{location(path, lineno)}: expected {what} (int64), got {token!r}")
    return value


def parse_floats(
    tokens: list[str], path: PathLike, lineno: int, count: int | None = None, what: str = ""
) -> npt.NDArray[np.float64]:
    """Parse all tokens as floats; with ``count``, require exactly that many."""
    if count is not None and len(tokens) != count:
        label = f" for {what}" if what else ""
        raise ValueError(
            f"{location(path, lineno)}: expected {count} numbers{label}, got {len(tokens)}"
        )
    return np.array([parse_float(t, path, lineno) for t in tokens], dtype=np.float64)


def fmt(value: float) -> str:
    """Shortest text that reads back as exactly ``value`` (integral values without ``.0``)."""
    value = float(value)
    if math.isfinite(value) and value == int(value) and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


def fmt_row(values: npt.ArrayLike) -> str:
    """Space-separated :func:`fmt` of each value."""
    return " ".join(fmt(v) for v in np.asarray(values, dtype=np.float64).ravel())


def write_text(path: PathLike, lines: list[str]) -> None:
    """Write lines (each ending in a newline), creating parent folders."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    with open(target, "w", encoding="utf-8") as handle:
        handle.writelines(line + "\n" for line in lines)
