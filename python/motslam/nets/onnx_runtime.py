"""The networks' convolutional trunks on ONNX Runtime, an opt-in speed option on the CPU.

``use_onnxruntime(net)`` swaps, in place, the part of a network that carries most of its
convolutions for an ONNX Runtime session running the same computation: Mask R-CNN's
ResNet-50-FPN ``backbone`` (the RPN and ROI heads stay in PyTorch: their proposal and NMS
control flow does not export), DD3D's DLA-34-FPN ``backbone`` (the FCOS heads and decoding stay
in PyTorch) and BTS's whole ``model`` (encoder and decoder). The trunk is exported with the
TorchScript ONNX exporter at the first call, for that call's input shape (a new shape is
exported again), and run with as many intra-op threads as torch has in the calling thread.

Measured on this project's CPU with one thread, it took 23-43 % less CPU time than eager
PyTorch for DD3D and BTS and about 7 % less for Mask R-CNN (docs/experiments.md, "Speed options
of the networks"); outputs agree with PyTorch's to float rounding (tests). It needs the
``onnx`` extra (``onnx`` for the export, ``onnxruntime`` to run) and the network on the CPU.
"""

from __future__ import annotations

import io
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn

#: ONNX opset of the export (supported by the pinned onnxruntime).
OPSET = 17


@dataclass
class DepthOnly:
    """BTS's decoder output reduced to what :meth:`motslam.nets.bts.BTS.forward` reads."""

    depth: torch.Tensor


class OnnxRuntimeModule(nn.Module):
    """``module``'s forward as ONNX Runtime sessions, one per input shape, exported on first
    use; outputs come back as the module returned them (a dict or a list of tensors, or BTS's
    ``.depth``). Attributes the module has (DD3D reads its backbone's strides) pass through."""

    def __init__(self, module: nn.Module, depth_only: bool = False) -> None:
        super().__init__()
        self.module = module.requires_grad_(False)  # (the tracer keeps no grad constants)
        self.depth_only = depth_only
        self._sessions: dict[tuple[tuple[int, ...], ...], Any] = {}
        self._keys: list[str] | None = None

    def __getattr__(self, name: str) -> Any:
        try:
            return super().__getattr__(name)
        except AttributeError:
            return getattr(self._modules["module"], name)

    def _export(self, inputs: tuple[torch.Tensor, ...]) -> Any:
        import onnxruntime as ort

        module, depth_only = self.module, self.depth_only
        with torch.inference_mode():
            sample = module(*inputs)
        keys = list(sample) if isinstance(sample, dict) else None
        self._keys = keys

        class Flat(nn.Module):
            def forward(self, *xs: torch.Tensor) -> Any:
                out = module(*xs)
                if depth_only:
                    return out.depth
                return tuple(out[k] for k in keys) if keys is not None else tuple(out)

        buffer = io.BytesIO()
        with torch.no_grad():
            # (a file object works with the TorchScript exporter; the stubs name paths only)
            torch.onnx.export(
                Flat(),
                inputs,
                buffer,  # type: ignore[arg-type]
                dynamo=False,
                opset_version=OPSET,
            )
        options = ort.SessionOptions()
        options.intra_op_num_threads = torch.get_num_threads()
        options.inter_op_num_threads = 1
        return ort.InferenceSession(buffer.getvalue(), options, providers=["CPUExecutionProvider"])

    def forward(self, *inputs: torch.Tensor) -> Any:
        shapes = tuple(tuple(x.shape) for x in inputs)
        session = self._sessions.get(shapes)
        if session is None:
            session = self._sessions[shapes] = self._export(tuple(x.contiguous() for x in inputs))
        feeds = {
            arg.name: x.detach().contiguous().numpy()
            for arg, x in zip(session.get_inputs(), inputs, strict=True)
        }
        outs = [torch.from_numpy(o) for o in session.run(None, feeds)]
        if self.depth_only:
            return DepthOnly(outs[0])
        if self._keys is not None:
            return OrderedDict(zip(self._keys, outs, strict=True))
        return outs


def use_onnxruntime(net: Any) -> Any:
    """Run ``net``'s trunk (module docstring) on ONNX Runtime; returns ``net``.

    ``net`` is a :class:`~motslam.nets.maskrcnn.MaskRCNN`, :class:`~motslam.nets.dd3d.DD3D`
    or :class:`~motslam.nets.bts.BTS` on the CPU. Raises ``ValueError`` naming ``net`` for
    another object or a network on another device, ``ImportError`` without onnx/onnxruntime.
    """
    import onnx  # noqa: F401  (the exporter's dependency: fail here, not at the first frame)
    import onnxruntime  # noqa: F401

    from motslam.nets.bts import BTS
    from motslam.nets.dd3d import DD3D
    from motslam.nets.maskrcnn import MaskRCNN

    owner: Any = net
    if isinstance(net, BTS):
        attr, depth_only = "model", True
    elif isinstance(net, (MaskRCNN, DD3D)):
        attr, depth_only = "backbone", False
    else:
        raise ValueError(f"net: expected a MaskRCNN, DD3D or BTS, got {type(net).__name__}")
    if torch.device(net.device).type != "cpu":
        raise ValueError(f"net: ONNX Runtime runs on the CPU here, the network is on {net.device}")
    trunk = getattr(owner, attr)
    if isinstance(trunk, OnnxRuntimeModule):
        return net
    wrapped = OnnxRuntimeModule(trunk, depth_only=depth_only)
    if isinstance(owner, nn.Module):
        owner._modules[attr] = wrapped
    else:
        setattr(owner, attr, wrapped)
    return net
