"""The networks' convolutional trunks on another backend than eager PyTorch, for bench_nets.py.

``accelerate(name, net, backend, threads)`` swaps, in place, the part of the network that
carries most of its convolutions for the same computation on ``backend``:

* ``compile``: ``torch.compile`` (inductor, static shapes; compiled on the first call);
* ``onnxruntime``: exported with the TorchScript ONNX exporter on the first call (the shapes of
  that call) and run by an ONNX Runtime CPU session with ``threads`` intra-op threads.

The trunks: Mask R-CNN's ResNet-50-FPN ``backbone`` (the RPN and ROI heads stay eager: their
proposal and NMS control flow does not export), DD3D's DLA-34-FPN ``backbone`` (the FCOS
heads stay eager) and BTS's whole ``model`` (encoder and decoder, depth only). The
onnxruntime backend needs the ``onnx`` package for the export and ``onnxruntime`` to run.
"""

from __future__ import annotations

import io
import types
from collections import OrderedDict
from typing import Any

import torch
from torch import nn

BACKENDS = ("eager", "compile", "onnxruntime")


class _OrtModule(nn.Module):
    """``module``'s forward as an ONNX Runtime session (exported at the first call's shapes);
    outputs repacked as the module returned them (a dict, a list, or BTS's ``.depth``)."""

    def __init__(self, module: nn.Module, threads: int, depth_only: bool = False) -> None:
        super().__init__()
        self.module = module
        self.threads = threads
        self.depth_only = depth_only
        self.session: Any = None
        self.keys: list[str] | None = None

    def __getattr__(self, name: str) -> Any:
        # the wrapped trunk's attributes (DD3D reads its backbone's strides)
        try:
            return super().__getattr__(name)
        except AttributeError:
            return getattr(self._modules["module"], name)

    def _export(self, inputs: tuple[torch.Tensor, ...]) -> None:
        import onnxruntime as ort

        module = self.module.requires_grad_(False)  # (the tracer keeps no grad constants)
        sample = module(*inputs)
        if isinstance(sample, dict):
            self.keys = list(sample)
        depth_only, keys = self.depth_only, self.keys

        class Flat(nn.Module):
            def forward(self, *xs: torch.Tensor) -> Any:
                out = module(*xs)
                if depth_only:
                    return out.depth
                return tuple(out[k] for k in keys) if keys is not None else tuple(out)

        buffer = io.BytesIO()
        with torch.no_grad():
            torch.onnx.export(Flat(), inputs, buffer, dynamo=False, opset_version=17)
        options = ort.SessionOptions()
        options.intra_op_num_threads = self.threads
        options.inter_op_num_threads = 1
        self.session = ort.InferenceSession(
            buffer.getvalue(), options, providers=["CPUExecutionProvider"]
        )

    def forward(self, *inputs: torch.Tensor) -> Any:
        if self.session is None:
            self._export(inputs)
        feeds = {
            arg.name: x.contiguous().cpu().numpy()
            for arg, x in zip(self.session.get_inputs(), inputs, strict=True)
        }
        outs = [torch.from_numpy(o) for o in self.session.run(None, feeds)]
        if self.depth_only:
            return types.SimpleNamespace(depth=outs[0])
        if self.keys is not None:
            return OrderedDict(zip(self.keys, outs, strict=True))
        return outs


def accelerate(name: str, net: Any, backend: str, threads: int) -> None:
    """Put ``net``'s trunk (module docstring) on ``backend`` (``eager`` leaves it)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    if backend == "eager":
        return
    owner, attr = (net, "model") if name == "bts" else (net, "backbone")
    trunk = getattr(owner, attr)
    if backend == "compile":
        replaced: nn.Module = torch.compile(trunk, dynamic=False)  # type: ignore[assignment]
    else:
        replaced = _OrtModule(trunk, threads, depth_only=name == "bts")
    if isinstance(owner, nn.Module):
        owner._modules[attr] = replaced
    else:
        setattr(owner, attr, replaced)
