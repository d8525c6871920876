"""The DenseNet-161 encoder of BTS: torchvision's ``densenet161().features`` with five taps.

The official model (cleinc/bts, ``pytorch/bts.py``, class ``encoder``) stores torchvision's
DenseNet-161 feature extractor as ``base_model`` and keeps the outputs of the children named
``relu0``, ``pool0``, ``transition1``, ``transition2`` and ``norm5``. Its parameters therefore
live under ``encoder.base_model.<torchvision name>`` (``encoder.base_model.conv0.weight``,
``encoder.base_model.denseblock1.denselayer1.norm1.weight``, ...), with no ``features.``
level: ``base_model`` *is* the ``features`` sequence.
"""

from __future__ import annotations

import torch
import torchvision
from torch import nn

#: The torchvision child modules whose outputs feed the decoder, finest first.
FEATURE_TAPS: tuple[str, ...] = ("relu0", "pool0", "transition1", "transition2", "norm5")

#: Channels of the tapped features (strides 2, 4, 8, 16, 32).
FEATURE_CHANNELS: tuple[int, ...] = (96, 96, 192, 384, 2208)


class DenseNet161Encoder(nn.Module):
    """DenseNet-161 features returning the five skip tensors the BTS decoder consumes.

    Built with ``weights=None`` (nothing is downloaded); torchvision's own initialisation
    (Kaiming-normal convolutions, unit batch norms) applies until a checkpoint is loaded.
    """

    feat_out_channels: tuple[int, ...] = FEATURE_CHANNELS

    def __init__(self) -> None:
        super().__init__()
        self.base_model: nn.Sequential = torchvision.models.densenet161(weights=None).features

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        """``x`` (B,3,H,W) normalised RGB -> features at strides 2, 4, 8, 16, 32.

        H and W must be multiples of 32 for the decoder's skip connections to line up.
        """
        taps: list[torch.Tensor] = []
        feature = x
        for name, layer in self.base_model.named_children():
            feature = layer(feature)
            if name in FEATURE_TAPS:
                taps.append(feature)
        return taps
