"""Mask R-CNN R50-FPN: checkpoint names and formats (torchvision, detectron2), outputs, classes."""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from torch_fixtures import one_torch_thread  # noqa: E402, F401  (autouse)

from motslam.labels import CLASS_IDS  # noqa: E402
from motslam.nets.checkpoint import CheckpointError  # noqa: E402
from motslam.nets.coco_kitti import (  # noqa: E402
    COCO_CATEGORY_IDS,
    coco_to_kitti,
    match_riders,
)
from motslam.nets.detectron2_keys import (  # noqa: E402
    UNUSED_CLASS_LOGIT,
    detectron2_to_torchvision_key,
    torchvision_to_detectron2,
    torchvision_to_detectron2_key,
)
from motslam.nets.maskrcnn import MaskRCNN, legacy_torchvision_key  # noqa: E402

UNUSED_IDS = sorted(set(range(1, 91)) - set(COCO_CATEGORY_IDS))


def _image(width: int, height: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (rng.random((height, width, 3)) * 255).astype(np.uint8)


def _fix_scores(model: MaskRCNN, logits: dict[int, float]) -> None:
    """Class scores independent of the image: zero weights, chosen biases."""
    with torch.no_grad():
        cls = model.roi_heads.box_predictor.cls_score
        cls.weight.zero_()
        cls.bias.zero_()
        for coco_id, value in logits.items():
            cls.bias[coco_id] = value
        for coco_id in UNUSED_IDS:  # rows detectron2 has no class for
            cls.bias[coco_id] = UNUSED_CLASS_LOGIT


def _random(seed: int = 0, **kwargs: object) -> MaskRCNN:
    torch.manual_seed(seed)
    return MaskRCNN(random_init=True, **kwargs)  # type: ignore[arg-type]


def test_weights_are_required_unless_random_init_is_explicit() -> None:
    with pytest.raises(ValueError, match="checkpoint is needed"):
        MaskRCNN()
    with pytest.raises(CheckpointError, match="not found"):
        MaskRCNN("/nonexistent/maskrcnn.pth")


def test_state_dict_keys_are_torchvision_official_names() -> None:
    keys = list(_random().state_dict())
    # names of torchvision's maskrcnn_resnet50_fpn COCO checkpoint (frozen batch norm: no
    # num_batches_tracked), written out from the architecture
    for name in (
        "backbone.body.conv1.weight",
        "backbone.body.bn1.running_var",
        "backbone.body.layer1.0.downsample.0.weight",
        "backbone.body.layer1.0.downsample.1.running_mean",
        "backbone.body.layer3.5.conv2.weight",
        "backbone.body.layer4.2.bn3.bias",
        "backbone.fpn.inner_blocks.0.0.weight",
        "backbone.fpn.layer_blocks.3.0.bias",
        "rpn.head.conv.0.0.weight",
        "rpn.head.cls_logits.weight",
        "rpn.head.bbox_pred.bias",
        "roi_heads.box_head.fc6.weight",
        "roi_heads.box_head.fc7.bias",
        "roi_heads.box_predictor.cls_score.weight",
        "roi_heads.box_predictor.bbox_pred.weight",
        "roi_heads.mask_head.0.0.weight",
        "roi_heads.mask_head.3.0.bias",
        "roi_heads.mask_predictor.conv5_mask.weight",
        "roi_heads.mask_predictor.mask_fcn_logits.weight",
    ):
        assert name in keys, name
    assert not any("num_batches_tracked" in k for k in keys)
    # 53 frozen batch norms x 4 + 53 convs of the ResNet-50 + 16 FPN + 6 RPN + 8 box + 12 mask
    assert len(keys) == 53 * 5 + 16 + 6 + 8 + 12
    state = _random().state_dict()
    assert tuple(state["roi_heads.box_predictor.cls_score.weight"].shape) == (91, 1024)
    assert tuple(state["roi_heads.box_predictor.bbox_pred.weight"].shape) == (364, 1024)
    assert tuple(state["roi_heads.mask_predictor.mask_fcn_logits.weight"].shape) == (91, 256, 1, 1)


def test_detect_at_kitti_size_shapes_dtypes_ranges() -> None:
    model = _random(score_threshold=0.5, max_detections=5, proposals=30)
    _fix_scores(model, {3: 5.0})  # car
    image = _image(1242, 375)
    dets = model.detect(image)
    n = len(dets)
    assert 1 <= n <= 5
    assert dets.boxes.shape == (n, 4) and dets.boxes.dtype == np.float64
    assert dets.scores.shape == (n,) and dets.scores.dtype == np.float64
    assert dets.labels.shape == (n,) and dets.labels.dtype == np.int64
    assert dets.masks.shape == (n, 375, 1242) and dets.masks.dtype == np.bool_
    assert np.all(dets.labels == CLASS_IDS["Car"])
    # softmax of the fixed logits: e^5 / (e^5 + 90 - 10 + 10 e^-1e4)
    expected = math.exp(5.0) / (math.exp(5.0) + 80.0)
    np.testing.assert_allclose(dets.scores, expected, rtol=1e-5)
    assert np.all(dets.boxes[:, [0, 2]] >= 0) and np.all(dets.boxes[:, [0, 2]] <= 1242)
    assert np.all(dets.boxes[:, [1, 3]] >= 0) and np.all(dets.boxes[:, [1, 3]] <= 375)
    assert np.all(dets.boxes[:, 2] >= dets.boxes[:, 0])
    assert np.all(dets.boxes[:, 3] >= dets.boxes[:, 1])


def test_score_threshold_drops_everything_below() -> None:
    model = _random(score_threshold=0.7, proposals=20)
    _fix_scores(model, {3: 5.0})  # car at 0.65 < 0.7
    assert len(model.detect(_image(256, 96))) == 0


def test_input_scale_keeps_outputs_in_image_coordinates() -> None:
    model = _random(max_detections=3, proposals=20, input_scale=0.5)
    _fix_scores(model, {3: 5.0})
    image = _image(320, 128)
    raw = model.coco_outputs(image)
    assert raw["masks"].shape[-2:] == (128, 320)
    assert len(raw["boxes"]) >= 1
    # proposals are anchors of the half-size image: the boxes reach beyond it
    assert float(raw["boxes"][:, 2].max()) > 160 or float(raw["boxes"][:, 3].max()) > 64
    with pytest.raises(ValueError, match="input_scale"):
        MaskRCNN(random_init=True, input_scale=0.0)
    with pytest.raises(ValueError, match="image"):
        model.detect(image[..., 0])


def test_save_then_load_gives_identical_outputs(tmp_path: Path) -> None:
    model = _random(seed=3, score_threshold=0.0, max_detections=4, proposals=20)
    path = tmp_path / "maskrcnn_r50_fpn.pth"
    model.save(path)
    loaded = MaskRCNN(path, score_threshold=0.0, max_detections=4, proposals=20)
    assert loaded.checkpoint_format == "torchvision"
    image = _image(256, 96, seed=1)
    a, b = model.coco_outputs(image), loaded.coco_outputs(image)
    assert len(a["boxes"]) == 4
    for key in ("boxes", "scores", "labels", "masks"):
        assert torch.equal(a[key], b[key]), key


def test_legacy_torchvision_names_and_wrapped_checkpoints_load(tmp_path: Path) -> None:
    assert legacy_torchvision_key("rpn.head.conv.weight") == "rpn.head.conv.0.0.weight"
    assert legacy_torchvision_key("roi_heads.mask_head.mask_fcn4.bias") == (
        "roi_heads.mask_head.3.0.bias"
    )
    assert legacy_torchvision_key("rpn.head.conv.0.0.weight") == "rpn.head.conv.0.0.weight"
    model = _random(seed=1)
    legacy = {}
    for key, value in model.state_dict().items():
        key = key.replace("rpn.head.conv.0.0.", "rpn.head.conv.")
        for k in range(4):
            key = key.replace(
                f"roi_heads.mask_head.{k}.0.", f"roi_heads.mask_head.mask_fcn{k + 1}."
            )
        legacy[key] = value
    legacy["backbone.body.bn1.num_batches_tracked"] = torch.tensor(0)
    path = tmp_path / "legacy.pth"
    torch.save({"model": legacy}, path)
    loaded = MaskRCNN(path)
    for key, value in model.state_dict().items():
        assert torch.equal(loaded.state_dict()[key], value), key


def test_incompatible_checkpoint_names_file_and_keys(tmp_path: Path) -> None:
    state = _random().state_dict()
    del state["roi_heads.box_head.fc6.bias"]
    state["roi_heads.mask_predictor.mask_fcn_logits.weight"] = torch.zeros(81, 256, 1, 1)
    path = tmp_path / "bad.pth"
    torch.save(state, path)
    with pytest.raises(CheckpointError) as err:
        MaskRCNN(path)
    message = str(err.value)
    assert str(path) in message
    assert "roi_heads.box_head.fc6.bias" in message
    assert "mask_fcn_logits.weight (81, 256, 1, 1) != (91, 256, 1, 1)" in message


def test_detectron2_key_names() -> None:
    pairs = {
        "backbone.bottom_up.stem.conv1.weight": "backbone.body.conv1.weight",
        "backbone.bottom_up.stem.conv1.norm.running_mean": "backbone.body.bn1.running_mean",
        "backbone.bottom_up.res2.0.conv1.weight": "backbone.body.layer1.0.conv1.weight",
        "backbone.bottom_up.res2.0.conv1.norm.weight": "backbone.body.layer1.0.bn1.weight",
        "backbone.bottom_up.res4.5.conv3.norm.running_var": (
            "backbone.body.layer3.5.bn3.running_var"
        ),
        "backbone.bottom_up.res5.0.shortcut.weight": "backbone.body.layer4.0.downsample.0.weight",
        "backbone.bottom_up.res3.0.shortcut.norm.bias": "backbone.body.layer2.0.downsample.1.bias",
        "backbone.fpn_lateral2.weight": "backbone.fpn.inner_blocks.0.0.weight",
        "backbone.fpn_lateral5.bias": "backbone.fpn.inner_blocks.3.0.bias",
        "backbone.fpn_output3.weight": "backbone.fpn.layer_blocks.1.0.weight",
        "proposal_generator.rpn_head.conv.weight": "rpn.head.conv.0.0.weight",
        "proposal_generator.rpn_head.objectness_logits.bias": "rpn.head.cls_logits.bias",
        "proposal_generator.rpn_head.anchor_deltas.weight": "rpn.head.bbox_pred.weight",
        "roi_heads.box_head.fc1.weight": "roi_heads.box_head.fc6.weight",
        "roi_heads.box_head.fc2.bias": "roi_heads.box_head.fc7.bias",
        "roi_heads.box_predictor.cls_score.weight": "roi_heads.box_predictor.cls_score.weight",
        "roi_heads.box_predictor.bbox_pred.bias": "roi_heads.box_predictor.bbox_pred.bias",
        "roi_heads.mask_head.mask_fcn1.weight": "roi_heads.mask_head.0.0.weight",
        "roi_heads.mask_head.mask_fcn4.bias": "roi_heads.mask_head.3.0.bias",
        "roi_heads.mask_head.deconv.weight": "roi_heads.mask_predictor.conv5_mask.weight",
        "roi_heads.mask_head.predictor.bias": "roi_heads.mask_predictor.mask_fcn_logits.bias",
    }
    for d2, tv in pairs.items():
        assert detectron2_to_torchvision_key(d2) == tv, d2
        assert torchvision_to_detectron2_key(tv) == d2, tv
    for dropped in (
        "pixel_mean",
        "pixel_std",
        "proposal_generator.anchor_generator.cell_anchors.0",
        "backbone.bottom_up.res2.0.conv1.norm.num_batches_tracked",
    ):
        assert detectron2_to_torchvision_key(dropped) is None
    assert detectron2_to_torchvision_key("roi_heads.keypoint_head.x") == "roi_heads.keypoint_head.x"


def _detectron2_model(seed: int = 5) -> MaskRCNN:
    model = _random(
        seed=seed,
        checkpoint_format="detectron2",
        score_threshold=0.0,
        max_detections=4,
        proposals=20,
    )
    with torch.no_grad():  # rows detectron2 cannot represent: what the mapping writes there
        heads = model.roi_heads
        for coco_id in [0, *UNUSED_IDS]:
            heads.box_predictor.bbox_pred.weight[4 * coco_id : 4 * coco_id + 4] = 0
            heads.box_predictor.bbox_pred.bias[4 * coco_id : 4 * coco_id + 4] = 0
            heads.mask_predictor.mask_fcn_logits.weight[coco_id] = 0
            heads.mask_predictor.mask_fcn_logits.bias[coco_id] = 0
        for coco_id in UNUSED_IDS:
            heads.box_predictor.cls_score.weight[coco_id] = 0
            heads.box_predictor.cls_score.bias[coco_id] = UNUSED_CLASS_LOGIT
        # random scores are near-uniform; favour a few classes so that detections differ
        heads.box_predictor.cls_score.bias[[1, 3, 8]] += torch.tensor([3.0, 4.0, 3.5])
    return model


def test_detectron2_checkpoint_maps_every_key_and_gives_identical_outputs(
    tmp_path: Path,
) -> None:
    model = _detectron2_model()
    tv_state = model.state_dict()
    d2_state = torchvision_to_detectron2(tv_state)
    assert len(d2_state) == len(tv_state)  # every key covered, one to one
    assert all(k.startswith(("backbone.", "proposal_generator.", "roi_heads.")) for k in d2_state)
    assert tuple(d2_state["roi_heads.box_predictor.cls_score.weight"].shape) == (81, 1024)
    assert tuple(d2_state["roi_heads.box_predictor.bbox_pred.weight"].shape) == (320, 1024)
    assert tuple(d2_state["roi_heads.mask_head.predictor.weight"].shape) == (80, 256, 1, 1)
    # class order: contiguous class 2 is COCO id 3 (car); background last
    assert torch.equal(
        d2_state["roi_heads.box_predictor.cls_score.bias"][2],
        tv_state["roi_heads.box_predictor.cls_score.bias"][3],
    )
    assert torch.equal(
        d2_state["roi_heads.box_predictor.cls_score.bias"][80],
        tv_state["roi_heads.box_predictor.cls_score.bias"][0],
    )
    assert torch.equal(  # contiguous 79 = COCO id 90 (toothbrush)
        d2_state["roi_heads.box_predictor.bbox_pred.weight"][316:320],
        tv_state["roi_heads.box_predictor.bbox_pred.weight"][360:364],
    )
    d2_state["pixel_mean"] = torch.tensor([103.530, 116.280, 123.675]).reshape(3, 1, 1)
    d2_state["pixel_std"] = torch.ones(3, 1, 1)
    d2_state["proposal_generator.anchor_generator.cell_anchors.0"] = torch.zeros(3, 4)
    path = tmp_path / "model_final.pth"
    torch.save({"model": d2_state, "iteration": 270000}, path)
    loaded = MaskRCNN(path, score_threshold=0.0, max_detections=4, proposals=20)
    assert loaded.checkpoint_format == "detectron2"
    for key, value in tv_state.items():
        assert torch.equal(loaded.state_dict()[key], value), key
    assert loaded.backbone.body.layer2[0].conv1.stride == (2, 2)
    assert loaded.backbone.body.layer2[0].conv2.stride == (1, 1)
    image = _image(256, 96, seed=2)
    a, b = model.coco_outputs(image), loaded.coco_outputs(image)
    assert len(a["boxes"]) >= 1
    for key in ("boxes", "scores", "labels", "masks"):
        assert torch.equal(a[key], b[key]), key

    # the model zoo's .pkl: numpy arrays under "model"
    pkl = tmp_path / "model_final_f10217.pkl"
    with pkl.open("wb") as f:
        arrays = {k: v.numpy() for k, v in d2_state.items()}
        pickle.dump({"model": arrays, "__author__": "test"}, f)
    from_pkl = MaskRCNN(pkl, score_threshold=0.0, max_detections=4, proposals=20)
    c = from_pkl.coco_outputs(image)
    for key in ("boxes", "scores", "labels", "masks"):
        assert torch.equal(a[key], c[key]), key

    # forcing the wrong format names the offending keys instead of loading
    with pytest.raises(CheckpointError, match="unexpected keys: backbone.bottom_up"):
        MaskRCNN(path, checkpoint_format="torchvision")
    with pytest.raises(CheckpointError, match="no detectron2 keys"):
        model.save(tmp_path / "tv.pth")
        MaskRCNN(tmp_path / "tv.pth", checkpoint_format="detectron2")


def test_detectron2_stem_sees_bgr_0_255_minus_mean(tmp_path: Path) -> None:
    model = _detectron2_model(seed=7)
    d2_state = torchvision_to_detectron2(model.state_dict())
    path = tmp_path / "d2.pth"
    torch.save(d2_state, path)
    loaded = MaskRCNN(path)
    image = _image(64, 32, seed=4)
    rgb = torch.from_numpy(image).permute(2, 0, 1).float()
    # what detectron2 computes: BGR 0-255 minus its BGR pixel mean, std 1
    bgr = rgb.flip(0) - torch.tensor([103.530, 116.280, 123.675])[:, None, None]
    expected = torch.nn.functional.conv2d(
        bgr[None], d2_state["backbone.bottom_up.stem.conv1.weight"], stride=2, padding=3
    )
    with torch.inference_mode():
        normalised = loaded.transform.normalize(rgb / 255.0)
        got = loaded.backbone.body.conv1(normalised[None])
    torch.testing.assert_close(got, expected, rtol=1e-4, atol=1e-3)


def test_detectron2_pickle_refuses_code(tmp_path: Path) -> None:
    path = tmp_path / "evil.pkl"

    class Evil:
        def __reduce__(self) -> tuple[object, tuple[str]]:
            return (print, ("pwned",))

    with path.open("wb") as f:
        pickle.dump({"model": Evil()}, f)
    with pytest.raises(CheckpointError, match="refusing"):
        MaskRCNN(path)


def test_coco_class_orders() -> None:
    assert len(COCO_CATEGORY_IDS) == 80 and len(set(COCO_CATEGORY_IDS)) == 80
    assert COCO_CATEGORY_IDS[:8] == (1, 2, 3, 4, 5, 6, 7, 8)  # person .. truck
    assert COCO_CATEGORY_IDS[-1] == 90
    assert UNUSED_IDS == [12, 26, 29, 30, 45, 66, 68, 69, 71, 83]


def test_coco_to_kitti_classes_and_cyclists() -> None:
    boxes = np.array(
        [
            [10, 10, 50, 40],  # 0 car
            [100, 10, 180, 60],  # 1 truck
            [200, 10, 300, 80],  # 2 bus
            [400, 0, 430, 60],  # 3 person riding bicycle 4
            [395, 35, 445, 75],  # 4 bicycle
            [600, 0, 630, 60],  # 5 person beside (not above) a bicycle 6
            [631, 0, 680, 70],  # 6 bicycle, no rider overlap
            [700, 0, 720, 50],  # 7 dog
            [800, 0, 830, 60],  # 8 person, nothing near
        ],
        dtype=np.float64,
    )
    scores = np.array([0.99, 0.8, 0.7, 0.95, 0.9, 0.85, 0.9, 0.99, 0.6])
    coco = np.array([3, 8, 6, 1, 2, 1, 2, 18, 1])
    masks = np.zeros((9, 100, 900), dtype=bool)
    for k, (x1, y1, x2, y2) in enumerate(boxes.astype(int)):
        masks[k, y1:y2, x1:x2] = True
    out_boxes, out_scores, labels, out_masks = coco_to_kitti(boxes, scores, coco, masks)
    cid = CLASS_IDS
    np.testing.assert_array_equal(out_scores, [0.99, 0.95, 0.85, 0.8, 0.7, 0.6])
    np.testing.assert_array_equal(
        labels,
        [
            cid["Car"],
            cid["Cyclist"],
            cid["Pedestrian"],
            cid["Truck"],
            cid["Truck"],
            cid["Pedestrian"],
        ],
    )
    np.testing.assert_array_equal(out_boxes[1], [395, 0, 445, 75])  # union of rider and bike
    assert out_masks[1].sum() == (masks[3] | masks[4]).sum()
    np.testing.assert_array_equal(out_boxes[2], boxes[5])
    assert out_masks.shape == (6, 100, 900)


def test_match_riders_is_one_to_one_by_overlap() -> None:
    persons = np.array([[0, 0, 20, 50], [2, 5, 22, 50], [100, 0, 120, 50]], dtype=float)
    bikes = np.array([[0, 30, 24, 60]], dtype=float)
    # person 0 overlaps 20x20 of the 24x30 bike (0.556 of the bike); person 1 20x20 (0.556)
    # tie -> lower index; person 2 nowhere near
    assert match_riders(persons, bikes) == [(0, 0)]
    # a person below the bike (centre lower) is not its rider
    assert match_riders(np.array([[0, 40, 20, 90]], float), bikes) == []
    assert match_riders(np.zeros((0, 4)), bikes) == []
    # overlap 60 / 360 = 0.17 of the smaller box: below the default 0.3, above 0.1
    small = np.array([[0, 0, 10, 36]], dtype=float)  # 10x6 inside the bike over 10x36 person
    assert match_riders(small, bikes) == []
    assert match_riders(small, bikes, min_overlap=0.1) == [(0, 0)]
