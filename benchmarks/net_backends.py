"""The networks' convolutional trunks on another backend than eager PyTorch, for bench_nets.py.

``accelerate(name, net, backend)`` swaps, in place, the part of the network that carries most
of its convolutions (:mod:`motslam.nets.onnx_runtime` says which) for the same computation on
``backend``:

* ``compile``: ``torch.compile`` (inductor, static shapes; compiled on the first call), measured
  and not adopted (docs/experiments.md, "Speed options of the networks");
* ``onnxruntime``: :func:`motslam.nets.onnx_runtime.use_onnxruntime` (exported on the first
  call), the opt-in option of the library.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from motslam.nets.onnx_runtime import use_onnxruntime

BACKENDS = ("eager", "compile", "onnxruntime")


def accelerate(name: str, net: Any, backend: str) -> None:
    """Put ``net``'s trunk on ``backend`` (``eager`` leaves it)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    if backend == "onnxruntime":
        use_onnxruntime(net)
    elif backend == "compile":
        attr = "model" if name == "bts" else "backbone"
        compiled: nn.Module = torch.compile(getattr(net, attr), dynamic=False)  # type: ignore[assignment]
        if isinstance(net, nn.Module):
            net._modules[attr] = compiled
        else:
            setattr(net, attr, compiled)
