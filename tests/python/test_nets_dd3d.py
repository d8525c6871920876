"""Tests of the DD3D (DLA-34) port: official checkpoint names, strict loading, box decoding on
hand-made tensors, the encode/decode round trip and inference at KITTI size (random weights:
no checkpoint is shipped)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from motslam import _core
from motslam.nets.checkpoint import CheckpointError
from motslam.nets.dd3d import DD3D, Detections3D, config
from motslam.nets.dd3d.decode import (
    boxes2d_from_ltrb,
    canonical_sizes_tensor,
    decode_boxes3d,
    decode_detections,
    encode_boxes3d,
    feature_locations,
    local_to_camera,
    matrix_to_quaternion,
    metric_depth,
    quaternion_to_matrix,
    rotation_to_yaw,
    sizes_from_deltas,
    yaw_to_rotation,
)
from motslam.nets.dd3d.heads import FCOS2DOutputs, FCOS3DOutputs

# KITTI tracking P2 intrinsics (sequence 0000).
K_KITTI = np.array([[721.5377, 0.0, 609.5593], [0.0, 721.5377, 172.854], [0.0, 0.0, 1.0]])
CANON = canonical_sizes_tensor(torch.float64)
CAR_W, CAR_L, CAR_H = config.CANONICAL_BOX3D_SIZES[0]


@pytest.fixture(scope="module")
def model() -> DD3D:
    torch.manual_seed(0)
    return DD3D(random_init=True, score_threshold=0.0)


@pytest.fixture(scope="module")
def checkpoint(model: DD3D, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The random model saved as detectron2 does (state dict under "model")."""
    path = tmp_path_factory.mktemp("dd3d") / "model_final.pth"
    torch.save({"model": model.state_dict(), "iteration": 25000}, path)
    return path


def _image(height: int, width: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (height, width, 3), dtype=np.uint8)


def _small_K(width: int, height: int) -> np.ndarray:
    return np.array([[300.0, 0.0, width / 2], [0.0, 300.0, height / 2], [0.0, 0.0, 1.0]])


# --------------------------------------------------------------------------- checkpoint names


def _frozen_bn(prefix: str, c: int) -> dict[str, tuple[int, ...]]:
    """detectron2 FrozenBatchNorm2d: four buffers, no num_batches_tracked."""
    return {f"{prefix}.{n}": (c,) for n in ("weight", "bias", "running_mean", "running_var")}


def _bn(prefix: str, c: int) -> dict[str, tuple[int, ...]]:
    return {**_frozen_bn(prefix, c), f"{prefix}.num_batches_tracked": ()}


# Exact official names (TRI-ML/dd3d: tridet/modeling/feature_extractor/dla.py, detectron2 FPN +
# LastLevelP6P7, tridet/modeling/dd3d/{core,fcos2d,fcos3d}.py) with their shapes.
OFFICIAL_KEYS: dict[str, tuple[int, ...]] = {
    "pixel_mean": (3, 1, 1),
    "pixel_std": (3, 1, 1),
    "backbone.bottom_up.base_layer.weight": (16, 3, 7, 7),
    **_frozen_bn("backbone.bottom_up.base_layer.norm", 16),
    "backbone.bottom_up.level0.0.weight": (16, 16, 3, 3),
    "backbone.bottom_up.level1.0.weight": (32, 16, 3, 3),
    **_frozen_bn("backbone.bottom_up.level1.0.norm", 32),
    "backbone.bottom_up.level2.tree1.conv1.weight": (64, 32, 3, 3),
    "backbone.bottom_up.level2.tree1.conv2.weight": (64, 64, 3, 3),
    "backbone.bottom_up.level2.tree2.conv1.weight": (64, 64, 3, 3),
    "backbone.bottom_up.level2.root.conv.weight": (64, 128, 1, 1),
    "backbone.bottom_up.level2.project.weight": (64, 32, 1, 1),
    **_frozen_bn("backbone.bottom_up.level2.project.norm", 64),
    "backbone.bottom_up.level3.tree1.tree1.conv1.weight": (128, 64, 3, 3),
    "backbone.bottom_up.level3.tree1.root.conv.weight": (128, 256, 1, 1),
    "backbone.bottom_up.level3.tree1.project.weight": (128, 64, 1, 1),
    "backbone.bottom_up.level3.tree2.tree2.conv2.weight": (128, 128, 3, 3),
    # root of the second subtree: 2*128 + 128 (tree1 output) + 64 (level root input)
    "backbone.bottom_up.level3.tree2.root.conv.weight": (128, 448, 1, 1),
    "backbone.bottom_up.level4.tree2.root.conv.weight": (256, 896, 1, 1),
    **_frozen_bn("backbone.bottom_up.level4.tree2.root.conv.norm", 256),
    "backbone.bottom_up.level5.tree1.conv1.weight": (512, 256, 3, 3),
    "backbone.bottom_up.level5.root.conv.weight": (512, 1280, 1, 1),
    "backbone.bottom_up.level5.project.weight": (512, 256, 1, 1),
    "backbone.fpn_lateral3.weight": (256, 128, 1, 1),
    "backbone.fpn_lateral4.weight": (256, 256, 1, 1),
    "backbone.fpn_lateral5.weight": (256, 512, 1, 1),
    **_frozen_bn("backbone.fpn_lateral5.norm", 256),
    "backbone.fpn_output3.weight": (256, 256, 3, 3),
    **_frozen_bn("backbone.fpn_output3.norm", 256),
    "backbone.top_block.p6.weight": (256, 256, 3, 3),
    "backbone.top_block.p6.bias": (256,),
    "backbone.top_block.p7.weight": (256, 256, 3, 3),
    "backbone.top_block.p7.bias": (256,),
    "fcos2d_head.cls_tower.0.weight": (256, 256, 3, 3),
    **_bn("fcos2d_head.cls_tower.0.norm.0", 256),
    **_bn("fcos2d_head.cls_tower.3.norm.4", 256),
    "fcos2d_head.box2d_tower.3.weight": (256, 256, 3, 3),
    **_bn("fcos2d_head.box2d_tower.2.norm.1", 256),
    "fcos2d_head.cls_logits.weight": (5, 256, 3, 3),
    "fcos2d_head.cls_logits.bias": (5,),
    "fcos2d_head.box2d_reg.weight": (4, 256, 3, 3),
    "fcos2d_head.box2d_reg.bias": (4,),
    "fcos2d_head.centerness.weight": (1, 256, 3, 3),
    "fcos2d_head.centerness.bias": (1,),
    "fcos2d_head.scales_box2d_reg.0.scale": (1,),
    "fcos2d_head.scales_box2d_reg.4.scale": (1,),
    "fcos3d_head.mean_depth_per_level": (5,),
    "fcos3d_head.std_depth_per_level": (5,),
    "fcos3d_head.box3d_tower.0.weight": (256, 256, 3, 3),
    **_frozen_bn("fcos3d_head.box3d_tower.3.norm.4", 256),
    "fcos3d_head.box3d_quat.0.weight": (20, 256, 3, 3),
    "fcos3d_head.box3d_quat.0.bias": (20,),
    "fcos3d_head.box3d_ctr.0.weight": (10, 256, 3, 3),
    "fcos3d_head.box3d_ctr.0.bias": (10,),
    "fcos3d_head.box3d_depth.0.weight": (5, 256, 3, 3),  # no bias: USE_SCALE
    "fcos3d_head.box3d_size.0.weight": (15, 256, 3, 3),
    "fcos3d_head.box3d_size.0.bias": (15,),
    "fcos3d_head.box3d_conf.0.weight": (5, 256, 3, 3),
    "fcos3d_head.box3d_conf.0.bias": (5,),
    "fcos3d_head.scales_proj_ctr.2.scale": (1,),
    "fcos3d_head.scales_size.4.scale": (1,),
    "fcos3d_head.scales_conf.0.scale": (1,),
    "fcos3d_head.scales_depth.3.scale": (1,),
    "fcos3d_head.offsets_depth.1.bias": (1,),
}

NOT_OFFICIAL = [
    "backbone.bottom_up.level3.project.weight",  # tree1 is a Tree: no projection upstream
    "backbone.bottom_up.level3.root.conv.weight",  # a depth-2 tree has no root of its own
    "backbone.bottom_up.level0.0.bias",  # normed convs have no bias
    "backbone.fpn_lateral3.bias",
    "fcos3d_head.box3d_depth.0.bias",
    "fcos3d_head.box3d_quat.1.weight",  # PER_LEVEL_PREDICTORS is False
    "canonical_sizes",  # a constant of ours, not in the checkpoint
    "backbone.bottom_up.base_layer.norm.num_batches_tracked",  # FrozenBN
]


def _expected_key_count() -> int:
    """State-dict entries of the official architecture, counted from its structure.

    FrozenBN = 4 entries, BN = 5, a normed conv = 1 + its norm, a conv with bias = 2."""
    conv_fbn = 1 + 4
    block = 2 * conv_fbn  # BasicBlock
    tree1 = 2 * block + conv_fbn  # depth-1 tree: two blocks and a root
    dla = 3 * conv_fbn  # base_layer, level0, level1
    dla += tree1 + conv_fbn  # level2 (with projection)
    dla += 2 * ((tree1 + conv_fbn) + tree1)  # level3, level4: depth-2 trees
    dla += tree1 + conv_fbn  # level5
    fpn = 6 * conv_fbn + 2 * 2  # laterals, outputs, p6, p7
    head2d = 2 * 4 * (1 + 5 * 5) + 3 * 2 + 5  # two towers, three predictors, scales
    head3d = 4 * (1 + 5 * 4) + 4 * 2 + 1 + 4 * 5 + 5 + 2  # tower, predictors, scales, buffers
    return 2 + dla + fpn + head2d + head3d


def test_state_dict_has_the_official_names_and_shapes(model: DD3D) -> None:
    state = model.state_dict()
    assert len(state) == _expected_key_count() == 560
    assert {k.split(".")[0] for k in state} == {
        "pixel_mean",
        "pixel_std",
        "backbone",
        "fcos2d_head",
        "fcos3d_head",
    }
    assert {k.split(".")[1] for k in state if k.startswith("backbone.")} == {
        "bottom_up",
        "fpn_lateral3",
        "fpn_lateral4",
        "fpn_lateral5",
        "fpn_output3",
        "fpn_output4",
        "fpn_output5",
        "top_block",
    }
    assert {k.split(".")[2] for k in state if k.startswith("backbone.bottom_up.")} == {
        "base_layer",
        *(f"level{i}" for i in range(6)),
    }
    assert {k.split(".")[1] for k in state if k.startswith("fcos2d_head.")} == {
        "cls_tower",
        "box2d_tower",
        "cls_logits",
        "box2d_reg",
        "centerness",
        "scales_box2d_reg",
    }
    assert {k.split(".")[1] for k in state if k.startswith("fcos3d_head.")} == {
        "box3d_tower",
        "box3d_quat",
        "box3d_ctr",
        "box3d_depth",
        "box3d_size",
        "box3d_conf",
        "scales_proj_ctr",
        "scales_size",
        "scales_conf",
        "scales_depth",
        "offsets_depth",
        "mean_depth_per_level",
        "std_depth_per_level",
    }
    for key, shape in OFFICIAL_KEYS.items():
        assert key in state, key
        assert tuple(state[key].shape) == shape, key
    for key in NOT_OFFICIAL:
        assert key not in state, key
    # Only the FCOS2D towers use (Sync)BN: 2 towers x 4 convs x 5 levels.
    assert sum(k.endswith("num_batches_tracked") for k in state) == 40


def test_dla34_size_matches_the_official_count(model: DD3D) -> None:
    """tridet's dla.py lists DLA-34 at 15.23M parameters (convs plus norm affine terms)."""
    bottom_up = model.backbone.bottom_up
    conv = sum(p.numel() for p in bottom_up.parameters())
    affine = sum(
        v.numel()
        for k, v in bottom_up.state_dict().items()
        if k.endswith("norm.weight") or k.endswith("norm.bias")
    )
    assert round((conv + affine) / 1e6, 2) == 15.23


def test_parameter_counts_follow_the_architecture(model: DD3D) -> None:
    """Trainable parameters per part, from the layer shapes (FrozenBN holds buffers only)."""

    def count(module: torch.nn.Module) -> int:
        return sum(p.numel() for p in module.parameters())

    conv3 = 256 * 256 * 9  # a 3x3 256 -> 256 tower convolution (no bias)
    pred = 256 * 9  # weights per output channel of a 3x3 predictor
    head2d = 8 * conv3 + 8 * 5 * 2 * 256  # two towers, per-level BN affine terms
    head2d += (5 + 4 + 1) * (pred + 1) + 5  # cls, box2d, centerness, scales
    head3d = 4 * conv3 + (20 + 10 + 15 + 5) * (pred + 1) + 5 * pred + 5 * 5
    fpn = (128 + 256 + 512) * 256 + 3 * conv3 + 2 * (conv3 + 256)
    assert count(model.fcos2d_head) == head2d == 4_762_127
    assert count(model.fcos3d_head) == head3d == 2_486_091
    assert count(model.backbone) - count(model.backbone.bottom_up) == fpn == 3_179_008
    assert count(model) == count(model.backbone.bottom_up) + fpn + head2d + head3d


def test_initial_values_follow_the_config(model: DD3D) -> None:
    state = model.state_dict()
    assert torch.allclose(state["pixel_mean"].flatten(), torch.tensor([103.53, 116.28, 123.675]))
    assert torch.allclose(state["pixel_std"].flatten(), torch.tensor([57.375, 57.12, 58.395]))
    strides = (8, 16, 32, 64, 128)
    assert model.strides == strides
    for level, stride in enumerate(strides):
        assert state[f"fcos2d_head.scales_box2d_reg.{level}.scale"].item() == stride
        assert state[f"fcos3d_head.scales_proj_ctr.{level}.scale"].item() == stride
        mean = config.MEAN_DEPTH_PER_LEVEL[level]
        std = config.STD_DEPTH_PER_LEVEL[level]
        assert state[f"fcos3d_head.offsets_depth.{level}.bias"].item() == pytest.approx(mean)
        assert state[f"fcos3d_head.scales_depth.{level}.scale"].item() == pytest.approx(0.3 * std)


# --------------------------------------------------------------------------- loading


def test_no_checkpoint_is_an_error() -> None:
    with pytest.raises(ValueError, match="checkpoint is needed"):
        DD3D()


def test_save_then_load_gives_identical_outputs(model: DD3D, checkpoint: Path) -> None:
    loaded = DD3D(checkpoint, score_threshold=0.0)
    image, K = _image(96, 320), _small_K(320, 96)
    a, b = model.detect(image, K), loaded.detect(image, K)
    assert len(a) > 0
    for field in ("boxes3d", "boxes2d", "scores", "labels"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_mismatching_checkpoint_names_the_file_and_key(model: DD3D, tmp_path: Path) -> None:
    state = model.state_dict()
    del state["fcos3d_head.box3d_conf.0.bias"]
    state["fcos3d_head.box3d_depth.0.bias"] = torch.zeros(5)
    path = tmp_path / "bad.pth"
    torch.save(state, path)
    with pytest.raises(CheckpointError, match=r"bad\.pth.*box3d_conf\.0\.bias") as err:
        DD3D(path)
    assert "fcos3d_head.box3d_depth.0.bias" in str(err.value)
    with pytest.raises(CheckpointError, match="not found"):
        DD3D(tmp_path / "absent.pth")


# --------------------------------------------------------------------------- inference


def test_detect_at_kitti_size(model: DD3D) -> None:
    captured: dict[str, object] = {}
    hooks = [
        model.fcos2d_head.register_forward_hook(lambda m, i, o: captured.update(o2d=o)),
        model.fcos3d_head.register_forward_hook(lambda m, i, o: captured.update(o3d=o)),
    ]
    try:
        dets = model.detect(_image(375, 1242), K_KITTI)
    finally:
        for hook in hooks:
            hook.remove()
    # Padded to 1280 x 384 (multiples of 128): P3 48 x 160 ... P7 3 x 10.
    out2d, out3d = captured["o2d"], captured["o3d"]
    assert isinstance(out2d, FCOS2DOutputs) and isinstance(out3d, FCOS3DOutputs)
    sizes = [(48, 160), (24, 80), (12, 40), (6, 20), (3, 10)]
    for level, (fh, fw) in enumerate(sizes):
        assert out2d.logits[level].shape == (1, 5, fh, fw)
        assert out2d.box2d_reg[level].shape == (1, 4, fh, fw)
        assert out2d.centerness[level].shape == (1, 1, fh, fw)
        assert out3d.quat[level].shape == (1, 20, fh, fw)
        assert out3d.proj_ctr[level].shape == (1, 10, fh, fw)
        assert out3d.depth[level].shape == (1, 5, fh, fw)
        assert out3d.size[level].shape == (1, 15, fh, fw)
        assert out3d.conf[level].shape == (1, 5, fh, fw)
        assert bool((out2d.box2d_reg[level] >= 0).all())

    assert isinstance(dets, Detections3D)
    n = len(dets)
    assert 0 < n <= config.POST_NMS_TOPK
    assert dets.boxes3d.shape == (n, 7) and dets.boxes3d.dtype == np.float64
    assert dets.boxes2d.shape == (n, 4) and dets.boxes2d.dtype == np.float64
    assert dets.scores.shape == (n,) and dets.scores.dtype == np.float64
    assert dets.labels.shape == (n,) and dets.labels.dtype == np.int64
    assert np.all(np.isfinite(dets.boxes3d)) and np.all(np.isfinite(dets.boxes2d))
    assert np.all((dets.scores >= 0) & (dets.scores <= 1))
    assert np.all(np.diff(dets.scores) <= 0)
    assert set(dets.labels.tolist()) <= {1, 2, 3, 4, 5}
    x1, y1, x2, y2 = dets.boxes2d.T
    assert np.all((x1 >= 0) & (x2 <= 1242) & (x1 < x2) & (y1 >= 0) & (y2 <= 375) & (y1 < y2))
    h, w, length = dets.boxes3d[:, 3], dets.boxes3d[:, 4], dets.boxes3d[:, 5]
    canon = np.asarray(config.CANONICAL_BOX3D_SIZES)[dets.labels - 1]  # (w, l, h)
    # (tanh + 1) * canonical: in (0, 2 canonical] (random weights do reach the ends)
    assert np.all((w > 0) & (w <= 2 * canon[:, 0] + 1e-6))
    assert np.all((length > 0) & (length <= 2 * canon[:, 1] + 1e-6))
    assert np.all((h > 0) & (h <= 2 * canon[:, 2] + 1e-6))
    assert np.all((dets.boxes3d[:, 2] >= 0.1 - 1e-6) & (dets.boxes3d[:, 2] <= 80 + 1e-6))
    assert np.all(np.abs(dets.boxes3d[:, 6]) <= math.pi + 1e-6)
    frame = dets.to_frame_detections()
    assert len(frame) == n and frame.labels.dtype == np.int32
    np.testing.assert_array_equal(frame.boxes3d, dets.boxes3d)


def test_score_threshold_and_input_scale(model: DD3D, checkpoint: Path) -> None:
    image, K = _image(96, 320, seed=3), _small_K(320, 96)
    everything = model.detect(image, K)
    kept = DD3D(checkpoint, score_threshold=0.5).detect(image, K)
    assert 0 < len(kept) < len(everything)
    assert len(kept) == int(np.sum(everything.scores >= 0.5))
    np.testing.assert_array_equal(kept.scores, everything.scores[everything.scores >= 0.5])

    half = DD3D(checkpoint, score_threshold=0.0, input_scale=0.5)
    x, K_net, (h, w) = half.preprocess(image, K)
    assert (h, w) == (48, 160) and x.shape == (1, 3, 128, 256)
    np.testing.assert_allclose(K_net.numpy(), np.diag([0.5, 0.5, 1.0]) @ K)
    dets = half.detect(image, K)
    assert np.all((dets.boxes2d[:, 2] <= 320) & (dets.boxes2d[:, 3] <= 96))


def test_preprocess_is_bgr_normalised_and_zero_padded(model: DD3D) -> None:
    image = np.zeros((20, 30, 3), np.uint8)
    image[..., 0] = 200  # red
    x, K_net, size = model.preprocess(image, _small_K(30, 20))
    assert x.shape == (1, 3, 128, 128) and size == (20, 30)
    blue, red = x[0, 0, 0, 0].item(), x[0, 2, 0, 0].item()
    assert blue == pytest.approx((0 - 103.53) / 57.375)
    assert red == pytest.approx((200 - 123.675) / 58.395)
    assert torch.all(x[0, :, 20:, :] == 0) and torch.all(x[0, :, :, 30:] == 0)
    with pytest.raises(ValueError, match="image"):
        model.preprocess(image.astype(np.float32), _small_K(30, 20))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="K"):
        model.preprocess(image, np.eye(4))


# --------------------------------------------------------------------------- decoding


def _K_t() -> tuple[torch.Tensor, torch.Tensor]:
    K = torch.tensor(
        [[700.0, 0.0, 600.0], [0.0, 700.0, 180.0], [0.0, 0.0, 1.0]], dtype=torch.float64
    )
    return K, torch.linalg.inv(K)


def test_feature_locations_and_2d_boxes() -> None:
    locs = feature_locations(2, 3, 8, dtype=torch.float64)
    expected = [[0, 0], [8, 0], [16, 0], [0, 8], [8, 8], [16, 8]]
    assert locs.tolist() == expected
    box = boxes2d_from_ltrb(torch.tensor([[608.0, 184.0]]), torch.tensor([[10.0, 20, 30, 40]]))
    assert box.tolist() == [[598.0, 164.0, 638.0, 224.0]]


def test_depth_is_rescaled_by_the_focal_length() -> None:
    _, inv_K = _K_t()
    # z = raw * f / (500 * sqrt(2)) for fx = fy = f = 700
    raw = torch.tensor([10 * math.sqrt(2), 0.0, 1e4], dtype=torch.float64)
    z = metric_depth(raw, inv_K)
    assert z.tolist() == pytest.approx([14.0, 0.1, 80.0])


def test_sizes_are_tanh_scaled_canonical_sizes_and_stay_positive() -> None:
    canon = canonical_sizes_tensor()[:1].expand(4, 3)
    deltas = torch.tensor([[0.0] * 3, [math.atanh(-0.5)] * 3, [30.0] * 3, [-30.0] * 3])
    sizes = sizes_from_deltas(deltas, canon)
    torch.testing.assert_close(sizes[0], canon[0])
    torch.testing.assert_close(sizes[1], 0.5 * canon[0])
    torch.testing.assert_close(sizes[2], 2 * canon[0])
    assert bool((sizes[3] > 0).all())  # float32 tanh(-30) + 1 would be exactly 0


def test_decode_a_box_at_the_principal_point() -> None:
    """Projected centre at the principal point: allocentric = egocentric."""
    _, inv_K = _K_t()
    s = 1.0 / math.sqrt(2)
    # q = q_y(pi/2) * q_x(pi/2) = (1/2, 1/2, 1/2, -1/2): an upright box with ry = pi/2
    quat = torch.tensor([[1.0, 1.0, 1.0, -1.0]], dtype=torch.float64)  # not unit: normalised
    box = decode_boxes3d(
        quat,
        proj_ctr_offset=torch.tensor([[-8.0, -4.0]], dtype=torch.float64),
        depth_raw=torch.tensor([10 * math.sqrt(2)], dtype=torch.float64),  # z = 14
        size_deltas=torch.zeros(1, 3, dtype=torch.float64),  # canonical car
        locations=torch.tensor([[608.0, 184.0]], dtype=torch.float64),
        inv_K=inv_K,
        canonical=CANON[:1],
    )
    expected = [0.0, CAR_H / 2, 14.0, CAR_H, CAR_W, CAR_L, math.pi / 2]
    assert box[0].tolist() == pytest.approx(expected, abs=1e-9)
    assert s == pytest.approx(math.sqrt(0.5))


def test_decode_an_off_axis_box_converts_allocentric_to_egocentric() -> None:
    """Centre at u = cx + fx: the viewing ray is 45 degrees right, so an allocentric yaw of 0
    is an egocentric yaw of pi/4; a size delta of atanh(0.5) gives 1.5 x the canonical size."""
    _, inv_K = _K_t()
    c = math.cos(math.pi / 4)
    quat = torch.tensor([[c, c, 0.0, 0.0]], dtype=torch.float64)  # R_x(pi/2): ry_local = 0
    z = 10.0
    box = decode_boxes3d(
        quat,
        proj_ctr_offset=torch.tensor([[4.0, -4.0]], dtype=torch.float64),
        depth_raw=torch.tensor([z * 500 * math.sqrt(2) / 700], dtype=torch.float64),
        size_deltas=torch.full((1, 3), math.atanh(0.5), dtype=torch.float64),
        locations=torch.tensor([[1296.0, 184.0]], dtype=torch.float64),  # centre (1300, 180)
        inv_K=inv_K,
        canonical=CANON[1:2],  # pedestrian
    )
    w, length, h = (1.5 * v for v in config.CANONICAL_BOX3D_SIZES[1])
    expected = [10.0, h / 2, 10.0, h, w, length, math.pi / 4]
    assert box[0].tolist() == pytest.approx(expected, abs=1e-9)


def test_local_frame_is_a_rotation_about_y_for_rays_in_the_horizon() -> None:
    _, inv_K = _K_t()
    R = local_to_camera(torch.tensor([[1300.0, 180.0]], dtype=torch.float64), inv_K)[0]
    c = math.cos(math.pi / 4)
    expected = [[c, 0.0, c], [0.0, 1.0, 0.0], [-c, 0.0, c]]  # R_y(pi/4)
    assert R.tolist() == [pytest.approx(row, abs=1e-12) for row in expected]


def test_yaw_convention_matches_the_official_labels_and_the_core_geometry() -> None:
    ry = torch.tensor([-3.0, -1.2, 0.0, 0.4, 2.9], dtype=torch.float64)
    R = yaw_to_rotation(ry)
    for i, angle in enumerate(ry.tolist()):
        # kitti_3d/build.py: Quaternion(axis=[1,0,0], pi/2) * Quaternion(axis=[0,0,1], -ry)
        ca, sa = math.cos(-angle), math.sin(-angle)
        R_z = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
        R_x = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
        np.testing.assert_allclose(R[i].numpy(), R_x @ R_z, atol=1e-12)
    boxes = np.zeros((5, 7))
    boxes[:, 2], boxes[:, 3:6], boxes[:, 6] = 10.0, [1.5, 1.6, 3.9], ry.numpy()
    T_co, _ = _core.box3d_to_pose(boxes)  # KITTI object axes R_y(ry)
    np.testing.assert_allclose(R.numpy(), T_co[:, :3, :3] @ np.array(R_x), atol=1e-12)
    assert rotation_to_yaw(R).tolist() == pytest.approx(ry.tolist(), abs=1e-12)


def test_encode_decode_round_trip() -> None:
    rng = np.random.default_rng(7)
    n = 50
    K, inv_K = _K_t()
    labels = rng.integers(0, 5, n)
    canon = CANON[labels]
    boxes = np.zeros((n, 7))
    boxes[:, 0] = rng.uniform(-15, 15, n)
    boxes[:, 1] = rng.uniform(0.5, 2.5, n)
    boxes[:, 2] = rng.uniform(3, 70, n)
    boxes[:, 3:6] = canon.numpy()[:, [2, 0, 1]] * rng.uniform(0.3, 1.7, (n, 3))  # h, w, l
    boxes[:, 6] = rng.uniform(-math.pi + 1e-3, math.pi - 1e-3, n)
    boxes_t = torch.from_numpy(boxes)
    # Locations: the stride-16 cell of the projected centre (the offset is a few pixels).
    centre = (
        boxes_t[:, :3]
        - torch.stack([torch.zeros(n), boxes_t[:, 3] / 2, torch.zeros(n)], dim=1).double()
    )
    uv = (centre @ K.T)[:, :2] / (centre @ K.T)[:, 2:]
    locations = torch.floor(uv / 16) * 16
    enc = encode_boxes3d(boxes_t, locations, K, canon)
    assert torch.allclose(enc.quat.norm(dim=1), torch.ones(n, dtype=torch.float64))
    decoded = decode_boxes3d(
        enc.quat, enc.proj_ctr_offset, enc.depth_raw, enc.size_deltas, locations, inv_K, canon
    )
    np.testing.assert_allclose(decoded.numpy(), boxes, atol=1e-5)
    # The allocentric quaternion differs from the egocentric one away from the optical axis.
    R_alloc = quaternion_to_matrix(enc.quat)
    assert float((R_alloc - yaw_to_rotation(boxes_t[:, 6])).abs().max()) > 0.1


def _head_outputs(
    logits: torch.Tensor, ctr: torch.Tensor, conf: torch.Tensor, ltrb: torch.Tensor
) -> tuple[FCOS2DOutputs, FCOS3DOutputs]:
    """One-level head outputs (batch 1) on a map of logits (C, H, W)."""
    c, h, w = logits.shape
    quat = torch.zeros(4 * c, h, w)
    quat[0:c] = 1.0  # w component of every class: identity allocentric rotation
    out2d = FCOS2DOutputs([logits[None]], [ltrb[None]], [ctr[None]])
    out3d = FCOS3DOutputs(
        quat=[quat[None]],
        proj_ctr=[torch.zeros(1, 2 * c, h, w)],
        depth=[torch.full((1, c, h, w), 20.0)],
        size=[torch.zeros(1, 3 * c, h, w)],
        conf=[conf[None]],
    )
    return out2d, out3d


def test_decode_detections_scores_thresholds_and_per_class_nms() -> None:
    c, h, w = 5, 4, 6
    logits = torch.full((c, h, w), -20.0)
    logits[0, 1, 1] = 2.0  # car at (8, 8)
    logits[0, 1, 2] = 1.0  # weaker car at (16, 8): overlaps the first -> suppressed
    logits[1, 1, 2] = 0.5  # pedestrian with the same box: another class -> kept
    logits[2, 3, 5] = -3.5  # cyclist below the pre-NMS threshold (0.029 * 0.73 < 0.05)
    ctr = torch.full((1, h, w), 1.0)
    conf = torch.full((c, h, w), 0.0)
    conf[0, 1, 1] = 2.0
    ltrb = torch.full((4, h, w), 10.0)
    ltrb[:, 1, 2] = torch.tensor([18.0, 10.0, 2.0, 10.0])  # same box as the first car
    out2d, out3d = _head_outputs(logits, ctr, conf, ltrb)
    K = torch.tensor([[100.0, 0.0, 24.0], [0.0, 100.0, 16.0], [0.0, 0.0, 1.0]])
    dets = decode_detections(out2d, out3d, (8,), K, canonical_sizes_tensor())

    sig = torch.sigmoid
    s_car = math.sqrt(sig(torch.tensor(2.0)) * sig(torch.tensor(1.0)))
    s_ped = math.sqrt(sig(torch.tensor(0.5)) * sig(torch.tensor(1.0)))
    assert dets.labels.tolist() == [0, 1]
    assert dets.scores2d.tolist() == pytest.approx([s_car, s_ped], rel=1e-6)
    assert dets.scores3d.tolist() == pytest.approx(
        [s_car * float(sig(torch.tensor(2.0))), s_ped * 0.5], rel=1e-6
    )
    assert dets.boxes2d.tolist() == [[-2.0, -2.0, 18.0, 18.0]] * 2
    # 3D: centre at the location, z = 20 * 100 / (500 sqrt 2), identity allocentric rotation.
    z = 20 * 100 / (500 * math.sqrt(2))
    x_car = (8 - 24) / 100 * z
    h_car = CAR_H
    assert dets.boxes3d[0, :6].tolist() == pytest.approx(
        [x_car, (8 - 16) / 100 * z + h_car / 2, z, h_car, CAR_W, CAR_L], rel=1e-5
    )

    # Without NMS the weaker car comes back.
    all_dets = decode_detections(out2d, out3d, (8,), K, canonical_sizes_tensor(), nms_thresh=0.0)
    assert sorted(all_dets.labels.tolist()) == [0, 0, 1]
    # post-NMS top-k keeps the best 2D scores.
    top1 = decode_detections(out2d, out3d, (8,), K, canonical_sizes_tensor(), post_nms_topk=1)
    assert top1.labels.tolist() == [0]


def test_decode_detections_without_candidates_is_empty() -> None:
    c, h, w = 5, 2, 3
    out2d, out3d = _head_outputs(
        torch.full((c, h, w), -20.0),
        torch.zeros(1, h, w),
        torch.zeros(c, h, w),
        torch.ones(4, h, w),
    )
    K = torch.tensor([[100.0, 0.0, 12.0], [0.0, 100.0, 8.0], [0.0, 0.0, 1.0]])
    dets = decode_detections(out2d, out3d, (8,), K, canonical_sizes_tensor())
    assert dets.boxes2d.shape == (0, 4) and dets.boxes3d.shape == (0, 7)
    assert dets.labels.numel() == 0


def test_channels_last_gives_the_same_detections(model: DD3D, checkpoint: Path) -> None:
    image, K = _image(96, 320, seed=5), _small_K(320, 96)
    a = model.detect(image, K)
    b = DD3D(checkpoint, score_threshold=0.0, channels_last=True).detect(image, K)
    assert len(a) == len(b) > 0
    np.testing.assert_array_equal(a.labels, b.labels)
    np.testing.assert_allclose(a.scores, b.scores, atol=1e-4)
    np.testing.assert_allclose(a.boxes2d, b.boxes2d, atol=1e-2)


def test_quaternion_conversions_match_scipy() -> None:
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(11)
    quat = rng.normal(size=(20, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    reference = Rotation.from_quat(quat[:, [1, 2, 3, 0]]).as_matrix()  # scipy: scalar last
    R = quaternion_to_matrix(torch.from_numpy(quat))
    np.testing.assert_allclose(R.numpy(), reference, atol=1e-12)
    back = matrix_to_quaternion(R).numpy()
    np.testing.assert_allclose(back, quat * np.sign(quat[:, :1]), atol=1e-12)


def test_yaw_of_a_tilted_rotation_follows_the_official_axis_angle_rule() -> None:
    """kitti_3d_evaluator: q' = R_x(-pi/2) q; ry = -angle(q') if axis(q').z > 0 else angle."""
    from scipy.spatial.transform import Rotation

    R_x = Rotation.from_euler("x", math.pi / 2)
    for yaw, tilt in [(0.5, 0.1), (-2.0, -0.2), (2.8, 0.15)]:
        R_kitti = Rotation.from_euler("z", -yaw) * Rotation.from_euler("x", tilt)
        rotvec = R_kitti.as_rotvec()
        angle = float(np.linalg.norm(rotvec))
        expected = -angle if rotvec[2] > 0 else angle
        R = torch.from_numpy((R_x * R_kitti).as_matrix()[None])
        assert rotation_to_yaw(R).item() == pytest.approx(expected, abs=1e-12)
        assert abs(expected - yaw) < 0.05  # close to the yaw for a small tilt
