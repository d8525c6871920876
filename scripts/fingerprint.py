"""Bit-for-bit fingerprint of the engine's outputs on fixed inputs, for refactors that must not
change behaviour: run it before and after, and compare the two JSON files.

    .venv/bin/python scripts/fingerprint.py OUT.json [--cache DIR] [--set FIELD=VALUE ...]

Fourteen runs: synthetic urban (1242x375, 50 frames) in the three modes, highway and parked
(621x188, 40 frames), static (621x188, 30 frames) in the three modes, the replay of the shared
KITTI tracking sequence 0005 (60 frames, precomputed detections), parked with four Config
variants (static objects, point fusion, tentative objects with both object-BA priors, a bounded
map) and the real KITTI 06 frames in mono mode. Each run hashes every field of every StepResult,
the refined trajectory, the map points and the last mapping statistics (times left out). The
hashes hold on one machine and build; another CPU or compiler may round differently, so this
is a developer's tool, not a test. Sequences are rendered once into the cache folder. ``--set``
changes top-level ``Config`` fields in every run (``ba_use_ceres=true``: the reference solver).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from motslam import _core
from motslam.config_file import settings_from_pairs
from motslam.data import Sequence
from motslam.frame import FrameInput
from motslam.frontends import OracleFrontend, PrecomputedFrontend
from motslam.loaders import ImageFolderLoader
from motslam.sim import generate
from motslam.system import System

SHARED = Path(
    os.environ.get("MOTSLAM_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)
SYNTHETIC = [
    ("urban", 50, 1242, 375, ("motslam", "rgbd", "mono")),
    ("highway", 40, 621, 188, ("motslam",)),
    ("parked", 40, 621, 188, ("motslam",)),
    ("static", 30, 621, 188, ("motslam", "rgbd", "mono")),
]
VARIANTS: dict[str, dict[str, Any]] = {
    "static_on": {"static_object_max_speed": 0.5},
    "fuse": {"fuse_points": True},
    "tent": {
        "report_tentative_objects": True,
        "object_ba_detection_prior": True,
        "object_ba_smoothness_prior": True,
    },
    "bound": {"max_keyframes": 20},
}


def _digest(h: Any, a: Any) -> None:
    a = np.ascontiguousarray(np.asarray(a))
    h.update(str(a.dtype).encode())
    h.update(str(a.shape).encode())
    h.update(a.tobytes())


SETTINGS: dict[str, Any] = {}  # --set, applied to every run


def run(frames: list[FrameInput], camera: _core.PinholeCamera, mode: str, **cfg: Any) -> str:
    """The hash of one run's outputs."""
    system = System(_core.Config(camera=camera, mode=mode, **{**SETTINGS, **cfg}))
    h = hashlib.sha256()
    for f in frames:
        out = system.step(f)
        _digest(h, out.T_wc)
        h.update(out.tracking_state.encode())
        counts = [out.num_tracked, int(out.is_keyframe), out.num_object_keypoints]
        _digest(h, counts + [out.num_static_object_keypoints, out.num_object_points])
        for o in out.objects:
            flags = [int(o.has_pose), int(o.confirmed), int(o.is_static)]
            _digest(h, [o.track_id, o.label, o.detection_index, o.num_points, *flags])
            for a in (o.T_wo, o.dims, o.velocity, o.box, [o.score]):
                _digest(h, a)
            h.update(o.pose_source.encode())
    times, poses = system.trajectory()
    _digest(h, times)
    _digest(h, poses)
    _digest(h, system.map_points())
    # Times left out, and the mapping thread's counters (zero inline), so that the hashes of an
    # inline run compare with those of builds before Config.mapping.
    thread_only = ("aborted_bas", "skipped_bas", "discarded")
    stats = {
        k: v
        for k, v in system.last_mapping_stats().items()
        if "seconds" not in k and k not in thread_only
    }
    h.update(json.dumps(stats, sort_keys=True).encode())
    return h.hexdigest()[:16]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", help="JSON file of the hashes")
    parser.add_argument("--cache", default="/tmp/motslam_fingerprint", help="rendered sequences")
    parser.add_argument("--set", nargs="*", default=[], metavar="FIELD=VALUE")
    args = parser.parse_args()
    try:
        SETTINGS.update(settings_from_pairs(args.set))
    except ValueError as err:
        parser.error(str(err))
    cache = Path(args.cache)
    result: dict[str, str] = {}

    def record(name: str, value: str, t0: float) -> None:
        result[name] = value
        print(f"{name:22s} {value}  {time.time() - t0:5.1f} s", flush=True)

    for scenario, n, w, h, modes in SYNTHETIC:
        folder = cache / scenario
        if not (folder / "calib.txt").exists():
            generate(scenario, folder, frames=n, seed=0, width=w, height=h)
        seq = Sequence(folder)
        oracle = OracleFrontend(seq)
        frames = [oracle[i] for i in range(len(oracle))]
        for mode in modes:
            t0 = time.time()
            record(f"{scenario}/{mode}", run(frames, seq.camera, mode), t0)
        if scenario == "parked":
            for name, cfg in VARIANTS.items():
                t0 = time.time()
                record(f"parked/{name}", run(frames, seq.camera, "motslam", **cfg), t0)
    replay = cache / "replay0005"
    if not (replay / "calib.txt").exists():
        generate(
            "replay",
            replay,
            frames=60,
            kitti_root=SHARED / "kitti_tracking_train",
            kitti_seq="0005",
        )
    seq = Sequence(replay)
    pre = PrecomputedFrontend(seq)
    t0 = time.time()
    record("replay0005/motslam", run([pre[i] for i in range(len(pre))], seq.camera, "motslam"), t0)
    kitti06 = SHARED / "kitti_odom_snippets" / "seq06_f000-050"
    p0 = [float(x) for x in (kitti06 / "calib.txt").read_text().split()[:12] if not x.endswith(":")]
    loader = ImageFolderLoader(kitti06 / "image_0", intrinsics=(p0[0], p0[5], p0[2], p0[6]))
    t0 = time.time()
    record("kitti06/mono", run([loader[i] for i in range(len(loader))], loader.camera, "mono"), t0)
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
