"""A synthetic dynamic driving world with full ground truth, rendered with OpenGL.

``generate(scenario, out, ...)`` writes a sequence folder in the layout of docs/design.md section 4
(images, ground-truth depth, KITTI-MOTS instance masks, KITTI tracking labels, poses, calib,
times); :data:`SCENARIOS` lists the scenarios; ``write_preview`` draws contact sheets of a
sequence for a quick look.
"""

from __future__ import annotations

from motslam.sim.pipeline import generate
from motslam.sim.preview import write_preview
from motslam.sim.scenarios import SCENARIOS

__all__ = ["SCENARIOS", "generate", "write_preview"]
