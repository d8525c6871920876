"""Tests of the BTS port: official checkpoint names, LPG geometry, pre/post-processing,
strict checkpoint loading and inference at KITTI size (random weights: no checkpoint is
shipped)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from motslam.nets.bts import (
    BTS,
    KITTI_REFERENCE_FOCAL,
    BtsModel,
    Padding,
    local_planar_guidance,
    padding_to_multiple,
    postprocess_depth,
)
from motslam.nets.bts.decoder import LocalPlanarGuidance, Reduction1x1
from motslam.nets.checkpoint import CheckpointError

KITTI_FOCAL = 721.5377  # P2[0,0] of the KITTI raw / tracking calibration


def _bn(prefix: str, channels: int) -> dict[str, tuple[int, ...]]:
    """The five state-dict entries of a BatchNorm2d."""
    return {
        f"{prefix}.weight": (channels,),
        f"{prefix}.bias": (channels,),
        f"{prefix}.running_mean": (channels,),
        f"{prefix}.running_var": (channels,),
        f"{prefix}.num_batches_tracked": (),
    }


def _daspp(name: str, in_ch: int, first_bn: bool) -> dict[str, tuple[int, ...]]:
    keys: dict[str, tuple[int, ...]] = {}
    seq = f"decoder.{name}.atrous_conv"
    if first_bn:
        keys |= _bn(f"{seq}.first_bn", in_ch)
    keys[f"{seq}.aconv_sequence.1.weight"] = (256, in_ch, 1, 1)
    keys |= _bn(f"{seq}.aconv_sequence.2", 256)
    keys[f"{seq}.aconv_sequence.4.weight"] = (128, 256, 3, 3)
    return keys


def _official_decoder_keys() -> dict[str, tuple[int, ...]]:
    """Decoder keys and shapes of cleinc/bts pytorch/bts.py ``bts`` with bts_size 512 and the
    densenet161_bts channels [96, 96, 192, 384, 2208], written out from the official code."""
    d: dict[str, tuple[int, ...]] = {"decoder.upconv5.conv.weight": (512, 2208, 3, 3)}
    d |= _bn("decoder.bn5", 512)
    d["decoder.conv5.0.weight"] = (512, 512 + 384, 3, 3)
    d["decoder.upconv4.conv.weight"] = (256, 512, 3, 3)
    d |= _bn("decoder.bn4", 256)
    d["decoder.conv4.0.weight"] = (256, 256 + 192, 3, 3)
    d |= _bn("decoder.bn4_2", 256)
    d |= _daspp("daspp_3", 256, first_bn=False)
    d |= _daspp("daspp_6", 576, first_bn=True)
    d |= _daspp("daspp_12", 704, first_bn=True)
    d |= _daspp("daspp_18", 832, first_bn=True)
    d |= _daspp("daspp_24", 960, first_bn=True)
    d["decoder.daspp_conv.0.weight"] = (128, 896, 3, 3)
    d["decoder.reduc8x8.reduc.inter_128_128.0.weight"] = (128, 128, 1, 1)
    d["decoder.reduc8x8.reduc.inter_128_64.0.weight"] = (64, 128, 1, 1)
    d["decoder.reduc8x8.reduc.inter_64_32.0.weight"] = (32, 64, 1, 1)
    d["decoder.reduc8x8.reduc.inter_32_16.0.weight"] = (16, 32, 1, 1)
    d["decoder.reduc8x8.reduc.inter_16_8.0.weight"] = (8, 16, 1, 1)
    d["decoder.reduc8x8.reduc.plane_params.weight"] = (3, 8, 1, 1)
    d["decoder.upconv3.conv.weight"] = (128, 128, 3, 3)
    d |= _bn("decoder.bn3", 128)
    d["decoder.conv3.0.weight"] = (128, 128 + 96 + 1, 3, 3)
    d["decoder.reduc4x4.reduc.inter_128_64.0.weight"] = (64, 128, 1, 1)
    d["decoder.reduc4x4.reduc.inter_64_32.0.weight"] = (32, 64, 1, 1)
    d["decoder.reduc4x4.reduc.inter_32_16.0.weight"] = (16, 32, 1, 1)
    d["decoder.reduc4x4.reduc.inter_16_8.0.weight"] = (8, 16, 1, 1)
    d["decoder.reduc4x4.reduc.plane_params.weight"] = (3, 8, 1, 1)
    d["decoder.upconv2.conv.weight"] = (64, 128, 3, 3)
    d |= _bn("decoder.bn2", 64)
    d["decoder.conv2.0.weight"] = (64, 64 + 96 + 1, 3, 3)
    d["decoder.reduc2x2.reduc.inter_64_32.0.weight"] = (32, 64, 1, 1)
    d["decoder.reduc2x2.reduc.inter_32_16.0.weight"] = (16, 32, 1, 1)
    d["decoder.reduc2x2.reduc.inter_16_8.0.weight"] = (8, 16, 1, 1)
    d["decoder.reduc2x2.reduc.plane_params.weight"] = (3, 8, 1, 1)
    d["decoder.upconv1.conv.weight"] = (32, 64, 3, 3)
    d["decoder.reduc1x1.reduc.inter_32_16.0.weight"] = (16, 32, 1, 1)
    d["decoder.reduc1x1.reduc.inter_16_8.0.weight"] = (8, 16, 1, 1)
    d["decoder.reduc1x1.reduc.final.0.weight"] = (1, 8, 1, 1)
    d["decoder.conv1.0.weight"] = (32, 32 + 4, 3, 3)
    d["decoder.get_depth.0.weight"] = (1, 32, 3, 3)
    return d


#: Encoder children of torchvision's densenet161().features that hold parameters.
_ENCODER_CHILDREN = {
    "conv0", "norm0", "denseblock1", "transition1", "denseblock2", "transition2",
    "denseblock3", "transition3", "denseblock4", "norm5",
}  # fmt: skip


@pytest.fixture(scope="module")
def bts() -> BTS:
    return BTS(random_init=True, seed=0)


@pytest.fixture(scope="module")
def small_image() -> np.ndarray:
    rng = np.random.default_rng(1)
    return rng.integers(0, 256, size=(96, 320, 3), dtype=np.uint8)


def test_checkpoint_is_required() -> None:
    with pytest.raises(ValueError, match="checkpoint"):
        BTS()
    with pytest.raises(ValueError, match="not both"):
        BTS("model", random_init=True)


def test_state_dict_keys_are_the_official_ones(bts: BTS) -> None:
    state = bts.model.state_dict()
    shapes = {k: tuple(v.shape) for k, v in state.items()}
    decoder = {k: s for k, s in shapes.items() if k.startswith("decoder.")}
    expected = _official_decoder_keys()
    assert len(expected) == 110
    assert sorted(set(expected) - set(decoder)) == []
    assert sorted(set(decoder) - set(expected)) == []
    assert decoder == expected
    encoder = [k for k in shapes if not k.startswith("decoder.")]
    assert all(k.startswith("encoder.base_model.") for k in encoder)
    assert {k.split(".")[2] for k in encoder} == _ENCODER_CHILDREN
    assert len(encoder) == 965 and len(shapes) == 1075
    assert shapes["encoder.base_model.conv0.weight"] == (96, 3, 7, 7)
    assert shapes["encoder.base_model.denseblock1.denselayer1.norm1.weight"] == (96,)
    assert shapes["encoder.base_model.transition3.conv.weight"] == (1056, 2112, 1, 1)
    assert shapes["encoder.base_model.denseblock4.denselayer24.conv2.weight"] == (48, 192, 3, 3)
    assert shapes["encoder.base_model.norm5.running_var"] == (2208,)
    # The official README lists 47.0M parameters for the DenseNet-161 model.
    assert sum(p.numel() for p in bts.model.parameters()) == 47_000_688


def test_lpg_matches_the_plane_to_depth_formula() -> None:
    # Two 2x2 blocks: a fronto-parallel plane at 10 m, and a plane tilted about the y axis,
    # n = (0.6, 0, 0.8), d = 8: depth = d / (0.6 u + 0.8) with u = -1/4, +1/4 in the block.
    plane = torch.tensor([[[[0.0, 0.6]], [[0.0, 0.0]], [[1.0, 0.8]], [[10.0, 8.0]]]])
    depth = local_planar_guidance(plane, 2)
    expected = [[10.0, 10.0, 8 / 0.65, 8 / 0.95]] * 2
    assert depth.shape == (1, 2, 4)
    np.testing.assert_allclose(depth[0].numpy(), expected, rtol=1e-6)
    np.testing.assert_allclose(depth[0, 0, 2:].numpy(), [12.307692, 8.421053], rtol=1e-6)
    # Tilt about x at ratio 4: rows v = -3/8, -1/8, 1/8, 3/8, depth = 8 / (0.6 v + 0.8).
    plane = torch.tensor([0.0, 0.6, 0.8, 8.0]).view(1, 4, 1, 1)
    depth = LocalPlanarGuidance(4)(plane)
    rows = [13.913043, 11.034483, 9.142857, 7.804878]
    np.testing.assert_allclose(depth[0].numpy(), np.repeat(np.array(rows)[:, None], 4, 1), 1e-6)


def test_reduction_maps_zero_logits_to_the_middle_plane() -> None:
    # sigmoid(0) = 1/2: theta = pi/6, phi = pi, distance = max_depth / 2.
    reduc = Reduction1x1(16, 8, max_depth=80.0)
    assert [n for n, _ in reduc.reduc.named_children()] == ["inter_16_8", "plane_params"]
    plane_params = reduc.reduc.get_submodule("plane_params")
    assert isinstance(plane_params, torch.nn.Conv2d)
    with torch.no_grad():
        plane_params.weight.zero_()
    plane = reduc(torch.randn(1, 16, 2, 3)).detach()
    expected = [-0.5, 0.0, math.sqrt(3) / 2, 40.0]
    np.testing.assert_allclose(plane[0, :, 1, 2].numpy(), expected, atol=1e-6)


def test_padding_to_multiple_of_32() -> None:
    assert padding_to_multiple(375, 1242) == Padding(top=9, bottom=0, left=3, right=3)
    assert padding_to_multiple(352, 1216) == Padding(0, 0, 0, 0)
    assert padding_to_multiple(96, 321) == Padding(top=0, bottom=0, left=15, right=16)
    with pytest.raises(ValueError, match="height"):
        padding_to_multiple(0, 10)


def test_postprocess_crops_clamps_and_cleans() -> None:
    raw = torch.full((1, 1, 4, 6), -7.0)  # padding rows/columns: must be cut away
    raw[0, 0, 1:, 1:5] = torch.tensor(
        [[5.0, float("nan"), 100.0, 0.0], [float("inf"), -1.0, 80.0, 1e-4], [1, 2, 3, 4]]
    )
    out = postprocess_depth(raw, Padding(top=1, bottom=0, left=1, right=1), (3, 4), 80.0)
    expected = [[5.0, 1e-3, 80.0, 1e-3], [80.0, 1e-3, 80.0, 1e-3], [1.0, 2.0, 3.0, 4.0]]
    assert out.dtype == np.float32 and out.shape == (3, 4)
    np.testing.assert_allclose(out, expected, rtol=1e-6)


def test_postprocess_resizes_bilinearly_to_input_size() -> None:
    # Half-pixel centres, scale 2: output samples at x = 0, 1/4, 3/4, 1 (edge-clamped) of the
    # 2x2 grid [[0, 4], [8, 12]], i.e. value = 4 x + 8 y.
    raw = torch.tensor([[0.0, 4.0], [8.0, 12.0]]) + 1.0
    out = postprocess_depth(raw, Padding(0, 0, 0, 0), (4, 4), 80.0)
    expected = np.array([[0, 1, 3, 4], [2, 3, 5, 6], [6, 7, 9, 10], [8, 9, 11, 12]]) + 1.0
    np.testing.assert_allclose(out, expected, rtol=1e-6)


def test_output_scales_with_focal_as_the_kitti_model(bts: BTS) -> None:
    x = torch.randn(1, 3, 64, 96)
    reference = bts.forward(x, KITTI_REFERENCE_FOCAL)
    half = bts.forward(x, KITTI_REFERENCE_FOCAL / 2)
    torch.testing.assert_close(half, reference / 2, rtol=1e-6, atol=0.0)
    assert 0.0 < float(reference.min()) and float(reference.max()) < 80.0
    plain = BtsModel(focal_scaling=False).eval()
    plain.load_state_dict(bts.model.state_dict())
    with torch.inference_mode():
        unscaled = plain(x, torch.tensor([123.0])).depth
    torch.testing.assert_close(unscaled, reference, rtol=1e-5, atol=1e-3)  # NCHW vs NHWC


def test_predict_at_kitti_size(bts: BTS) -> None:
    rng = np.random.default_rng(2)
    image = rng.integers(0, 256, size=(375, 1242, 3), dtype=np.uint8)
    depth = bts.predict(image, KITTI_FOCAL)
    assert depth.shape == (375, 1242) and depth.dtype == np.float32
    assert np.isfinite(depth).all()
    assert depth.min() > 0.0 and depth.max() <= 80.0
    assert depth.std() > 0.1  # random weights still give a non-degenerate map


def test_input_scale_resizes_and_scales_focal(
    small_image: np.ndarray, monkeypatch: pytest.MonkeyPatch
) -> None:
    net = BTS(random_init=True, input_scale=0.5)
    seen: list[tuple[tuple[int, ...], float]] = []
    forward = net.forward

    def spy(x: torch.Tensor, focal: float) -> torch.Tensor:
        seen.append((tuple(x.shape), focal))
        return forward(x, focal)

    monkeypatch.setattr(net, "forward", spy)
    depth = net.predict(small_image, 700.0)
    assert seen == [((1, 3, 64, 160), 350.0)]  # 48x160 padded to 64x160, focal halved
    assert depth.shape == (96, 320) and depth.dtype == np.float32
    assert depth.min() > 0.0 and depth.max() <= 80.0


def test_predict_rejects_bad_arguments(bts: BTS, small_image: np.ndarray) -> None:
    with pytest.raises(ValueError, match="image"):
        bts.predict(small_image.astype(np.float32), 700.0)
    with pytest.raises(ValueError, match="image"):
        bts.predict(small_image[..., 0], 700.0)
    with pytest.raises(ValueError, match="focal"):
        bts.predict(small_image, -1.0)
    with pytest.raises(ValueError, match="focal"):
        bts.predict(small_image, float("nan"))
    with pytest.raises(ValueError, match="input_scale"):
        BTS(random_init=True, input_scale=0.0)


def _save_official(state: dict[str, torch.Tensor], path: Path) -> Path:
    """Store like bts_main.py: DataParallel keys under "model", beside the optimizer state."""
    wrapped = {"module." + k: v for k, v in state.items()}
    torch.save({"global_step": 0, "model": wrapped, "optimizer": {}}, path)
    return path


def test_save_then_load_gives_identical_depth(
    bts: BTS, small_image: np.ndarray, tmp_path: Path
) -> None:
    path = _save_official(bts.model.state_dict(), tmp_path / "model")
    loaded = BTS(path)
    before = bts.predict(small_image, KITTI_FOCAL)
    after = loaded.predict(small_image, KITTI_FOCAL)
    np.testing.assert_array_equal(after, before)
    other = BTS(random_init=True, seed=1).predict(small_image, KITTI_FOCAL)
    assert np.abs(other - before).mean() > 0.1  # the loaded weights are what decides


def test_incompatible_checkpoints_name_file_and_keys(bts: BTS, tmp_path: Path) -> None:
    missing_file = tmp_path / "absent.pth"
    with pytest.raises(CheckpointError, match="absent.pth"):
        BTS(missing_file)
    state = dict(bts.model.state_dict())
    del state["decoder.get_depth.0.weight"]
    state["decoder.conv1.0.weight"] = torch.zeros(32, 35, 3, 3)
    state["decoder.extra.weight"] = torch.zeros(1)
    path = _save_official(state, tmp_path / "broken")
    with pytest.raises(CheckpointError) as info:
        BTS(path)
    message = str(info.value)
    assert str(path) in message
    assert "missing keys: decoder.get_depth.0.weight" in message
    assert "unexpected keys: decoder.extra.weight" in message
    assert "decoder.conv1.0.weight (32, 35, 3, 3) != (32, 36, 3, 3)" in message
    assert isinstance(info.value, ValueError)
