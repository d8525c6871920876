"""Run motslam on a plain folder of images: any camera, given its pinhole intrinsics.

    python examples/image_folder.py FOLDER --intrinsics fx,fy,cx,cy --out /tmp/run
    python examples/image_folder.py ../shared/data/kitti_odom_snippets/seq06_f000-050/image_0 \\
        --intrinsics 707.0912,707.0912,601.8873,183.1104 \\
        --poses ../shared/data/kitti_odom_snippets/seq06_f000-050/poses.txt --out /tmp/seq06

The images are read in name order (PNG, JPEG, ...) and tracked monocularly (no depth, no
detections). With ``--poses`` (ground truth, KITTI format) the run is scored and the
trajectory drawn against it. The command-line twin is
``motslam run --images FOLDER --intrinsics fx,fy,cx,cy --out OUT``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from motslam.eval import format_metrics
from motslam.loaders import ImageFolderLoader
from motslam.run import describe_source, run_loader
from motslam.viz import write_plots


def main() -> None:
    """Parse the arguments, run, print the scores, draw the pictures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", type=Path, help="folder of images, read in name order")
    parser.add_argument("--intrinsics", required=True, help="fx,fy,cx,cy in pixels")
    parser.add_argument("--fps", type=float, default=10.0, help="frame rate (timestamps)")
    parser.add_argument("--poses", type=Path, default=None, help="ground truth T_wc (KITTI)")
    parser.add_argument("--end", type=int, default=None, help="frame to stop before")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    args = parser.parse_args()

    loader = ImageFolderLoader(args.folder, args.intrinsics, fps=args.fps, poses=args.poses)
    print(f"{loader}: camera {loader.camera}")
    info = describe_source(args.folder, intrinsics=args.intrinsics)
    result = run_loader(loader, args.out / "run", mode="mono", end=args.end, source_info=info)
    print(f"states: {', '.join(f'{s} x{result.states.count(s)}' for s in set(result.states))}")
    if result.metrics is not None:
        print(format_metrics(result.metrics))
    for path in write_plots(args.out / "run", args.out / "plots", gt_dir=result.gt_dir, overlays=4):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
