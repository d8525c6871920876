"""Every source layout and every detection format, written from one small synthetic sequence.

The sequence's images, camera and labels are laid out as a KITTI raw drive, a KITTI tracking
root, a plain image folder and an mp4 file; its labels are written as detections in each
format the precomputed front-end reads, its instance maps as masks (KITTI-MOTS PNGs and COCO
RLE). KITTI's files locate boxes in camera 0: the writers move the labels there with the
stereo offset ``T_X`` (camera 2 sits ``T_X`` metres along camera 0's x), so that reading them
back into camera 2 must give the sequence's labels.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from motslam.data import (
    Calib,
    Sequence,
    TrackingLabels,
    write_calib,
    write_tracking_labels,
)
from motslam.frontends.oracle import tracked_labels

#: Camera 2's offset from camera 0 along x in KITTI's calib (``t_2 = K^-1 P2[:, 3]``), m.
T_X = 0.06
#: Score written for every detection.
SCORE = 0.95


@dataclass
class Sources:
    """Paths of one sequence in every layout, and its detections in every format."""

    sequence: Path
    kitti_raw: Path
    kitti_tracking: Path
    images: Path
    video: Path
    intrinsics: str
    tracking_file: Path
    object_folder: Path
    replay_folder: Path
    mots_masks: Path
    coco_masks: Path


def _calib(seq: Sequence) -> Calib:
    K = seq.K
    P0 = np.hstack([K, np.zeros((3, 1))])
    P2 = np.hstack([K, (K @ np.array([T_X, 0.0, 0.0]))[:, None]])
    rigid = np.hstack([np.eye(3), np.zeros((3, 1))])
    return Calib(
        P2=P2, P0=P0, P1=P0.copy(), P3=P0.copy(), R0_rect=np.eye(3),
        Tr_velo_to_cam=rigid, Tr_imu_to_velo=rigid.copy(),
    )  # fmt: skip


def labels_in_camera0(labels: TrackingLabels) -> TrackingLabels:
    """Labels moved from camera 2 into KITTI's camera 0 (``x_cam0 = x_cam2 - t_2``)."""
    out = labels.select(np.arange(len(labels)))
    out.location[:, 0] -= T_X
    return out


def _row(values: np.ndarray) -> str:
    return " ".join(f"{v:.12e}" for v in np.ravel(values))


def _oxts(n: int) -> list[str]:
    """Packets of a drive east at about 1 m per frame (lat, lon, alt; the rest zero)."""
    lines = []
    for i in range(n):
        packet = np.zeros(30)
        packet[:3] = (49.0, 8.4 + i * 1.4e-5, 112.0)
        lines.append(_row(packet))
    return lines


def write_kitti_raw(seq: Sequence, calib: Calib, root: Path) -> Path:
    date = root / "2011_09_26"
    drive = date / "2011_09_26_drive_0001_sync"
    (drive / "image_02" / "data").mkdir(parents=True)
    (drive / "oxts" / "data").mkdir(parents=True)
    for i in range(len(seq)):
        shutil.copy(
            seq.root / "image_02" / seq.frame_name(i), drive / "image_02" / "data" / f"{i:010d}.png"
        )
    for i, line in enumerate(_oxts(len(seq))):
        (drive / "oxts" / "data" / f"{i:010d}.txt").write_text(line + "\n")
    stamps = [f"2011-09-26 13:02:25.{i * 100000000:09d}" for i in range(len(seq))]
    (drive / "image_02" / "timestamps.txt").write_text("\n".join(stamps) + "\n")
    lines = []
    for cam in range(4):
        P = calib.projection(cam)
        lines += [f"R_rect_0{cam}: {_row(np.eye(3))}", f"P_rect_0{cam}: {_row(P)}"]
    (date / "calib_cam_to_cam.txt").write_text("\n".join(lines) + "\n")
    rigid = f"R: {_row(np.eye(3))}\nT: {_row(np.zeros(3))}\n"
    (date / "calib_velo_to_cam.txt").write_text(rigid)
    (date / "calib_imu_to_velo.txt").write_text(rigid)
    return drive


def write_kitti_tracking(seq: Sequence, calib: Calib, root: Path) -> Path:
    split = root / "training"
    for part in ("image_02/0003", "calib", "label_02", "oxts"):
        (split / part).mkdir(parents=True)
    for i in range(len(seq)):
        shutil.copy(
            seq.root / "image_02" / seq.frame_name(i), split / "image_02" / "0003" / f"{i:06d}.png"
        )
    write_calib(split / "calib" / "0003.txt", calib)
    assert seq.labels is not None
    write_tracking_labels(split / "label_02" / "0003.txt", labels_in_camera0(seq.labels))
    (split / "oxts" / "0003.txt").write_text("\n".join(_oxts(len(seq))) + "\n")
    return root


def write_video(seq: Sequence, path: Path, fps: int = 10) -> Path:
    """An H.264 mp4 of the sequence's frames (even sizes: 4:2:0)."""
    import av

    with av.open(str(path), "w") as container:
        stream = container.add_stream("libx264", rate=fps)
        stream.width, stream.height = seq.image_size
        stream.pix_fmt = "yuv420p"
        stream.options = {"crf": "10", "g": "2"}
        for i in range(len(seq)):
            frame = av.VideoFrame.from_ndarray(seq.image(i), format="rgb24")
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    return path


def detection_rows(seq: Sequence) -> TrackingLabels:
    """The sequence's tracked labels with score :data:`SCORE` (camera 2)."""
    rows = tracked_labels(seq.labels)
    rows = rows.select(np.arange(len(rows)))
    rows.score[:] = SCORE
    return rows


def write_tracking_file(seq: Sequence, path: Path) -> Path:
    write_tracking_labels(path, labels_in_camera0(detection_rows(seq)))
    return path


def write_object_folder(seq: Sequence, folder: Path) -> Path:
    rows = labels_in_camera0(detection_rows(seq))
    folder.mkdir(parents=True)
    for i in range(len(seq)):
        lines = []
        r = rows.for_frame(i)
        for k in range(len(r)):
            numbers = [r.truncated[k], r.occluded[k], r.alpha[k], *r.bbox[k], *r.dims[k],
                       *r.location[k], r.ry[k], r.score[k]]  # fmt: skip
            lines.append(" ".join([str(r.type[k]), *(repr(float(v)) for v in numbers)]))
        (folder / f"{i:06d}.txt").write_text("\n".join(lines) + ("\n" if lines else ""))
    return folder


def write_replay_folder(seq: Sequence, calib: Calib, folder: Path) -> Path:
    """A replay ``detections/`` folder: RRC-style 2D rows, PointRCNN-style 3D rows (camera 0),
    ``kitti_calib.txt``."""
    rows = detection_rows(seq)
    cars = rows.select(rows.type == "Car")
    (folder / "rrc").mkdir(parents=True)
    (folder / "pointrcnn").mkdir()
    (folder / "rrc" / "Car.txt").write_text(
        "".join(
            f"{f},{','.join(repr(float(v)) for v in b)},{SCORE}\n"
            for f, b in zip(cars.frame, cars.bbox, strict=True)
        )
    )
    cam0 = labels_in_camera0(cars)
    lines = []
    for k in range(len(cam0)):
        b, d, x = cam0.bbox[k], cam0.dims[k], cam0.location[k]
        numbers = [cam0.frame[k], 2, *b, 5.0, *d, *x, cam0.ry[k], cam0.alpha[k]]
        lines.append(
            ",".join(repr(float(v)) if j > 1 else str(int(v)) for j, v in enumerate(numbers))
        )
    (folder / "pointrcnn" / "Car.txt").write_text("\n".join(lines) + "\n")
    write_calib(folder / "kitti_calib.txt", calib)
    return folder


def write_mots_masks(seq: Sequence, folder: Path) -> Path:
    folder.mkdir(parents=True)
    for i in range(len(seq)):
        shutil.copy(seq.root / "instances" / seq.frame_name(i), folder / f"{i:06d}.png")
    return folder


def write_coco_masks(seq: Sequence, path: Path) -> Path:
    from pycocotools import mask as rle

    entries = []
    for i in range(len(seq)):
        ids = seq.instances(i)
        assert ids is not None
        for value in np.unique(ids):
            if value == 0 or value == 10000:
                continue
            code = rle.encode(np.asfortranarray((ids == value).astype(np.uint8)))
            code["counts"] = code["counts"].decode("ascii")
            entry = {"image_id": i, "category_id": int(value) // 1000, "segmentation": code}
            entries.append({**entry, "score": 1.0})
    path.write_text(json.dumps(entries))
    return path


def make_sources(seq_dir: Path, root: Path) -> Sources:
    seq = Sequence(seq_dir)
    calib = _calib(seq)
    images = root / "images"
    shutil.copytree(seq.root / "image_02", images)
    K = seq.K
    return Sources(
        sequence=seq_dir,
        kitti_raw=write_kitti_raw(seq, calib, root / "raw"),
        kitti_tracking=write_kitti_tracking(seq, calib, root / "tracking"),
        images=images,
        video=write_video(seq, root / "drive.mp4"),
        intrinsics=",".join(repr(float(v)) for v in (K[0, 0], K[1, 1], K[0, 2], K[1, 2])),
        tracking_file=write_tracking_file(seq, root / "dets_0003.txt"),
        object_folder=write_object_folder(seq, root / "object_dets"),
        replay_folder=write_replay_folder(seq, calib, root / "replay_dets"),
        mots_masks=write_mots_masks(seq, root / "mots"),
        coco_masks=write_coco_masks(seq, root / "masks.json"),
    )
