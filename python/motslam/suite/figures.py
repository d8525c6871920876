"""The report's figures (matplotlib, PNG): per-sequence bars with their spread over seeds, and
the trajectories seen from above. Each carries, in small print at its foot, the command and
the git revision that made it."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import numpy.typing as npt  # noqa: E402

#: Colours of the modes and of the system / raw detections.
COLOURS = {
    "rgbd": "#4c72b0",
    "mono": "#dd8452",
    "motslam": "#55a868",
    "system": "#55a868",
    "raw": "#8172b2",
}


def _finish(fig: plt.Figure, path: str | os.PathLike[str], stamp: str) -> Path:
    """Lay out, stamp, write as PNG and close a figure; its path."""
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    _footer(fig, stamp)
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _footer(fig: plt.Figure, stamp: str) -> None:
    fig.text(0.005, 0.005, stamp, fontsize=6, color="#555555", ha="left", va="bottom")


def bar_chart(
    path: str | os.PathLike[str],
    groups: Sequence[str],
    series: Mapping[str, Sequence[Sequence[float]]],
    ylabel: str,
    title: str,
    stamp: str,
) -> Path:
    """Grouped bars: per group (a sequence) one bar per series (a mode), its height the mean
    over the seeds, its whisker the standard deviation (with two seeds or more), each seed a
    dot. ``series[name][g]`` lists the seeds' values of group ``g`` (NaN: no value)."""
    n = max(1, len(series))
    width = 0.8 / n
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(groups) * n * 0.6 + 2), 3.6))
    x = np.arange(len(groups), dtype=float)
    for k, (name, per_group) in enumerate(series.items()):
        colour = COLOURS.get(name.split()[0], None)
        pos = x - 0.4 + width * (k + 0.5)
        means, sds = [], []
        for values in per_group:
            v = np.asarray([f for f in values if f is not None and np.isfinite(f)], dtype=float)
            means.append(float(v.mean()) if v.size else np.nan)
            sds.append(float(v.std(ddof=1)) if v.size > 1 else 0.0)
        ax.bar(pos, np.nan_to_num(means), width * 0.9, yerr=sds, capsize=2, label=name,
               color=colour, alpha=0.85)  # fmt: skip
        for p, values in zip(pos, per_group, strict=True):
            dots = [f for f in values if f is not None and np.isfinite(f)]
            ax.plot([p] * len(dots), dots, "k.", markersize=3)
    ax.set_xticks(x)
    ax.set_xticklabels(groups, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7)
    ax.grid(axis="y", alpha=0.3)
    return _finish(fig, path, stamp)


def trajectory_panels(
    path: str | os.PathLike[str],
    title: str,
    panels: Sequence[tuple[str, npt.NDArray[np.float64], dict[str, npt.NDArray[np.float64]]]],
    stamp: str,
) -> Path:
    """One panel per seed, seen from above (x right, z forward): the ground-truth camera path
    and each mode's estimate, Sim(3)-aligned to it. ``panels``: (panel title, ground-truth
    positions (N, 3), mode -> aligned positions (K, 3))."""
    n = max(1, len(panels))
    fig, axes = plt.subplots(1, n, figsize=(3.4 * n + 0.6, 3.6), squeeze=False)
    for ax, (name, gt, est) in zip(axes[0], panels, strict=False):
        ax.plot(gt[:, 0], gt[:, 2], "k-", lw=2.0, label="ground truth")
        for mode, p in est.items():
            ax.plot(p[:, 0], p[:, 2], "-", lw=1.0, color=COLOURS.get(mode), label=mode)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    fig.suptitle(title, fontsize=10)
    return _finish(fig, path, stamp)
