"""Per-frame overlays: 2D boxes with ids, projected 3D boxes, keypoints coloured background /
foreground, written as PNGs and an animated GIF (Pillow)."""

from __future__ import annotations

import os
from collections.abc import Sequence as SequenceOf
from pathlib import Path

import numpy as np
import numpy.typing as npt
from PIL import Image, ImageDraw

from motslam._core import PinholeCamera, box3d_corners
from motslam.data import TrackingLabels
from motslam.frame import Detections
from motslam.labels import CLASS_NAMES

FloatArray = npt.NDArray[np.float64]
RGB = tuple[int, int, int]

#: Box edges as corner index pairs (devkit order: bottom 0-3, top 4-7).
BOX_EDGES = (
    (0, 1), (1, 2), (2, 3), (3, 0),
    (4, 5), (5, 6), (6, 7), (7, 4),
    (0, 4), (1, 5), (2, 6), (3, 7),
)  # fmt: skip
#: Near plane for drawing projected boxes, metres.
NEAR_Z = 0.1
BACKGROUND_COLOUR: RGB = (0, 255, 0)
FOREGROUND_COLOUR: RGB = (255, 0, 255)
DETECTION_COLOUR: RGB = (255, 255, 0)
GT_COLOUR: RGB = (255, 255, 255)


def id_colour(track_id: int) -> RGB:
    """A stable, saturated colour per track id."""
    rng = np.random.default_rng(int(track_id) * 7919 + 1)
    c = rng.integers(60, 256, 3)
    c[int(track_id) % 3] = 255
    return (int(c[0]), int(c[1]), int(c[2]))


def projected_box_edges(
    boxes3d: npt.ArrayLike, camera: PinholeCamera
) -> list[list[tuple[FloatArray, FloatArray]] | None]:
    """Per box, its 12 edges as pixel segments, or None for a box with a corner behind the
    near plane (or a NaN row)."""
    b = np.asarray(boxes3d, dtype=np.float64).reshape(-1, 7)
    out: list[list[tuple[FloatArray, FloatArray]] | None] = []
    if len(b) == 0:
        return out
    finite = np.all(np.isfinite(b), axis=1)
    corners = np.full((len(b), 8, 3), np.nan)
    if finite.any():
        corners[finite] = box3d_corners(b[finite])
    for k in range(len(b)):
        c = corners[k]
        if not finite[k] or np.any(c[:, 2] < NEAR_Z):
            out.append(None)
            continue
        uv = camera.project(c)
        out.append([(uv[i], uv[j]) for i, j in BOX_EDGES])
    return out


def _draw_box3d(
    draw: ImageDraw.ImageDraw, edges: list[tuple[FloatArray, FloatArray]], colour: RGB, width: int
) -> None:
    for a, b in edges:
        draw.line([float(a[0]), float(a[1]), float(b[0]), float(b[1])], fill=colour, width=width)
    # mark the front face (corners 0, 1, 5, 4: +x of the box, its heading) with an X
    uv0, uv1, uv4, uv5 = edges[0][0], edges[0][1], edges[4][0], edges[4][1]
    for a, b in ((uv0, uv5), (uv1, uv4)):
        draw.line([float(a[0]), float(a[1]), float(b[0]), float(b[1])], fill=colour, width=1)


def draw_overlay(
    image: npt.NDArray[np.uint8],
    camera: PinholeCamera,
    tracks: TrackingLabels | None = None,
    detections: Detections | None = None,
    gt: TrackingLabels | None = None,
    keypoints: npt.ArrayLike | None = None,
    keypoint_object_ids: npt.ArrayLike | None = None,
    text: str = "",
) -> npt.NDArray[np.uint8]:
    """The frame with its objects drawn on it, as (H, W, 3) uint8.

    Args:
        image: the frame, (H, W, 3) or (H, W) uint8.
        camera: projects the 3D boxes.
        tracks: the system's objects of this frame (2D box, track id, type, 3D box): boxes in
            a colour per id with ``id type``, 3D boxes projected in the same colour.
        detections: the front-end's detections (yellow, thin, ``class score``), drawn when
            given (with their 3D boxes when there are no tracks).
        gt: ground-truth objects of this frame (white, thin).
        keypoints: (K, 2) pixels; ``keypoint_object_ids`` (K,) (0 = background, else an
            object) colours them green (background) or magenta (foreground).
        text: a caption at the top left.
    """
    rgb = np.repeat(image[:, :, None], 3, axis=2) if image.ndim == 2 else image
    pil = Image.fromarray(np.ascontiguousarray(rgb))
    draw = ImageDraw.Draw(pil)
    if gt is not None:
        for k in range(len(gt)):
            if gt.type[k] == "DontCare":
                continue
            draw.rectangle([float(v) for v in gt.bbox[k]], outline=GT_COLOUR, width=1)
    if detections is not None and len(detections):
        edges3d = projected_box_edges(detections.boxes3d, camera) if tracks is None else []
        for k in range(len(detections)):
            box = [float(v) for v in detections.boxes[k]]
            draw.rectangle(box, outline=DETECTION_COLOUR, width=1)
            name = CLASS_NAMES.get(int(detections.labels[k]), str(int(detections.labels[k])))
            draw.text(
                (box[0] + 2, box[3] + 1),
                f"{name} {float(detections.scores[k]):.2f}",
                fill=DETECTION_COLOUR,
            )
            if k < len(edges3d) and edges3d[k] is not None:
                _draw_box3d(draw, edges3d[k], DETECTION_COLOUR, 1)  # type: ignore[arg-type]
    if tracks is not None and len(tracks):
        edges3d = projected_box_edges(tracks.boxes3d, camera)
        for row in np.flatnonzero(~tracks.has_box3d):
            edges3d[int(row)] = None
        for k in range(len(tracks)):
            tid = int(tracks.track_id[k])
            col = id_colour(tid)
            box = [float(v) for v in tracks.bbox[k]]
            if np.all(np.isfinite(box)):
                draw.rectangle(box, outline=col, width=2)
                draw.text((box[0] + 2, max(0.0, box[1] - 11)), f"{tid} {tracks.type[k]}", fill=col)
            if edges3d[k] is not None:
                _draw_box3d(draw, edges3d[k], col, 2)  # type: ignore[arg-type]
    if keypoints is not None:
        uv = np.asarray(keypoints, dtype=np.float64).reshape(-1, 2)
        ids = (
            np.zeros(len(uv), np.int64)
            if keypoint_object_ids is None
            else np.asarray(keypoint_object_ids).reshape(-1)
        )
        for (u, v), oid in zip(uv, ids, strict=True):
            col = BACKGROUND_COLOUR if oid == 0 else FOREGROUND_COLOUR
            draw.ellipse([u - 1.5, v - 1.5, u + 1.5, v + 1.5], outline=col)
    if text:
        draw.rectangle([0, 0, 7 * len(text) + 8, 14], fill=(0, 0, 0))
        draw.text((4, 2), text, fill=(255, 255, 0))
    return np.asarray(pil)


def write_gif(
    frames: SequenceOf[str | os.PathLike[str]] | SequenceOf[npt.NDArray[np.uint8]],
    out_path: str | os.PathLike[str],
    fps: float = 10.0,
    max_width: int = 800,
) -> Path:
    """An animated GIF of PNG paths or uint8 images, scaled down to ``max_width`` pixels."""
    if len(frames) == 0:
        raise ValueError("frames: expected at least one image")
    images: list[Image.Image] = []
    for f in frames:
        im = (
            Image.open(f).convert("RGB")
            if isinstance(f, (str, os.PathLike))
            else (Image.fromarray(np.ascontiguousarray(f)).convert("RGB"))
        )
        if im.width > max_width:
            im = im.resize((max_width, round(im.height * max_width / im.width)))
        images.append(im.quantize(colors=255, method=Image.Quantize.MEDIANCUT))
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(
        out,
        save_all=True,
        append_images=images[1:],
        loop=0,
        duration=max(20, round(1000.0 / fps)),
        optimize=False,
    )
    return out
