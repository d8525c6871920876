"""Per-stage step timings of a run: ``motslam run --profile``'s table and ``timings.csv``."""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: The stages of ``StepResult.timings``, in the order a step runs them ("total" is the engine's
#: whole step; "conversion", the binding's copy of the inputs, lies outside it).
STAGES = (
    "conversion",
    "validation",
    "extraction",
    "mot",
    "map_wait",
    "tracking",
    "objects",
    "mapping",
)


@dataclass
class StepTimingLog:
    """The timings of every stepped frame, with whether it made a keyframe."""

    rows: list[dict[str, Any]] = field(default_factory=list)

    def add(self, frame: int, result: Any) -> None:
        """Record ``result.timings`` (milliseconds per stage) of frame index ``frame``."""
        timings = dict(getattr(result, "timings", {}))
        row: dict[str, Any] = {"frame": frame, "keyframe": bool(result.is_keyframe)}
        for stage in (*STAGES, "total"):
            row[stage] = float(timings.get(stage, float("nan")))
        self.rows.append(row)

    def write_csv(self, path: str | os.PathLike[str]) -> None:
        """One line per frame: frame, keyframe (0/1), then milliseconds per stage and total."""
        names = ["frame", "keyframe", *STAGES, "total"]
        with open(path, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(names)
            for row in self.rows:
                writer.writerow(
                    [row["frame"], int(row["keyframe"])]
                    + [f"{row[name]:.3f}" for name in names[2:]]
                )

    def column(self, stage: str, keyframes: bool | None = None) -> np.ndarray:
        """Milliseconds of ``stage`` per frame; only keyframes (True) or only others (False)."""
        values = [r[stage] for r in self.rows if keyframes is None or r["keyframe"] == keyframes]
        return np.asarray(values, np.float64)

    def table(self) -> str:
        """Median, p95 and mean milliseconds per stage, and each stage's share of the total."""
        lines = [
            "| stage | median ms | p95 ms | mean ms | share of total |",
            "|---|---|---|---|---|",
        ]
        total = float(np.sum(self.column("total"))) if self.rows else 0.0

        def line(name: str, values: np.ndarray, share: str) -> str:
            if values.size == 0:
                return f"| {name} | - | - | - | {share} |"
            return (
                f"| {name} | {np.median(values):.2f} | {np.percentile(values, 95):.2f} "
                f"| {np.mean(values):.2f} | {share} |"
            )

        for stage in STAGES:
            values = self.column(stage)
            share = f"{100 * np.sum(values) / total:.1f} %" if total > 0 else "-"
            lines.append(line(stage, values, share))
        lines.append(line("total", self.column("total"), "100 %"))
        n_kf = int(sum(r["keyframe"] for r in self.rows))
        lines.append(line(f"total, {n_kf} keyframes", self.column("total", True), ""))
        lines.append(
            line(f"total, {len(self.rows) - n_kf} other frames", self.column("total", False), "")
        )
        return "\n".join(lines)
