"""BTS monocular depth (DenseNet-161 encoder, dense ASPP, local planar guidance), a port of
the official PyTorch model whose parameter names match its checkpoints."""

from __future__ import annotations

from motslam.nets.bts.decoder import KITTI_REFERENCE_FOCAL, BtsDecoder, local_planar_guidance
from motslam.nets.bts.encoder import DenseNet161Encoder
from motslam.nets.bts.model import BTS, BtsModel
from motslam.nets.bts.transforms import Padding, padding_to_multiple, postprocess_depth

__all__ = [
    "BTS",
    "KITTI_REFERENCE_FOCAL",
    "BtsDecoder",
    "BtsModel",
    "DenseNet161Encoder",
    "Padding",
    "local_planar_guidance",
    "padding_to_multiple",
    "postprocess_depth",
]
