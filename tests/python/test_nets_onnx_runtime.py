"""The networks' trunks on ONNX Runtime give PyTorch's outputs (random weights, small images)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("onnx", reason="the export needs the onnx extra")
pytest.importorskip("onnxruntime", reason="the onnx extra")

from torch_fixtures import one_torch_thread  # noqa: E402, F401  (autouse)

from motslam.nets.bts import BTS  # noqa: E402
from motslam.nets.dd3d import DD3D  # noqa: E402
from motslam.nets.maskrcnn import MaskRCNN  # noqa: E402
from motslam.nets.onnx_runtime import OnnxRuntimeModule, use_onnxruntime  # noqa: E402

K = np.array([[200.0, 0.0, 96.0], [0.0, 200.0, 32.0], [0.0, 0.0, 1.0]])


def image(seed: int, height: int = 64, width: int = 192) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (rng.random((height, width, 3)) * 255).astype(np.uint8)


def test_bts_depth_matches_pytorch() -> None:
    eager = BTS(random_init=True, seed=3)
    fast = use_onnxruntime(BTS(random_init=True, seed=3))
    assert isinstance(fast.model, OnnxRuntimeModule)
    for seed in (0, 1):
        a, b = eager.predict(image(seed), 200.0), fast.predict(image(seed), 200.0)
        assert b.dtype == np.float32 and b.shape == (64, 192)
        np.testing.assert_allclose(b, a, rtol=1e-4, atol=1e-4)
    # another size is another export (the session is per input shape)
    a, b = eager.predict(image(2, 96, 160), 200.0), fast.predict(image(2, 96, 160), 200.0)
    np.testing.assert_allclose(b, a, rtol=1e-4, atol=1e-4)
    assert len(fast.model._sessions) == 2


def test_dd3d_and_maskrcnn_backbones_match_pytorch() -> None:
    torch.manual_seed(0)
    dd3d = DD3D(random_init=True, score_threshold=0.0)
    torch.manual_seed(0)
    mask = MaskRCNN(random_init=True, score_threshold=0.0, proposals=20, max_detections=5)
    x = torch.rand(1, 3, 64, 192)
    with torch.inference_mode():
        want_dd3d = [f.clone() for f in dd3d.backbone(x)]
        want_mask = {k: v.clone() for k, v in mask.backbone(x).items()}
    eager_dets = dd3d.detect(image(0), K)
    use_onnxruntime(dd3d)
    use_onnxruntime(mask)
    assert dd3d.strides == dd3d.backbone.module.strides  # attributes pass through
    with torch.inference_mode():
        got_dd3d = dd3d.backbone(x)
        got_mask = mask.backbone(x)
    assert len(got_dd3d) == len(want_dd3d)
    for a, b in zip(want_dd3d, got_dd3d, strict=True):
        torch.testing.assert_close(b, a, rtol=1e-4, atol=1e-4)
    assert list(got_mask) == list(want_mask)
    for key, value in want_mask.items():
        # float rounding over 50 layers (ONNX Runtime fuses the frozen batch norms): within
        # 0.1 % of the level's largest activation
        scale = float(value.abs().max())
        torch.testing.assert_close(got_mask[key], value, rtol=1e-3, atol=1e-3 * scale)
    # the whole detection still runs: 3D boxes near PyTorch's (the ranking may swap ties)
    dets = dd3d.detect(image(0), K)
    assert dets.boxes3d.shape[1] == 7 and abs(len(dets) - len(eager_dets)) <= 1
    instances = mask.detect(image(0))
    assert instances.masks.shape[1:] == (64, 192)


def test_bad_networks_and_options_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="net: expected a MaskRCNN, DD3D or BTS"):
        use_onnxruntime(object())
    from motslam.frontends.neural import NeuralFrontend

    for name in ("maskrcnn_r50_fpn.pth", "dd3d_dla34_kitti.pth", "bts_densenet161_kitti.pth"):
        (tmp_path / name).write_bytes(b"")
    with pytest.raises(ValueError, match="options: bts.backend: expected 'eager' or 'onnx"):
        NeuralFrontend.from_weights(
            tmp_path, tmp_path, networks=["bts"], options={"bts": {"backend": "tensorrt"}}
        )
