"""The per-frame API inside a PyTorch loop: tensors in, numpy out.

    python examples/torch_loop.py --frames 20

A ``torch.utils.data.Dataset`` serves each frame of a synthetic sequence as tensors (as a
training pipeline would: uint8 image, float depth, detection boxes). The loop hands them to
``System.step`` through ``Tensor.numpy()``, which shares memory with the tensor (no copy; CPU
tensors), and turns the pose the engine returns (a numpy array) back into a tensor without a
copy (``torch.from_numpy``), here to compute a pose-error "loss" against the ground truth.
``step`` releases the GIL, so DataLoader workers and other threads keep running meanwhile.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

import motslam
from motslam.frame import Detections, FrameInput
from motslam.loaders import SequenceLoader
from motslam.sim import generate


class FrameTensors(Dataset[dict[str, torch.Tensor]]):
    """Frames of a sequence folder as dicts of CPU tensors."""

    def __init__(self, loader: SequenceLoader) -> None:
        self.loader = loader

    def __len__(self) -> int:
        return len(self.loader)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        frame = self.loader[i]
        det = frame.detections
        assert frame.depth is not None
        return {
            "image": torch.from_numpy(frame.image),  # (H, W, 3) uint8
            "depth": torch.from_numpy(frame.depth),  # (H, W) float32 metres
            "boxes": torch.from_numpy(det.boxes),  # (N, 4) float64
            "scores": torch.from_numpy(det.scores),
            "labels": torch.from_numpy(det.labels),
            "boxes3d": torch.from_numpy(det.boxes3d),
            "timestamp": torch.tensor(frame.timestamp, dtype=torch.float64),
            "T_wc_gt": torch.from_numpy(self.loader.truth(i).T_wc),  # type: ignore[arg-type]
        }


def frame_from_tensors(batch: dict[str, torch.Tensor]) -> FrameInput:
    """A FrameInput viewing the tensors' memory (``Tensor.numpy()`` does not copy)."""
    det = Detections(
        boxes=batch["boxes"].numpy(),
        scores=batch["scores"].numpy(),
        labels=batch["labels"].numpy(),
        boxes3d=batch["boxes3d"].numpy(),
    )
    return FrameInput(
        image=batch["image"].numpy(),
        depth=batch["depth"].numpy(),
        detections=det,
        timestamp=float(batch["timestamp"]),
    )


def main() -> None:
    """Render a small sequence, run the loop, print the per-frame pose error."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=20, help="number of frames")
    parser.add_argument("--workers", type=int, default=1, help="DataLoader workers")
    args = parser.parse_args()

    root = Path(tempfile.mkdtemp(prefix="motslam_torch_"))
    seq = generate("urban", root / "seq", frames=args.frames, seed=0, width=621, height=188)
    loader = SequenceLoader(seq, frontend="oracle")
    data = DataLoader(FrameTensors(loader), batch_size=None, num_workers=args.workers)
    system = motslam.System(motslam.Config(camera=loader.camera, mode="motslam"))

    errors = []
    for batch in data:
        frame = frame_from_tensors(batch)
        assert np.shares_memory(frame.image, batch["image"].numpy())  # no copy on the way in
        out = system.step(frame)
        T_wc = torch.from_numpy(out.T_wc)  # numpy out, a tensor view of it
        err = torch.linalg.vector_norm(T_wc[:3, 3] - batch["T_wc_gt"][:3, 3])
        errors.append(float(err))
        print(f"frame {out.frame_id:3d}  {out.tracking_state:12s}  |t - t_gt| = {err:.3f} m")
    print(f"mean position error (unaligned, per frame): {np.mean(errors):.3f} m")


if __name__ == "__main__":
    main()
