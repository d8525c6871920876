"""The SLAM system's Python face: :class:`System` takes :class:`~motslam.frame.FrameInput`s.

The engine is the C++ ``motslam._core.System``; this class only unpacks a ``FrameInput`` into
the arrays ``step`` takes, without copies, so the same call works from scripts, notebooks and
training loops (torch CPU tensors go through ``numpy()``).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import numpy.typing as npt

from motslam import _core
from motslam.frame import FrameInput

Config = _core.Config
StepResult = _core.StepResult


class System:
    """Monocular dynamic SLAM, one :meth:`step` per frame (docs/design.md section 3).

    Args:
        config: the settings; ``Config(camera=PinholeCamera(fx, fy, cx, cy, w, h))`` at least.

    ``step`` raises ``ValueError`` naming the field of a bad frame and leaves the system as it
    was (the engine checks every frame once, :mod:`motslam.validation` lists the rules);
    tracking loss is reported in ``StepResult.tracking_state``, not raised. Timestamps must
    increase strictly from one accepted frame to the next.

    :meth:`save` writes the whole state to a file and :meth:`load` makes a system from one
    that continues exactly as the saved system would have.

    With ``config.mapping = "thread"`` a keyframe's local mapping runs on its own thread, so
    ``step`` never waits for a local BA (its ``T_wc`` is then the tracking pose; the BA reaches
    :meth:`trajectory`); :meth:`save`, :meth:`trajectory`, :meth:`map_points` and the counts
    wait for the mapper to go idle, and a deleted system stops it. Runs are then not
    bit-for-bit repeatable; ``"inline"`` (default) is.
    """

    def __init__(self, config: _core.Config) -> None:
        if not isinstance(config, _core.Config):
            raise ValueError(f"config: expected a motslam.Config, got {type(config).__name__}")
        self._engine = _core.System(config)  # checks the settings (Config.check)

    @property
    def config(self) -> _core.Config:
        """The settings the system runs with."""
        return self._engine.config

    def step(self, frame: FrameInput) -> _core.StepResult:
        """Track one frame; returns its camera pose ``T_wc`` and tracking state.

        Raises ``ValueError`` for a bad field, and for a timestamp not greater than the
        previous accepted frame's; a rejected frame leaves the system unchanged.
        """
        return self._engine.step(**frame.engine_arguments())

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the whole state (settings, map, tracking, objects, trajectory) to ``path``.

        The file is the versioned motslam format (a checksum guards it); it is written to a
        temporary file first and renamed over ``path``, so an interrupted save leaves no
        half-written file. Safe between steps from any thread (a running step is waited for).
        Raises ``OSError`` when the file cannot be written.
        """
        self._engine.save(os.fspath(path))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> System:
        """A new system from a file written by :meth:`save`.

        Stepping it gives the outputs the saved system would have given had it never stopped
        (the increasing-timestamp check included). Raises ``FileNotFoundError`` (an
        ``OSError``) when the file cannot be read, and ``ValueError`` naming the file for one
        that is not a motslam map file, has a newer format version, is truncated or corrupt;
        nothing is half-loaded: the caller's systems are untouched.
        """
        engine = _core.System.load(os.fspath(path))
        system = cls.__new__(cls)
        system._engine = engine
        return system

    def trajectory(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """``(timestamps (N,), T_wc (N, 4, 4))`` of every tracked frame, refined by the BA."""
        times, poses = self._engine.trajectory()
        return np.asarray(times, np.float64), np.asarray(poses, np.float64)

    def map_points(self) -> npt.NDArray[np.float64]:
        """(M, 3) world positions of the map points."""
        return np.asarray(self._engine.map_points())

    def last_mapping_stats(self) -> dict[str, int | float]:
        """What the last keyframe's local mapping did: counts, and ``ba_seconds``, the wall time
        of its local BA (the object local BA in ``motslam`` mode with ``object_ba``, whose
        foreground part ``object_ba_objects`` / ``_points`` / ``_observations`` count)."""
        return self._engine.last_mapping_stats()  # a new dict per call

    def mapping_thread_stats(self) -> dict[str, Any]:
        """``Config.mapping == "thread"``: totals of the mapping thread so far (``keyframes``,
        ``aborted_bas``, ``skipped_bas``, ``discarded``, ``max_queued``) and ``seconds``, the
        wall time of each keyframe's local mapping; all zero inline."""
        return self._engine.mapping_thread_stats()  # a new dict per call

    @property
    def num_keyframes(self) -> int:
        """Keyframes in the map."""
        return int(self._engine.num_keyframes)
