"""Small layers of the DD3D port whose state-dict names follow the official code.

The official model (TRI-ML/dd3d) is built from detectron2 layers: ``Conv2d`` (an ``nn.Conv2d``
with an optional ``norm`` submodule), ``FrozenBatchNorm2d`` (four buffers, no
``num_batches_tracked``), and tridet's ``Scale`` (parameter ``scale``), ``Offset`` (parameter
``bias``) and ``ModuleListDial`` (one norm per FPN level, picked by call order). The classes here
reproduce those names and shapes; the per-level norm is chosen by an explicit level index
instead of a call counter.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class FrozenBatchNorm2d(nn.Module):
    """Batch norm with fixed statistics and affine terms, all four kept as buffers.

    Same buffers as detectron2's ``FrozenBatchNorm2d`` (``weight``, ``bias``, ``running_mean``,
    ``running_var``; eps 1e-5), so its checkpoints load key for key.
    """

    weight: torch.Tensor
    bias: torch.Tensor
    running_mean: torch.Tensor
    running_var: torch.Tensor

    def __init__(self, num_features: int, eps: float = 1e-5) -> None:
        super().__init__()
        self.num_features = num_features
        self.eps = eps
        self.register_buffer("weight", torch.ones(num_features))
        self.register_buffer("bias", torch.zeros(num_features))
        self.register_buffer("running_mean", torch.zeros(num_features))
        self.register_buffer("running_var", torch.ones(num_features) - eps)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Apply the frozen affine normalisation to ``x`` (B, C, H, W)."""
        return F.batch_norm(
            x,
            self.running_mean,
            self.running_var,
            self.weight,
            self.bias,
            training=False,
            eps=self.eps,
        )

    def extra_repr(self) -> str:
        return f"{self.num_features}, eps={self.eps}"


def make_norm(norm: str, channels: int) -> nn.Module | None:
    """detectron2's ``get_norm`` for the kinds DD3D uses: ``"BN"``, ``"FrozenBN"``, ``""``."""
    if norm == "":
        return None
    if norm == "BN":
        return nn.BatchNorm2d(channels)
    if norm == "FrozenBN":
        return FrozenBatchNorm2d(channels)
    raise ValueError(f"norm: expected 'BN', 'FrozenBN' or '', got {norm!r}")


class ConvNorm(nn.Conv2d):
    """detectron2's ``Conv2d``: a convolution, then an optional ``norm`` and an optional ReLU.

    State-dict keys: ``weight``, ``bias`` (only without a norm) and ``norm.*``.
    """

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        kernel_size: int,
        *,
        stride: int = 1,
        padding: int = 0,
        dilation: int = 1,
        norm: str = "",
        relu: bool = False,
        bias: bool | None = None,
    ) -> None:
        super().__init__(
            in_channels,
            out_channels,
            kernel_size,
            stride=stride,
            padding=padding,
            dilation=dilation,
            bias=(norm == "") if bias is None else bias,
        )
        self.norm = make_norm(norm, out_channels)
        self.relu = relu

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Convolve, normalise, activate."""
        x = self._conv_forward(x, self.weight, self.bias)
        if self.norm is not None:
            x = self.norm(x)
        if self.relu:
            x = F.relu(x)
        return x


class LevelNormConv2d(nn.Conv2d):
    """A 3x3 head convolution shared by the FPN levels, with one norm per level, then ReLU.

    The official towers wrap the per-level norms in ``ModuleListDial`` under the name ``norm``,
    so the keys are ``weight`` and ``norm.<level>.*`` (no conv bias).
    """

    def __init__(self, channels: int, num_levels: int, norm: str) -> None:
        super().__init__(channels, channels, 3, stride=1, padding=1, bias=False)
        norms = [make_norm(norm, channels) for _ in range(num_levels)]
        if any(n is None for n in norms):
            raise ValueError(f"norm: a per-level head norm needs 'BN' or 'FrozenBN', got {norm!r}")
        self.norm = nn.ModuleList([n for n in norms if n is not None])

    def forward(self, x: torch.Tensor, level: int = 0) -> torch.Tensor:  # type: ignore[override]
        """Convolve ``x``, normalise with the norm of FPN ``level``, apply ReLU."""
        x = self._conv_forward(x, self.weight, self.bias)
        return F.relu(self.norm[level](x))


class Scale(nn.Module):
    """Multiply by one learnt scalar (tridet/AdelaiDet ``Scale``, parameter ``scale`` (1,))."""

    def __init__(self, init_value: float = 1.0) -> None:
        super().__init__()
        self.scale = nn.Parameter(torch.tensor([float(init_value)]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``x * scale``."""
        return x * self.scale


class Offset(nn.Module):
    """Add one learnt scalar (tridet ``Offset``, parameter ``bias`` (1,))."""

    def __init__(self, init_value: float = 0.0) -> None:
        super().__init__()
        self.bias = nn.Parameter(torch.tensor([float(init_value)]))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``x + bias``."""
        return x + self.bias
