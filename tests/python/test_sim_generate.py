"""Generated sequences: layout, determinism, labels vs instance masks, object motion, density."""

from __future__ import annotations

import filecmp
from pathlib import Path

import numpy as np
import pytest

from motslam.data import Sequence, decode_instances, read_depth_png
from motslam.labels import CLASS_IDS, MOTS_IGNORE
from motslam.sim import SCENARIOS, generate, write_preview
from motslam.sim.pipeline import LABEL_RANGE_M

W, H = 320, 96
SYNTHETIC = [s for s in SCENARIOS if s != "replay"]


def _instances(seq: Sequence, i: int) -> np.ndarray:
    inst = seq.instances(i)
    assert inst is not None, f"{seq.root}: frame {i} has no instance map"
    return inst


@pytest.fixture(scope="module")
def sequences(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("sim")
    return {
        name: generate(name, root / name, frames=4, seed=3, width=W, height=H) for name in SYNTHETIC
    }


@pytest.mark.parametrize("name", SYNTHETIC)
def test_scenario_writes_the_sequence_layout(sequences: dict[str, Path], name: str) -> None:
    seq = Sequence(sequences[name])
    assert len(seq) == 4
    assert seq.image_size == (W, H)
    assert seq.times == pytest.approx([0.0, 0.1, 0.2, 0.3])
    poses = seq.poses
    assert poses is not None and poses.shape == (4, 4, 4)
    assert poses[0] == pytest.approx(np.eye(4), abs=1e-12)
    K = seq.K
    assert K[0, 0] == pytest.approx(721.5377 * W / 1242)
    assert K[1, 1] == pytest.approx(721.5377 * H / 375)
    for i in range(4):
        assert seq.image(i).shape == (H, W, 3)
        depth = seq.depth(i)
        assert depth is not None and depth.shape == (H, W)
        assert 0.3 < float((depth > 0).mean()) <= 1.0
        inst = seq.instances(i)
        assert inst is not None and inst.shape == (H, W)
    # Speed about 10 m/s (7-13 typical per scenario), smooth: no jumps between frames.
    step = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    assert np.all((step > 0.4) & (step < 2.0))


def test_static_has_no_moving_object(sequences: dict[str, Path]) -> None:
    seq = Sequence(sequences["static"])
    labels = seq.labels
    poses = seq.poses
    assert labels is not None and poses is not None and len(labels) > 0
    for tid in np.unique(labels.track_id):
        rows = labels.select(labels.track_id == tid)
        world = np.array(
            [
                poses[f][:3, :3] @ loc + poses[f][:3, 3]
                for f, loc in zip(rows.frame, rows.location, strict=True)
            ]
        )
        assert np.ptp(world, axis=0).max() < 1e-6


def test_urban_has_oncoming_traffic_and_people(sequences: dict[str, Path]) -> None:
    labels = Sequence(sequences["urban"]).labels
    assert labels is not None
    assert {"Pedestrian", "Car"} <= set(labels.type.tolist())
    # Oncoming cars face the camera: ry about +pi/2.
    cars = labels.select(labels.type == "Car")
    assert np.any(np.abs(cars.ry - np.pi / 2) < 0.3)


def test_labels_agree_with_instance_masks(sequences: dict[str, Path]) -> None:
    """Every label has pixels inside its 2D box, every instance pixel belongs to a label."""
    for name in ("urban", "parked", "dense"):
        seq = Sequence(sequences[name])
        labels = seq.labels
        assert labels is not None
        for i in range(len(seq)):
            inst = _instances(seq, i)
            classes, ids = decode_instances(inst)
            rows = labels.for_frame(i)
            ignore = classes == MOTS_IGNORE // 1000
            seen = {(MOTS_IGNORE // 1000, 0)} if ignore.any() else set()
            for k in range(len(rows)):
                if rows.type[k] == "DontCare":  # an object beyond the labelling range
                    x1, y1, x2, y2 = rows.bbox[k].astype(int)
                    assert ignore[max(y1, 0) : y2 + 1, max(x1, 0) : x2 + 1].any()
                    continue
                tid = int(rows.track_id[k])
                cid = CLASS_IDS[str(rows.type[k])]
                mask = (classes == cid) & (ids == tid)
                assert mask.any(), f"{name} frame {i} track {tid}: label without pixels"
                vs, us = np.nonzero(mask)
                x1, y1, x2, y2 = rows.bbox[k]
                assert us.min() >= x1 - 1 and us.max() <= x2 + 1
                assert vs.min() >= y1 - 1 and vs.max() <= y2 + 1
                assert 0.0 <= rows.truncated[k] <= 1.0
                assert rows.occluded[k] in (0, 1, 2)
                seen.add((cid, tid))
            obj = inst > 0
            present = {(int(c), int(t)) for c, t in zip(classes[obj], ids[obj], strict=True)}
            assert present == seen


def test_objects_beyond_the_labelling_range_are_dontcare(sequences: dict[str, Path]) -> None:
    """KITTI labels what its scanner reached: farther objects are DontCare regions."""
    far = 0
    for name in ("urban", "parked", "highway"):
        labels = Sequence(sequences[name]).labels
        assert labels is not None
        dc = labels.type == "DontCare"
        far += int(dc.sum())
        assert np.all(labels.track_id[dc] == -1)
        loc = np.asarray(labels.location)[~dc]
        assert np.all(np.hypot(loc[:, 0], loc[:, 2]) <= LABEL_RANGE_M)
        assert np.hypot(loc[:, 0], loc[:, 2]).max() > 0.5 * LABEL_RANGE_M
    assert far > 0


def test_depth_png_matches_label_depth(sequences: dict[str, Path]) -> None:
    """Depth inside an unoccluded object's mask lies between its box's nearest and farthest z."""
    seq = Sequence(sequences["dense"])
    labels = seq.labels
    assert labels is not None
    rows = labels.for_frame(0)
    depth = read_depth_png(Path(seq.root) / "depth" / "000000.png")
    classes, ids = decode_instances(_instances(seq, 0))
    checked = 0
    for k in range(len(rows)):
        mask = (ids == rows.track_id[k]) & (classes == CLASS_IDS[str(rows.type[k])])
        z, width, length = rows.boxes3d[k][[2, 4, 5]]
        r = 0.5 * np.hypot(width, length)
        d = depth[mask]
        assert d.min() >= z - r - 0.01 and d.max() <= z + r + 0.01
        checked += 1
    assert checked > 0


def test_same_seed_gives_identical_files(tmp_path: Path) -> None:
    a = generate("urban", tmp_path / "a", frames=2, seed=11, width=160, height=48)
    b = generate("urban", tmp_path / "b", frames=2, seed=11, width=160, height=48)
    c = generate("urban", tmp_path / "c", frames=2, seed=12, width=160, height=48)
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert len(files) == 2 * 3 + 4
    for rel in files:
        assert filecmp.cmp(a / rel, b / rel, shallow=False), rel
    assert not filecmp.cmp(a / "image_02/000000.png", c / "image_02/000000.png", shallow=False)


def test_texture_moves_with_objects_in_a_sequence(tmp_path: Path) -> None:
    """KLT flow of features on movers equals the flow predicted from depth and object motion."""
    import cv2

    root = generate("dense", tmp_path / "d", frames=2, seed=0, width=640, height=192)
    seq = Sequence(root)
    labels, poses, K = seq.labels, seq.poses, seq.K
    assert labels is not None and poses is not None
    g0 = cv2.cvtColor(seq.image(0), cv2.COLOR_RGB2GRAY)
    g1 = cv2.cvtColor(seq.image(1), cv2.COLOR_RGB2GRAY)
    depth = seq.depth(0)
    assert depth is not None
    _, ids0 = decode_instances(_instances(seq, 0))
    inst0 = _instances(seq, 0)
    errors = []
    from motslam import _core

    for tid in np.unique(labels.for_frame(0).track_id):
        r0 = labels.select((labels.frame == 0) & (labels.track_id == tid))
        r1 = labels.select((labels.frame == 1) & (labels.track_id == tid))
        if len(r1) == 0:
            continue
        mask = ((ids0 == tid) & (inst0 > 0)).astype(np.uint8)
        mask = cv2.erode(mask, np.ones((7, 7), np.uint8))
        pts = cv2.goodFeaturesToTrack(g0, 100, 0.01, 4, mask=mask)
        if pts is None:
            continue
        T0, _ = _core.box3d_to_pose(r0.boxes3d)
        T1, _ = _core.box3d_to_pose(r1.boxes3d)
        T_c1_c0 = T1[0] @ np.linalg.inv(T0[0])  # object motion seen from the camera
        uv = pts[:, 0].astype(np.float64)
        d = depth[uv[:, 1].round().astype(int), uv[:, 0].round().astype(int)]
        p0 = np.linalg.inv(K) @ np.vstack([uv.T, np.ones(len(uv))]) * d
        p1 = T_c1_c0[:3, :3] @ p0 + T_c1_c0[:3, 3:4]
        pred = (K @ p1)[:2] / (K @ p1)[2]
        moved, status, _ = cv2.calcOpticalFlowPyrLK(g0, g1, pts, None, winSize=(15, 15))  # type: ignore[call-overload]
        ok = status[:, 0] == 1
        errors.append(np.linalg.norm(moved[ok, 0] - pred.T[ok], axis=1))
    err = np.concatenate(errors)
    assert len(err) > 50
    # Depth PNGs are quantised to 1/256 m and KLT is approximate: a pixel at the median.
    assert np.median(err) < 0.5


def test_dense_movers_cover_forty_percent(tmp_path: Path) -> None:
    root = generate("dense", tmp_path / "dense", frames=30, seed=0, width=160, height=48)
    seq = Sequence(root)
    cover = np.array([float((_instances(seq, i) > 0).mean()) for i in range(len(seq))])
    assert np.mean(cover >= 0.4) >= 0.8
    assert np.median(cover) >= 0.45


def test_preview_sheets(sequences: dict[str, Path], tmp_path: Path) -> None:
    from PIL import Image

    paths = write_preview(sequences["urban"], tmp_path / "prev")
    assert [p.name for p in paths] == [
        "preview_image.png",
        "preview_depth.png",
        "preview_instances.png",
        "preview_labels.png",
    ]
    for p in paths:
        im = np.asarray(Image.open(p))
        assert im.shape[1] == W and im.shape[0] >= 4 * H
        assert im.std() > 5


def test_bad_arguments_raise() -> None:
    with pytest.raises(ValueError, match="scenario"):
        generate("nowhere", "/tmp/x")
    with pytest.raises(ValueError, match="frames"):
        generate("static", "/tmp/x", frames=0)
    with pytest.raises(ValueError, match="kitti_root"):
        generate("replay", "/tmp/x")


def test_orb_finds_many_well_spread_corners_at_kitti_size(tmp_path: Path) -> None:
    import cv2

    root = generate("urban", tmp_path / "full", frames=1, seed=0)
    img = Sequence(root).image(0)
    gray = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    kps = cv2.ORB_create(nfeatures=2000).detect(gray, None)  # type: ignore[attr-defined]
    assert len(kps) >= 1500
    cells = {(int(k.pt[0] * 8 / img.shape[1]), int(k.pt[1] * 4 / img.shape[0])) for k in kps}
    assert len(cells) / 32 >= 0.6
