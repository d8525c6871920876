"""``generate``: script a scenario, render every frame, label it and write the sequence."""

from __future__ import annotations

import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from motslam.data import TrackingLabels, encode_instances
from motslam.labels import CLASS_IDS, MOTS_IGNORE
from motslam.sim import textures
from motslam.sim.annotate import label_object
from motslam.sim.objects import Track, object_mesh, object_texture
from motslam.sim.renderer import Drawable, DrawCall, RenderedFrame, Renderer
from motslam.sim.scenarios import DEFAULT_FRAMES, SCENARIOS, SceneScript, frame_times, script
from motslam.sim.world import build_street, material_textures
from motslam.sim.writer import SequenceWriter

Array = npt.NDArray[np.float64]

#: KITTI tracking P2 intrinsics at the native 1242x375 size.
KITTI_SIZE = (1242, 375)
KITTI_K = np.array([[721.5377, 0.0, 609.5593], [0.0, 721.5377, 172.854], [0.0, 0.0, 1.0]])
#: Strength of the detail texture on objects.
DETAIL_GAIN = 0.6
#: KITTI labels what its laser scanner reached (its devkit: DontCare marks objects too far away
#: to be labelled); 99.9 % of the labelled objects of tracking 0000-0010 lie within 82 m. A
#: synthetic object farther than this (ground distance, m) is written as a DontCare region.
LABEL_RANGE_M = 80.0


def scale_intrinsics(K: Array, size: tuple[int, int], width: int, height: int) -> Array:
    """``K`` of an image of ``size`` (w, h) rescaled to ``width`` x ``height`` pixels.

    Pixel centres sit at integers, so a principal point scales as ``(c + 0.5) s - 0.5``.
    """
    sx, sy = width / size[0], height / size[1]
    out = np.array(K, dtype=np.float64)
    out[0, 0] *= sx
    out[0, 1] *= sx
    out[1, 1] *= sy
    out[0, 2] = (K[0, 2] + 0.5) * sx - 0.5
    out[1, 2] = (K[1, 2] + 0.5) * sy - 0.5
    return out


@dataclass
class FrameResult:
    """One rendered frame with its labels and per-object visible pixel counts."""

    render: RenderedFrame
    instances: npt.NDArray[np.uint16]
    labels: TrackingLabels


class SceneRenderer:
    """A scene script uploaded to a renderer: renders and labels frame by frame."""

    def __init__(
        self,
        scene: SceneScript,
        K: Array,
        width: int,
        height: int,
        label_range: float | None = LABEL_RANGE_M,
    ) -> None:
        self.scene = scene
        self.label_range = label_range
        self.K = K
        self.width = width
        self.height = height
        self.renderer = Renderer(K, width, height)
        rng = np.random.default_rng(scene.world_seed)
        tex = material_textures(rng)
        meshes = build_street(scene.path, scene.layout, rng)
        self.static: list[DrawCall] = []
        for name in sorted(meshes):
            drawable = self.renderer.upload(meshes[name], self.renderer.texture(tex[name]))
            self.static.append(DrawCall(drawable, np.eye(4), 0))
        self._detail = self.renderer.texture(textures.detail(rng))
        self._objects: dict[int, Drawable] = {}
        # Half-angles of the view frustum (tangents), for culling objects out of view.
        self._tan_x = max(K[0, 2] + 0.5, width - 0.5 - K[0, 2]) / K[0, 0]
        self._tan_y = max(K[1, 2] + 0.5, height - 0.5 - K[1, 2]) / K[1, 1]

    def _drawable(self, k: int) -> Drawable:
        """The uploaded cuboid of track ``k``, made on first use."""
        if k not in self._objects:
            track = self.scene.tracks[k]
            texture = self.renderer.texture(object_texture(track.kind, track.texture_seed), False)
            mesh = object_mesh(track.kind, track.dims, track.texture_seed)
            self._objects[k] = self.renderer.upload(mesh, texture, self._detail, DETAIL_GAIN)
        return self._objects[k]

    def _in_view(self, centre_c: Array, radius: float) -> bool:
        x, y, z = centre_c
        if z < -radius or z > self.renderer.far + radius:
            return False
        slack_x = radius * np.sqrt(1.0 + self._tan_x**2)
        slack_y = radius * np.sqrt(1.0 + self._tan_y**2)
        return abs(x) <= z * self._tan_x + slack_x and abs(y) <= z * self._tan_y + slack_y

    def frame(self, i: int) -> FrameResult:
        """Render and label frame ``i``."""
        T_wc = self.scene.T_wc[i]
        T_cw = np.linalg.inv(T_wc)
        calls = list(self.static)
        active: list[tuple[int, Track, DrawCall]] = []
        for k, track in enumerate(self.scene.tracks):
            if not track.present[i]:
                continue
            centre_c = T_cw[:3, :3] @ track.T_wo[i][:3, 3] + T_cw[:3, 3]
            if not self._in_view(centre_c, float(np.linalg.norm(track.dims)) / 2):
                continue
            call = DrawCall(self._drawable(k), track.T_wo[i], k + 1)
            calls.append(call)
            active.append((k, track, call))
        render = self.renderer.render(T_cw, calls)
        counts = np.bincount(render.ids.ravel(), minlength=len(self.scene.tracks) + 1)
        class_map = np.zeros(len(self.scene.tracks) + 1, dtype=np.int64)
        inst_map = np.zeros(len(self.scene.tracks) + 1, dtype=np.int64)
        rows: list[dict[str, object]] = []
        for k, track, call in active:
            visible = int(counts[k + 1])
            cid = CLASS_IDS.get(track.kind)
            T_co = T_cw @ track.T_wo[i]
            far = self.label_range is not None and (
                float(np.hypot(T_co[0, 3], T_co[2, 3])) > self.label_range
            )
            if cid is None or far:  # KITTI-MOTS: an unlabelled object is an ignore region
                class_map[k + 1], inst_map[k + 1] = MOTS_IGNORE // 1000, 0
            else:
                class_map[k + 1], inst_map[k + 1] = cid, track.track_id
            if visible == 0:
                continue
            alone = self.renderer.count_alone(T_cw, call)
            label = label_object(T_co, track.dims, self.K, self.width, self.height, visible, alone)
            if label is None:
                continue
            if far:
                rows.append(_dontcare(label.bbox))
                continue
            rows.append(
                {
                    "track_id": track.track_id,
                    "type": track.kind,
                    "truncated": label.truncated,
                    "occluded": label.occluded,
                    "alpha": label.alpha,
                    "bbox": label.bbox,
                    "dims": label.box3d[3:6],
                    "location": label.box3d[0:3],
                    "ry": label.box3d[6],
                }
            )
        instances = encode_instances(class_map[render.ids], inst_map[render.ids])
        labels = _labels(i, rows)
        return FrameResult(render=render, instances=instances, labels=labels)

    def release(self) -> None:
        """Free the renderer."""
        self.renderer.release()


def _dontcare(bbox: Array) -> dict[str, object]:
    """A KITTI DontCare row over ``bbox``: no track, no 3D box."""
    return {
        "track_id": -1,
        "type": "DontCare",
        "truncated": -1.0,
        "occluded": -1,
        "alpha": -10.0,
        "bbox": bbox,
        "dims": np.full(3, -1.0),
        "location": np.full(3, -1000.0),
        "ry": -10.0,
    }


def _labels(frame: int, rows: list[dict[str, object]]) -> TrackingLabels:
    if not rows:
        return TrackingLabels.empty()
    n = len(rows)

    def col(name: str) -> npt.NDArray[np.generic]:
        return np.array([r[name] for r in rows])

    return TrackingLabels(
        frame=np.full(n, frame),
        track_id=col("track_id"),
        type=col("type"),
        truncated=col("truncated"),
        occluded=col("occluded"),
        alpha=col("alpha"),
        bbox=col("bbox").reshape(n, 4),
        dims=col("dims").reshape(n, 3),
        location=col("location").reshape(n, 3),
        ry=col("ry"),
        score=np.full(n, np.nan),
    )


@dataclass
class Prepared:
    """A scene script ready to render: the script, intrinsics and the image size."""

    scene: SceneScript
    K: Array
    width: int
    height: int
    kitti_root: Path | None = None
    kitti_seq: str | None = None

    @property
    def label_range(self) -> float | None:
        """:data:`LABEL_RANGE_M` for a scenario; a replay keeps KITTI's own labels."""
        return None if self.kitti_root is not None else LABEL_RANGE_M


def prepare(
    scenario: str,
    frames: int | None = None,
    seed: int = 0,
    width: int = 1242,
    height: int = 375,
    kitti_root: str | os.PathLike[str] | None = None,
    kitti_seq: str | int | None = None,
) -> Prepared:
    """Check the arguments of :func:`generate` and script the scene (nothing is rendered)."""
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario: expected one of {list(SCENARIOS)}, got {scenario!r}")
    if not (isinstance(width, int) and isinstance(height, int)) or width < 16 or height < 16:
        raise ValueError(f"width, height: expected ints >= 16, got {width!r} x {height!r}")
    if frames is not None and (not isinstance(frames, int) or frames < 1):
        raise ValueError(f"frames: expected a positive int or None, got {frames!r}")
    if scenario != "replay":
        n = frames if frames is not None else DEFAULT_FRAMES[scenario]
        K = scale_intrinsics(KITTI_K, KITTI_SIZE, width, height)
        return Prepared(script(scenario, n, seed), K, width, height)
    from motslam.sim.replay import replay_script

    if kitti_root is None or kitti_seq is None:
        raise ValueError("kitti_root, kitti_seq: replay needs both (a folder and e.g. '0004')")
    try:
        seq = f"{int(kitti_seq):04d}"
    except ValueError:
        raise ValueError(
            f"kitti_seq: expected a sequence number like '0004', got {kitti_seq!r}"
        ) from None
    scene, K_native, size = replay_script(Path(kitti_root), seq, frames, seed)
    K = scale_intrinsics(K_native, size, width, height)
    return Prepared(scene, K, width, height, Path(kitti_root), seq)


def render_sequence(prepared: Prepared, out: str | os.PathLike[str]) -> list[float]:
    """Render, label and write a prepared scene into ``out``; returns the seconds each frame
    took to render and label (writing excluded)."""
    root = Path(out)
    scene = prepared.scene
    for sub in ("image_02", "depth", "instances", "detections"):
        if (root / sub).is_dir():
            shutil.rmtree(root / sub)  # frames of an earlier, longer run would linger
    writer = SequenceWriter(root)
    sr = SceneRenderer(scene, prepared.K, prepared.width, prepared.height, prepared.label_range)
    seconds: list[float] = []
    try:
        all_labels = []
        for i in range(len(scene.T_wc)):
            start = time.perf_counter()
            result = sr.frame(i)
            seconds.append(time.perf_counter() - start)
            writer.write_frame(i, result.render.rgb, result.render.depth, result.instances)
            all_labels.append(result.labels)
    finally:
        sr.release()
    times = frame_times(len(scene.T_wc))
    labels = TrackingLabels.concatenate(all_labels)
    writer.write_ground_truth(labels, scene.T_wc, times, prepared.K)
    if prepared.kitti_root is not None and prepared.kitti_seq is not None:
        from motslam.sim.replay import copy_detections

        copy_detections(
            prepared.kitti_root, prepared.kitti_seq, root / "detections", len(scene.T_wc)
        )
    return seconds


def generate(
    scenario: str,
    out: str | os.PathLike[str],
    frames: int | None = None,
    seed: int = 0,
    width: int = 1242,
    height: int = 375,
    kitti_root: str | os.PathLike[str] | None = None,
    kitti_seq: str | int | None = None,
) -> Path:
    """Render a synthetic sequence of ``scenario`` (one of :data:`SCENARIOS`) into ``out``.

    ``frames`` defaults to the scenario's length (replay: the whole KITTI sequence; a number
    takes its first frames). The same arguments give byte-identical files. ``replay`` needs
    ``kitti_root`` (a folder laid out as ``kitti_tracking_train``) and ``kitti_seq``
    (e.g. ``"0004"`` or 4). Returns the sequence folder.
    """
    prepared = prepare(scenario, frames, seed, width, height, kitti_root, kitti_seq)
    render_sequence(prepared, out)
    return Path(out)
