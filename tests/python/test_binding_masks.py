"""The binding's conversion of (N, H, W) bool masks into the engine's instance map: the same
steps as the equivalent (H, W) integer map, on an image whose pixel count is not a multiple of
the 8-byte words the conversion reads, down to the last pixel."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from motslam import _core
from motslam.data import Sequence
from motslam.frontends import OracleFrontend
from motslam.sim import generate

WIDTH, HEIGHT = 622, 187  # 116314 pixels: 2 left after the last whole 8-byte word


@pytest.fixture(scope="module")
def seq(tmp_path_factory: pytest.TempPathFactory) -> Sequence:
    root = tmp_path_factory.mktemp("urban_masks")
    return Sequence(generate("urban", root, frames=8, seed=3, width=WIDTH, height=HEIGHT))


def instance_map(masks: npt.NDArray[np.bool_]) -> npt.NDArray[np.int32]:
    """k + 1 where mask k is set; an earlier (higher-score) detection keeps a shared pixel."""
    out = np.zeros(masks.shape[1:], dtype=np.int32)
    for k in range(masks.shape[0] - 1, -1, -1):
        out[masks[k]] = k + 1
    return out


def _run(seq: Sequence, as_map: bool) -> list[tuple]:
    system = _core.System(_core.Config(camera=seq.camera, mode="motslam"))
    frontend = OracleFrontend(seq)
    out = []
    for i in range(len(seq)):
        args = frontend[i].engine_arguments()
        if as_map:
            args["masks"] = instance_map(np.asarray(args["masks"]))
        r = system.step(**args)
        objects = tuple((o.track_id, o.score, *o.box, *o.T_wo.ravel()) for o in r.objects)
        out.append((r.T_wc.tobytes(), r.num_object_keypoints, objects))
    return out


def test_bool_masks_step_as_their_instance_map(seq: Sequence) -> None:
    frontend = OracleFrontend(seq)
    masks = [np.asarray(frontend[i].detections.masks) for i in range(len(seq))]
    assert all(m.ndim == 3 for m in masks) and sum(m.shape[0] for m in masks) >= 16
    # The masks overlap (dilated by the oracle's noise), so the priority rule is exercised.
    assert any((m.sum(axis=0) > 1).any() for m in masks)
    as_bool = _run(seq, as_map=False)
    assert as_bool == _run(seq, as_map=True)
    assert sum(keypoints for _, keypoints, _ in as_bool) > 100


def test_a_mask_pixel_in_the_last_partial_word_is_seen() -> None:
    camera = _core.PinholeCamera(500.0, 500.0, WIDTH / 2, HEIGHT / 2, WIDTH, HEIGHT)
    image = np.zeros((HEIGHT, WIDTH), np.uint8)
    masks = np.zeros((1, HEIGHT, WIDTH), bool)
    masks[0, -1, -1] = True  # the very last pixel, far outside the box
    args = dict(
        image=image,
        boxes=np.array([[10.0, 10.0, 60.0, 50.0]]),
        scores=np.array([0.95]),
        labels=np.array([1]),
    )
    with pytest.raises(ValueError, match="mask 0 to lie in its box .* got 1 of its 1 pixels"):
        _core.check_frame(camera, masks=masks, **args)
    masks[0, 20:30, 20:30] = True  # 100 inside, 1 outside: accepted
    _core.check_frame(camera, masks=masks, **args)
