"""detectron2's Mask R-CNN R50-FPN checkpoint in torchvision's ``maskrcnn_resnet50_fpn`` names.

The checkpoint is the model zoo's ``COCO-InstanceSegmentation/mask_rcnn_R_50_FPN_3x``
(``model_final_f10217.pkl``: a pickle of numpy arrays under ``"model"``; a ``.pth`` re-save of
the same tensors is read too). Key mapping (``s`` = stage 2..5, ``b`` = block, ``i`` = 1..3,
``l`` = FPN level 2..5, ``k`` = 1..4, ``X`` = weight / bias / running_mean / running_var)::

    backbone.bottom_up.stem.conv1.weight         -> backbone.body.conv1.weight       (*1)
    backbone.bottom_up.stem.conv1.norm.X         -> backbone.body.bn1.X
    backbone.bottom_up.res{s}.{b}.conv{i}.weight -> backbone.body.layer{s-1}.{b}.conv{i}.weight
    backbone.bottom_up.res{s}.{b}.conv{i}.norm.X -> backbone.body.layer{s-1}.{b}.bn{i}.X
    backbone.bottom_up.res{s}.{b}.shortcut.weight -> backbone.body.layer{s-1}.{b}.downsample.0.*
    backbone.bottom_up.res{s}.{b}.shortcut.norm.X -> backbone.body.layer{s-1}.{b}.downsample.1.X
    backbone.fpn_lateral{l}.{weight,bias}        -> backbone.fpn.inner_blocks.{l-2}.0.*
    backbone.fpn_output{l}.{weight,bias}         -> backbone.fpn.layer_blocks.{l-2}.0.*
    proposal_generator.rpn_head.conv.*           -> rpn.head.conv.0.0.*
    proposal_generator.rpn_head.objectness_logits.* -> rpn.head.cls_logits.*
    proposal_generator.rpn_head.anchor_deltas.*  -> rpn.head.bbox_pred.*
    roi_heads.box_head.fc1.* / fc2.*             -> roi_heads.box_head.fc6.* / fc7.*
    roi_heads.box_predictor.cls_score.*          -> roi_heads.box_predictor.cls_score.*  (*2)
    roi_heads.box_predictor.bbox_pred.*          -> roi_heads.box_predictor.bbox_pred.*  (*2)
    roi_heads.mask_head.mask_fcn{k}.*            -> roi_heads.mask_head.{k-1}.0.*
    roi_heads.mask_head.deconv.*                 -> roi_heads.mask_predictor.conv5_mask.*
    roi_heads.mask_head.predictor.*              -> roi_heads.mask_predictor.mask_fcn_logits.* (*2)
    pixel_mean, pixel_std                        -> the input normalisation (*1)
    proposal_generator.anchor_generator.*, *.num_batches_tracked -> dropped (no parameters)

(*1) detectron2's MSRA R50 was trained on **BGR** 0-255 images minus ``pixel_mean`` (BGR
``103.530 116.280 123.675``) divided by ``pixel_std`` (1, 1, 1); torchvision feeds RGB 0-1
images normalised by ImageNet statistics. The stem's input channels are reversed (BGR -> RGB)
and :func:`detectron2_normalization` gives the torchvision transform's ``image_mean`` /
``image_std`` (RGB, on the 0-1 scale: ``mean / 255``, ``std / 255``), so the first convolution
computes exactly what it computed in detectron2 on ``255 * rgb[..., ::-1] - pixel_mean``.

(*2) Class order: detectron2's rows are 80 contiguous classes then the background (last);
torchvision's are the background (first) then COCO category ids 1..90
(:data:`~motslam.nets.coco_kitti.COCO_CATEGORY_IDS`). Rows are permuted; the 10 unused ids
(and the background's box / mask rows) get zero weights, and their classification bias
:data:`UNUSED_CLASS_LOGIT` so that their softmax probability is 0 and the softmax over 91 equals
detectron2's over 81.

The mapped network must also keep detectron2's architecture details, which
:class:`~motslam.nets.maskrcnn.MaskRCNN` switches on for this format: stride 2 in the first
1x1 convolution of res3-res5 (MSRA "stride in 1x1"; torchvision strides the 3x3), ROIAlignV2
pooling (``aligned=True``, adaptive sampling) and unrounded anchors.
"""

from __future__ import annotations

import pickle
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from motslam.nets.checkpoint import CheckpointError
from motslam.nets.coco_kitti import COCO_CATEGORY_IDS, NUM_TORCHVISION_CLASSES

#: Classification bias given to torchvision rows that detectron2 has no class for.
UNUSED_CLASS_LOGIT = -1.0e4
#: detectron2's defaults for the MSRA R50 (BGR order).
DETECTRON2_PIXEL_MEAN_BGR = (103.530, 116.280, 123.675)
DETECTRON2_PIXEL_STD_BGR = (1.0, 1.0, 1.0)

_STEM = "backbone.body.conv1.weight"
_CLS = "roi_heads.box_predictor.cls_score."
_BOX = "roi_heads.box_predictor.bbox_pred."
_MASK = "roi_heads.mask_predictor.mask_fcn_logits."

# (detectron2 pattern, torchvision replacement); applied in order, the first match wins.
_RULES: tuple[tuple[str, str], ...] = (
    (r"^backbone\.bottom_up\.stem\.conv1\.weight$", r"backbone.body.conv1.weight"),
    (r"^backbone\.bottom_up\.stem\.conv1\.norm\.(\w+)$", r"backbone.body.bn1.\1"),
    (
        r"^backbone\.bottom_up\.res(\d)\.(\d+)\.conv(\d)\.weight$",
        r"backbone.body.layer<\1>.\2.conv\3.weight",
    ),
    (
        r"^backbone\.bottom_up\.res(\d)\.(\d+)\.conv(\d)\.norm\.(\w+)$",
        r"backbone.body.layer<\1>.\2.bn\3.\4",
    ),
    (
        r"^backbone\.bottom_up\.res(\d)\.(\d+)\.shortcut\.weight$",
        r"backbone.body.layer<\1>.\2.downsample.0.weight",
    ),
    (
        r"^backbone\.bottom_up\.res(\d)\.(\d+)\.shortcut\.norm\.(\w+)$",
        r"backbone.body.layer<\1>.\2.downsample.1.\3",
    ),
    (r"^backbone\.fpn_lateral(\d)\.(\w+)$", r"backbone.fpn.inner_blocks.<\1>.0.\2"),
    (r"^backbone\.fpn_output(\d)\.(\w+)$", r"backbone.fpn.layer_blocks.<\1>.0.\2"),
    (r"^proposal_generator\.rpn_head\.conv\.(\w+)$", r"rpn.head.conv.0.0.\1"),
    (r"^proposal_generator\.rpn_head\.objectness_logits\.(\w+)$", r"rpn.head.cls_logits.\1"),
    (r"^proposal_generator\.rpn_head\.anchor_deltas\.(\w+)$", r"rpn.head.bbox_pred.\1"),
    (r"^roi_heads\.box_head\.fc1\.(\w+)$", r"roi_heads.box_head.fc6.\1"),
    (r"^roi_heads\.box_head\.fc2\.(\w+)$", r"roi_heads.box_head.fc7.\1"),
    (r"^roi_heads\.box_predictor\.(cls_score|bbox_pred)\.(\w+)$", r"roi_heads.box_predictor.\1.\2"),
    (r"^roi_heads\.mask_head\.mask_fcn(\d)\.(\w+)$", r"roi_heads.mask_head.<\1>.0.\2"),
    (r"^roi_heads\.mask_head\.deconv\.(\w+)$", r"roi_heads.mask_predictor.conv5_mask.\1"),
    (r"^roi_heads\.mask_head\.predictor\.(\w+)$", r"roi_heads.mask_predictor.mask_fcn_logits.\1"),
)
_OFFSETS = {"layer": 1, "inner_blocks": 2, "layer_blocks": 2, "mask_head": 1}


def _apply_offset(name: str) -> str:
    # "<n>" placeholders hold a detectron2 index; subtract the offset of the part before it
    def sub(m: re.Match[str]) -> str:
        part = m.group(1)
        return f"{part}{'.' if part != 'layer' else ''}{int(m.group(2)) - _OFFSETS[part]}"

    return re.sub(r"(layer|inner_blocks|layer_blocks|mask_head)\.?<(\d+)>", sub, name)


def is_dropped_detectron2_key(key: str) -> bool:
    """Keys with no parameters in torchvision's model (normalisation, anchors, BN counters)."""
    return (
        key in ("pixel_mean", "pixel_std")
        or key.startswith("proposal_generator.anchor_generator.")
        or key.endswith(".num_batches_tracked")
    )


def detectron2_to_torchvision_key(key: str) -> str | None:
    """The torchvision name of a detectron2 key; None for a dropped key; the key itself when
    no rule knows it (so that the strict check reports it as unexpected)."""
    if is_dropped_detectron2_key(key):
        return None
    for pattern, replacement in _RULES:
        if re.match(pattern, key):
            return _apply_offset(re.sub(pattern, replacement, key))
    return key


def torchvision_to_detectron2_key(key: str) -> str | None:
    """The inverse of :func:`detectron2_to_torchvision_key` (None for ``num_batches_tracked``)."""
    if key.endswith(".num_batches_tracked"):
        return None
    m = re.match(r"^backbone\.body\.layer(\d)\.(\d+)\.(.+)$", key)
    if m:
        stage, block, rest = int(m.group(1)) + 1, m.group(2), m.group(3)
        rest = re.sub(r"^bn(\d)\.", r"conv\1.norm.", rest)
        rest = re.sub(r"^downsample\.0\.", "shortcut.", rest)
        rest = re.sub(r"^downsample\.1\.", "shortcut.norm.", rest)
        return f"backbone.bottom_up.res{stage}.{block}.{rest}"
    fixed = (
        (r"^backbone\.body\.conv1\.weight$", "backbone.bottom_up.stem.conv1.weight"),
        (r"^backbone\.body\.bn1\.(\w+)$", r"backbone.bottom_up.stem.conv1.norm.\1"),
        (r"^rpn\.head\.conv\.0\.0\.(\w+)$", r"proposal_generator.rpn_head.conv.\1"),
        (r"^rpn\.head\.cls_logits\.(\w+)$", r"proposal_generator.rpn_head.objectness_logits.\1"),
        (r"^rpn\.head\.bbox_pred\.(\w+)$", r"proposal_generator.rpn_head.anchor_deltas.\1"),
        (r"^roi_heads\.box_head\.fc6\.(\w+)$", r"roi_heads.box_head.fc1.\1"),
        (r"^roi_heads\.box_head\.fc7\.(\w+)$", r"roi_heads.box_head.fc2.\1"),
        (r"^roi_heads\.box_predictor\.(\w+)\.(\w+)$", r"roi_heads.box_predictor.\1.\2"),
        (r"^roi_heads\.mask_predictor\.conv5_mask\.(\w+)$", r"roi_heads.mask_head.deconv.\1"),
        (
            r"^roi_heads\.mask_predictor\.mask_fcn_logits\.(\w+)$",
            r"roi_heads.mask_head.predictor.\1",
        ),
    )
    for pattern, replacement in fixed:
        if re.match(pattern, key):
            return re.sub(pattern, replacement, key)
    m = re.match(r"^backbone\.fpn\.(inner|layer)_blocks\.(\d)\.0\.(\w+)$", key)
    if m:
        kind = "lateral" if m.group(1) == "inner" else "output"
        return f"backbone.fpn_{kind}{int(m.group(2)) + 2}.{m.group(3)}"
    m = re.match(r"^roi_heads\.mask_head\.(\d)\.0\.(\w+)$", key)
    if m:
        return f"roi_heads.mask_head.mask_fcn{int(m.group(1)) + 1}.{m.group(2)}"
    return key


def _torchvision_rows() -> torch.Tensor:
    """For detectron2 class j (0..79), the torchvision row (its COCO category id)."""
    return torch.tensor(COCO_CATEGORY_IDS, dtype=torch.long)


def _scatter_rows(value: torch.Tensor, rows: torch.Tensor, n_out: int, fill: float) -> torch.Tensor:
    out = torch.full((n_out, *value.shape[1:]), fill, dtype=value.dtype)
    out[rows] = value
    return out


def detectron2_normalization(
    pixel_mean_bgr: torch.Tensor | None = None, pixel_std_bgr: torch.Tensor | None = None
) -> tuple[list[float], list[float]]:
    """``(image_mean, image_std)`` for torchvision's transform (RGB, 0-1 scale) that reproduce
    detectron2's BGR 0-255 normalisation once the stem's channels are reversed."""
    mean = (
        torch.tensor(DETECTRON2_PIXEL_MEAN_BGR) if pixel_mean_bgr is None else pixel_mean_bgr
    ).reshape(-1)
    std = (
        torch.tensor(DETECTRON2_PIXEL_STD_BGR) if pixel_std_bgr is None else pixel_std_bgr
    ).reshape(-1)
    if mean.numel() != 3 or std.numel() != 3:
        raise ValueError("pixel_mean / pixel_std: expected 3 values each")
    return [float(v) / 255.0 for v in mean.flip(0)], [float(v) / 255.0 for v in std.flip(0)]


def detectron2_to_torchvision(
    state: Mapping[str, torch.Tensor],
) -> dict[str, torch.Tensor]:
    """A detectron2 Mask R-CNN R50-FPN state dict in torchvision names and layouts (module
    docstring). Unknown keys are kept under their own name (the strict check names them)."""
    out: dict[str, torch.Tensor] = {}
    rows = _torchvision_rows()
    n = NUM_TORCHVISION_CLASSES
    for key, value in state.items():
        new = detectron2_to_torchvision_key(key)
        if new is None:
            continue
        value = value.detach().clone()
        if new == _STEM and value.dim() == 4 and value.shape[1] == 3:
            value = value.flip(1)  # BGR input channels -> RGB
        elif new.startswith(_CLS) and value.shape[0] == len(rows) + 1:
            fill = UNUSED_CLASS_LOGIT if new.endswith("bias") else 0.0
            scattered = _scatter_rows(value[:-1], rows, n, fill)
            scattered[0] = value[-1]  # background: last -> first
            value = scattered
        elif new.startswith(_BOX) and value.shape[0] == 4 * len(rows):
            box_rows = (4 * rows[:, None] + torch.arange(4)[None, :]).reshape(-1)
            value = _scatter_rows(value, box_rows, 4 * n, 0.0)
        elif new.startswith(_MASK) and value.shape[0] == len(rows):
            value = _scatter_rows(value, rows, n, 0.0)
        out[new] = value
    return out


def torchvision_to_detectron2(state: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The inverse of :func:`detectron2_to_torchvision` (for tests and for exporting): rows of
    unused classes are dropped, the background row moves last, the stem goes back to BGR."""
    out: dict[str, torch.Tensor] = {}
    rows = _torchvision_rows()
    for key, value in state.items():
        new = torchvision_to_detectron2_key(key)
        if new is None:
            continue
        value = value.detach().clone()
        if key == _STEM:
            value = value.flip(1)
        elif key.startswith(_CLS):
            value = torch.cat([value[rows], value[:1]])
        elif key.startswith(_BOX):
            box_rows = (4 * rows[:, None] + torch.arange(4)[None, :]).reshape(-1)
            value = value[box_rows]
        elif key.startswith(_MASK):
            value = value[rows]
        out[new] = value
    return out


def is_detectron2_state(state: Mapping[str, Any]) -> bool:
    """Whether a state dict uses detectron2's names."""
    return any(k.startswith(("backbone.bottom_up.", "proposal_generator.")) for k in state)


class _ArraysOnly(pickle.Unpickler):
    """An unpickler that rebuilds numpy arrays and plain containers and nothing else."""

    _ALLOWED = {
        ("numpy.core.multiarray", "_reconstruct"),
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "scalar"),
        ("numpy._core.multiarray", "scalar"),
        ("numpy", "ndarray"),
        ("numpy", "dtype"),
        ("collections", "OrderedDict"),
    }

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) not in self._ALLOWED:
            raise pickle.UnpicklingError(f"refusing to load {module}.{name}")
        return super().find_class(module, name)


def read_detectron2_pickle(path: str | Path) -> dict[str, torch.Tensor]:
    """The tensors of a detectron2 model-zoo ``.pkl`` (numpy arrays under ``"model"``).

    Only numpy arrays and plain containers are unpickled; anything else raises
    :class:`~motslam.nets.checkpoint.CheckpointError` naming the file.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint file not found")
    try:
        with path.open("rb") as f:
            obj = _ArraysOnly(f, encoding="latin1").load()
    except Exception as exc:
        raise CheckpointError(f"{path}: not a readable detectron2 pickle ({exc})") from exc
    if isinstance(obj, Mapping) and isinstance(obj.get("model"), Mapping):
        obj = obj["model"]
    if not isinstance(obj, Mapping):
        raise CheckpointError(f"{path}: expected a dict of arrays, found {type(obj).__name__}")
    return {
        str(k): torch.from_numpy(np.ascontiguousarray(v))
        for k, v in obj.items()
        if isinstance(v, np.ndarray)
    }
