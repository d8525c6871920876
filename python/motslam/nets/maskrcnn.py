"""Mask R-CNN R50-FPN on torchvision's ``maskrcnn_resnet50_fpn`` architecture (91 COCO classes).

Two checkpoint formats load strictly (every key, every shape):

* **torchvision** (the state dict of ``maskrcnn_resnet50_fpn``, e.g. torchvision's COCO
  weights ``maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth``): RGB 0-1 input normalised by the
  ImageNet mean/std. Old torchvision key names (``rpn.head.conv.weight``,
  ``roi_heads.mask_head.mask_fcnK.*``) are renamed to the current ones.
* **detectron2** (the model zoo's ``COCO-InstanceSegmentation/mask_rcnn_R_50_FPN_3x``,
  ``model_final_f10217.pkl`` or a ``.pth`` of the same tensors), mapped by
  :mod:`motslam.nets.detectron2_keys`: names, class order (background last -> first), stem
  channels (BGR -> RGB) and the input normalisation (BGR 0-255 minus the pixel mean, std 1,
  reproduced on RGB 0-1 input), plus detectron2's stride-in-1x1 ResNet, ROIAlignV2 pooling
  and unrounded anchors.

Remaining differences from detectron2's own inference (documented, small): torchvision resizes
the normalised float image while detectron2 resizes the uint8 image, and the mask pasting
differs by sub-pixel interpolation details.

Input size: by default the image is processed at its own size times ``input_scale``
(a 1242x375 KITTI frame is not upscaled to torchvision's training size of 800); pass
``min_size``/``max_size`` for torchvision's resizing rule instead (e.g. 800 / 1333).

COCO classes become KITTI classes as :mod:`motslam.nets.coco_kitti` describes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torchvision.models.detection import MaskRCNN as TorchvisionMaskRCNN
from torchvision.models.detection.backbone_utils import resnet_fpn_backbone
from torchvision.models.detection.transform import GeneralizedRCNNTransform
from torchvision.ops import MultiScaleRoIAlign, roi_align
from torchvision.ops.misc import FrozenBatchNorm2d
from torchvision.ops.poolers import LevelMapper, _filter_input, _setup_scales

from motslam.nets.checkpoint import (
    CheckpointError,
    check_state_dict,
    load_checkpoint,
    read_state_dict,
)
from motslam.nets.coco_kitti import NUM_TORCHVISION_CLASSES, coco_to_kitti
from motslam.nets.detectron2_keys import (
    detectron2_normalization,
    detectron2_to_torchvision,
    is_detectron2_state,
    read_detectron2_pickle,
)

CheckpointFormat = Literal["auto", "torchvision", "detectron2"]
#: torchvision's ImageNet normalisation of RGB 0-1 input.
TORCHVISION_IMAGE_MEAN = (0.485, 0.456, 0.406)
TORCHVISION_IMAGE_STD = (0.229, 0.224, 0.225)


@dataclass
class InstanceDetections:
    """Mask R-CNN's detections of one image, KITTI classes only, descending score.

    Attributes:
        boxes: (N, 4) float64 ``x1 y1 x2 y2`` pixels of the input image.
        scores: (N,) float64 in [0, 1].
        labels: (N,) int64 class ids of :mod:`motslam.labels`.
        masks: (N, H, W) bool at the image's size (mask probability > ``mask_threshold``).
    """

    boxes: npt.NDArray[np.float64]
    scores: npt.NDArray[np.float64]
    labels: npt.NDArray[np.int64]
    masks: npt.NDArray[np.bool_]

    def __len__(self) -> int:
        return int(self.boxes.shape[0])


def _is_frozen_bn_counter(key: str) -> bool:
    return key.endswith(".num_batches_tracked")


def legacy_torchvision_key(key: str) -> str:
    """Current torchvision name of a key saved by older torchvision versions."""
    if key.startswith("rpn.head.conv.") and key.count(".") == 3:
        return key.replace("rpn.head.conv.", "rpn.head.conv.0.0.")
    if key.startswith("roi_heads.mask_head.mask_fcn"):
        rest = key[len("roi_heads.mask_head.mask_fcn") :]
        index, _, param = rest.partition(".")
        if index.isdigit():
            return f"roi_heads.mask_head.{int(index) - 1}.0.{param}"
    return key


class _ScaledTransform(GeneralizedRCNNTransform):
    """torchvision's transform with a fixed resize factor (``input_scale``; None = torchvision's
    ``min_size``/``max_size`` rule). A factor of 1 does not touch the image."""

    def __init__(self, input_scale: float | None, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.input_scale = input_scale

    def resize(
        self, image: Tensor, target: dict[str, Tensor] | None = None
    ) -> tuple[Tensor, dict[str, Tensor] | None]:
        if self.input_scale is None:
            return super().resize(image, target)
        if target is not None:
            raise ValueError("targets: inference only")
        if self.input_scale == 1.0:
            return image, None
        scaled = F.interpolate(
            image[None],
            scale_factor=self.input_scale,
            mode="bilinear",
            recompute_scale_factor=True,
            align_corners=False,
        )[0]
        return scaled, None


class _AlignedRoIPool(MultiScaleRoIAlign):
    """Multi-scale ROIAlign with ``aligned=True`` (detectron2's ROIAlignV2)."""

    def forward(
        self,
        x: dict[str, Tensor],
        boxes: list[Tensor],
        image_shapes: list[tuple[int, int]],
    ) -> Tensor:
        features = _filter_input(x, self.featmap_names)
        scales: list[float] | None = getattr(self, "scales", None)
        mapper: LevelMapper | None = getattr(self, "map_levels", None)
        if scales is None or mapper is None:
            scales, mapper = _setup_scales(
                features, image_shapes, self.canonical_scale, self.canonical_level
            )
            setattr(self, "scales", scales)  # noqa: B010 (torchvision caches them there)
            setattr(self, "map_levels", mapper)  # noqa: B010
        rois = torch.cat(
            [torch.cat([torch.full_like(b[:, :1], i), b], dim=1) for i, b in enumerate(boxes)]
        )
        levels = mapper(boxes)
        out = torch.zeros(
            (len(rois), features[0].shape[1], *self.output_size),
            dtype=features[0].dtype,
            device=features[0].device,
        )
        for level, (feature, scale) in enumerate(zip(features, scales, strict=True)):
            idx = torch.where(levels == level)[0]
            out[idx] = roi_align(
                feature,
                rois[idx],
                output_size=self.output_size,
                spatial_scale=scale,
                sampling_ratio=self.sampling_ratio,
                aligned=True,
            ).to(out.dtype)
        return out


class MaskRCNN(TorchvisionMaskRCNN):
    """Mask R-CNN R50-FPN (torchvision architecture, frozen batch norm, 91 COCO classes).

    Args:
        weights: a checkpoint (module docstring for the formats), or None with
            ``random_init=True``.
        random_init: allow random weights (tests, benchmarks); never implied.
        checkpoint_format: ``"auto"`` (detectron2 when the keys say so), ``"torchvision"`` or
            ``"detectron2"``. With random weights, ``"detectron2"`` builds the network with
            detectron2's conventions (what a mapped detectron2 checkpoint runs with).
        device: torch device to run on.
        score_threshold: least box score kept (torchvision's ``box_score_thresh``).
        mask_threshold: mask probability above which a pixel belongs to the instance.
        max_detections: most detections per image before the KITTI class filter.
        proposals: RPN proposals kept after NMS (torchvision's ``rpn_post_nms_top_n_test``;
            fewer is faster and misses more).
        input_scale: resize factor of the image (1 = its own size); ignored when
            ``min_size`` is given.
        min_size, max_size: torchvision's resizing rule (shorter side to ``min_size``, longer
            at most ``max_size``) instead of ``input_scale``.
        rider_overlap: box overlap that makes a person on a bicycle/motorcycle a Cyclist
            (:func:`motslam.nets.coco_kitti.match_riders`).
        channels_last: run convolutions in channels-last memory format.

    Raises:
        ValueError: ``weights`` is None without ``random_init``; bad options.
        CheckpointError: the checkpoint is missing, unreadable or does not fit (it names the
            file and the first missing / unexpected / mismatched keys).
    """

    def __init__(
        self,
        weights: str | Path | None = None,
        *,
        random_init: bool = False,
        checkpoint_format: CheckpointFormat = "auto",
        device: str | torch.device = "cpu",
        score_threshold: float = 0.5,
        mask_threshold: float = 0.5,
        max_detections: int = 100,
        proposals: int = 1000,
        input_scale: float = 1.0,
        min_size: int | None = None,
        max_size: int | None = None,
        rider_overlap: float = 0.3,
        channels_last: bool = False,
    ) -> None:
        if weights is None and not random_init:
            raise ValueError(
                "weights: a Mask R-CNN checkpoint is needed (torchvision or detectron2 "
                "R50-FPN, see motslam.nets.maskrcnn); pass random_init=True for random weights"
            )
        if checkpoint_format not in ("auto", "torchvision", "detectron2"):
            raise ValueError(
                "checkpoint_format: expected 'auto', 'torchvision' or 'detectron2', "
                f"got {checkpoint_format!r}"
            )
        if not input_scale > 0 or not math.isfinite(input_scale):
            raise ValueError(f"input_scale: expected a positive number, got {input_scale}")
        if not 0.0 <= score_threshold <= 1.0:
            raise ValueError(f"score_threshold: expected a number in [0, 1], got {score_threshold}")
        if not 0.0 <= mask_threshold <= 1.0:
            raise ValueError(f"mask_threshold: expected a number in [0, 1], got {mask_threshold}")
        if int(max_detections) < 1:
            raise ValueError(f"max_detections: expected a positive integer, got {max_detections}")
        if int(proposals) < 1:
            raise ValueError(f"proposals: expected a positive integer, got {proposals}")
        if (min_size is None) != (max_size is None):
            raise ValueError("min_size, max_size: give both or neither")
        backbone = resnet_fpn_backbone(
            backbone_name="resnet50",
            weights=None,
            norm_layer=FrozenBatchNorm2d,
            trainable_layers=0,
        )
        super().__init__(
            backbone,
            num_classes=NUM_TORCHVISION_CLASSES,
            box_score_thresh=float(score_threshold),
            box_detections_per_img=int(max_detections),
            rpn_post_nms_top_n_test=int(proposals),
        )
        self.transform = _ScaledTransform(
            None if min_size is not None else float(input_scale),
            min_size if min_size is not None else 800,
            max_size if max_size is not None else 1333,
            list(TORCHVISION_IMAGE_MEAN),
            list(TORCHVISION_IMAGE_STD),
        )
        self.mask_threshold = float(mask_threshold)
        self.rider_overlap = float(rider_overlap)
        self.channels_last = bool(channels_last)
        self.checkpoint_format: str = "torchvision"

        state: dict[str, Tensor] | None = None
        if weights is not None:
            state = self._read(Path(weights), checkpoint_format)
        elif checkpoint_format == "detectron2":
            self.use_detectron2_conventions()
        if weights is not None and state is None:
            load_checkpoint(
                self, weights, key_map=legacy_torchvision_key, ignore=_is_frozen_bn_counter
            )
        elif weights is not None and state is not None:
            check_state_dict(self, state, weights, ignore=_is_frozen_bn_counter)
            self.load_state_dict(state, strict=True)
        self.eval()
        if weights is None:
            self._calibrate_random_norms()
        self.to(device)
        if self.channels_last:
            self.to(memory_format=torch.channels_last)  # type: ignore[call-overload]

    # ------------------------------------------------------------------ loading

    def _read(self, path: Path, checkpoint_format: CheckpointFormat) -> dict[str, Tensor] | None:
        """The mapped state of a detectron2 checkpoint (and its conventions switched on), or
        None for a torchvision checkpoint (left to ``load_checkpoint``)."""
        if path.suffix == ".pkl":
            raw = read_detectron2_pickle(path)
        else:
            raw = read_state_dict(path)
        fmt = checkpoint_format
        if fmt == "auto":
            fmt = "detectron2" if is_detectron2_state(raw) else "torchvision"
        if fmt == "torchvision":
            if path.suffix == ".pkl":
                raise CheckpointError(f"{path}: a .pkl is a detectron2 checkpoint")
            return None
        if not is_detectron2_state(raw):
            raise CheckpointError(
                f"{path}: checkpoint_format='detectron2' but no detectron2 keys "
                "(backbone.bottom_up.*, proposal_generator.*) in the file"
            )
        self.use_detectron2_conventions(raw.get("pixel_mean"), raw.get("pixel_std"))
        return detectron2_to_torchvision(raw)

    def use_detectron2_conventions(
        self, pixel_mean_bgr: Tensor | None = None, pixel_std_bgr: Tensor | None = None
    ) -> None:
        """Switch the architecture details to detectron2's (what its checkpoints were trained
        with): BGR 0-255 normalisation on RGB 0-1 input (with the stem's channels reversed by
        the key mapping), stride in the first 1x1 convolution of res3-res5, ROIAlignV2 pooling
        with adaptive sampling, unrounded anchors."""
        mean, std = detectron2_normalization(pixel_mean_bgr, pixel_std_bgr)
        self.transform.image_mean = mean
        self.transform.image_std = std
        body = self.backbone.body
        for name in ("layer2", "layer3", "layer4"):
            block = getattr(body, name)[0]
            block.conv1.stride = (2, 2)
            block.conv2.stride = (1, 1)
        heads = self.roi_heads
        for attr, size in (("box_roi_pool", 7), ("mask_roi_pool", 14)):
            setattr(heads, attr, _AlignedRoIPool(["0", "1", "2", "3"], size, sampling_ratio=0))
        generator = self.rpn.anchor_generator
        anchors = []
        for sizes, ratios in zip(generator.sizes, generator.aspect_ratios, strict=True):
            s = torch.as_tensor(sizes, dtype=torch.float32)
            r = torch.as_tensor(ratios, dtype=torch.float32)
            w = (s[None, :] / torch.sqrt(r)[:, None]).reshape(-1)
            h = (s[None, :] * torch.sqrt(r)[:, None]).reshape(-1)
            anchors.append(torch.stack([-w, -h, w, h], dim=1) / 2)
        generator.cell_anchors = anchors
        self.checkpoint_format = "detectron2"

    @torch.no_grad()
    def _calibrate_random_norms(self) -> None:
        """Random weights only: set each frozen batch norm's statistics to those of its input
        on a noise image (normalised as the input will be), so that activations keep a unit
        scale through the 50 layers (as in a trained network) instead of growing layer after
        layer."""

        def set_statistics(module: nn.Module, inputs: tuple[Tensor, ...]) -> None:
            x = inputs[0]
            mean, var = module.running_mean, module.running_var
            assert isinstance(mean, Tensor) and isinstance(var, Tensor)
            mean.copy_(x.mean(dim=(0, 2, 3)))
            var.copy_(x.var(dim=(0, 2, 3), unbiased=False))

        norms = [m for m in self.backbone.body.modules() if isinstance(m, FrozenBatchNorm2d)]
        hooks = [m.register_forward_pre_hook(set_statistics) for m in norms]
        try:
            noise = torch.rand(3, 128, 256, generator=torch.Generator().manual_seed(0))
            self.backbone.body(self.transform.normalize(noise)[None])
        finally:
            for hook in hooks:
                hook.remove()

    # ------------------------------------------------------------------ inference

    @property
    def device(self) -> torch.device:
        """The device the parameters are on."""
        return next(self.parameters()).device

    def coco_outputs(self, image: npt.NDArray[np.uint8]) -> dict[str, Tensor]:
        """torchvision's raw output for one RGB uint8 image: ``boxes``, ``scores``, ``labels``
        (COCO category ids) and ``masks`` (N, 1, H, W) probabilities, at the image's size."""
        array = np.asarray(image)
        if array.dtype != np.uint8 or array.ndim != 3 or array.shape[2] != 3:
            raise ValueError(
                f"image: expected (H, W, 3) uint8 RGB, got {array.dtype} {array.shape}"
            )
        with torch.inference_mode():
            tensor = torch.from_numpy(np.ascontiguousarray(array)).to(self.device)
            tensor = tensor.permute(2, 0, 1).float().div_(255.0)
            if self.channels_last:
                tensor = tensor[None].contiguous(memory_format=torch.channels_last)[0]
            out = self.forward([tensor])
        assert isinstance(out, list)
        return dict(out[0])

    def detect(self, image: npt.NDArray[np.uint8]) -> InstanceDetections:
        """KITTI-class instance detections of one (H, W, 3) uint8 RGB image."""
        out = self.coco_outputs(image)
        h, w = image.shape[:2]
        masks = out["masks"][:, 0] > self.mask_threshold
        boxes, scores, labels, masks_np = coco_to_kitti(
            out["boxes"].cpu().double().numpy(),
            out["scores"].cpu().double().numpy(),
            out["labels"].cpu().numpy(),
            masks.cpu().numpy().reshape(-1, h, w),
            self.rider_overlap,
        )
        return InstanceDetections(boxes=boxes, scores=scores, labels=labels, masks=masks_np)

    def save(self, path: str | Path) -> None:
        """Write the state dict (torchvision names) to ``path``."""
        torch.save(self.state_dict(), Path(path))
