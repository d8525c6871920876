"""The 3D MOT field's figures of tracks against KITTI tracking labels.

For ``motslam eval`` (one run) and ``motslam eval-tracks`` (a folder of KITTI-format tracks,
e.g. AB3DMOT's), per class:

* ``kitti_mot``: CLEAR MOT under the official KITTI rules counted as AB3DMOT's evaluator counts
  it (:mod:`motslam.eval.kitti_mot`), in 3D (IoU 0.25) and 2D (IoU 0.5);
* ``score_sweep``: AB3DMOT's sAMOTA, AMOTA and AMOTP over track-score thresholds (3D IoU
  0.25), with MOTA at the best threshold and at a fixed score cut;
* ``hota``: TrackEval's HOTA, DetA and AssA of the 2D boxes (:mod:`motslam.eval.hota`).

A part that cannot be computed (no 3D box in the tracks, a row without a score, TrackEval not
installed, a class TrackEval does not evaluate) is skipped with a line in ``notes``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from motslam.data import read_calib, read_tracking_labels
from motslam.eval.hota import HOTA_CLASSES, hota_kitti
from motslam.eval.kitti_mot import KittiMot

if TYPE_CHECKING:
    from motslam.data import TrackingLabels

#: Fixed score cut of motslam's tracks: Config.min_detection_score's default, the detection
#: score under which the paper's system drops a detection (tracks.txt scores are means of
#: detection scores).
MOTSLAM_SCORE_CUT = 0.9


def benchmark_tracks(
    sequences: Mapping[str, tuple[TrackingLabels, TrackingLabels]],
    classes: Sequence[str] = ("Car",),
    score_cut: float | None = None,
    per_sequence: bool = True,
) -> dict[str, Any]:
    """KITTI-rules MOT (AB3DMOT's counting), its score sweep and HOTA of tracks.

    Args:
        sequences: name -> ``(gt, hyp)`` KITTI tracking labels (ground truth with ``DontCare``
            rows; tracks with the score column for the sweep).
        classes: KITTI classes evaluated; one that neither the labels nor the tracks have is
            skipped with a note.
        score_cut: fixed track-score threshold evaluated beside the sweep (None: none).
        per_sequence: keep the per-sequence figures (``"sequences"`` of each part).

    Returns:
        ``{"kitti_mot": {class: {"3d": ..., "2d": ...}}, "score_sweep": {class: ...},
        "hota": {class: ...}, "notes": [...]}`` with the dicts of :meth:`KittiMot.evaluate`,
        :meth:`KittiMot.sweep` and :func:`motslam.eval.hota.hota_kitti`.
    """
    notes: list[str] = []
    out: dict[str, Any] = {"kitti_mot": {}, "score_sweep": {}, "hota": {}, "notes": notes}
    # A row without a 3D box (KITTI's -1 dimensions) makes no 3D claim: 3D scores the others.
    with_3d = any(bool(np.any(hyp.has_box3d)) for _, hyp in sequences.values())
    seq3 = {n: (gt, hyp.select(hyp.has_box3d)) for n, (gt, hyp) in sequences.items()}
    scored = all(bool(np.all(np.isfinite(hyp.score))) for _, hyp in sequences.values())
    if not with_3d:
        notes.append("KITTI 3D MOT and the score sweep skipped: the tracks have no 3D boxes")
    elif not scored:
        notes.append("score sweep skipped: some track row has no score (the 18th column)")
    hota_missing = False
    for cls in classes:
        present = any(
            bool(np.any(gt.type == cls) or np.any(hyp.type == cls))
            for gt, hyp in sequences.values()
        )
        if not present:
            notes.append(f"{cls}: neither ground truth nor tracks, KITTI MOT and HOTA skipped")
            continue
        per_mode: dict[str, Any] = {}
        if with_3d:
            ev3 = KittiMot(seq3, mode="3d", class_name=cls)
            per_mode["3d"] = ev3.evaluate()
            if scored:
                sweep = ev3.sweep(score_cut=score_cut)
                out["score_sweep"][cls] = sweep
        per_mode["2d"] = KittiMot(sequences, mode="2d", class_name=cls).evaluate()
        out["kitti_mot"][cls] = per_mode
        if cls not in HOTA_CLASSES:
            notes.append(f"{cls}: HOTA skipped (TrackEval's KITTI evaluates {HOTA_CLASSES})")
        elif not hota_missing:
            try:
                out["hota"][cls] = hota_kitti(sequences, class_name=cls)
            except ImportError as exc:
                hota_missing = True
                notes.append(f"HOTA skipped: {exc}")
        if not per_sequence:
            for part in (*per_mode.values(), out["hota"].get(cls, {})):
                part.pop("sequences", None)
    return out


def parse_sequences(spec: str) -> list[str]:
    """Sequence names from ``"0000-0010"`` (a range, zero-padded as written), ``"0001,0005"``
    or a mix of both."""
    names: list[str] = []
    for part in (p.strip() for p in spec.split(",")):
        if not part:
            continue
        first, dash, last = part.partition("-")
        if not dash:
            names.append(part)
            continue
        if not (first.isdigit() and last.isdigit()) or int(last) < int(first):
            raise ValueError(f"seqs: expected a range like 0000-0010, got {part!r}")
        width = len(first)
        names += [f"{i:0{width}d}" for i in range(int(first), int(last) + 1)]
    if not names:
        raise ValueError(f"seqs: expected sequence names, got {spec!r}")
    return names


def evaluate_tracks_folder(
    tracks_dir: str | Path,
    labels_dir: str | Path,
    seqs: Sequence[str] | None = None,
    classes: Sequence[str] = ("Car",),
    score_cut: float | None = None,
    camera2_calib: str | Path | None = None,
) -> dict[str, Any]:
    """:func:`benchmark_tracks` of a folder of KITTI-format tracks (``SEQ.txt``, one file per
    sequence, the score in the 18th column) against a ``label_02`` folder of the same names.

    Args:
        tracks_dir: the tracks, e.g. AB3DMOT's ``data_0`` folder.
        labels_dir: KITTI tracking ``label_02``.
        seqs: sequences to score (None: every ``*.txt`` of ``tracks_dir``); a sequence missing
            from either folder is a ``ValueError``.
        classes: KITTI classes evaluated.
        score_cut: fixed track-score threshold beside the sweep.
        camera2_calib: a KITTI tracking ``calib`` folder when the tracks' 3D boxes are in
            rectified camera 2 (motslam's runs of KITTI sources): they are moved into camera 0,
            the frame of ``label_02``, by ``CALIB/SEQ.txt``'s camera-2 offset (about 6 cm).

    Returns:
        ``benchmark_tracks(...)`` with ``"tracks_dir"``, ``"labels_dir"`` and ``"sequences"``.
    """
    tracks, labels = Path(tracks_dir), Path(labels_dir)
    for name, folder in (("tracks_dir", tracks), ("labels", labels)):
        if not folder.is_dir():
            raise ValueError(f"{name}: expected a folder of SEQ.txt files, got {folder}")
    names = sorted(p.stem for p in tracks.glob("*.txt")) if seqs is None else list(seqs)
    if not names:
        raise ValueError(f"tracks_dir: no .txt track files in {tracks}")
    pairs = {}
    for name in names:
        t, g = tracks / f"{name}.txt", labels / f"{name}.txt"
        if not t.is_file():
            raise ValueError(f"tracks_dir: no tracks {t} for sequence {name}")
        if not g.is_file():
            raise ValueError(f"labels: no ground truth {g} for sequence {name}")
        hyp = read_tracking_labels(t)
        if camera2_calib is not None:
            c = Path(camera2_calib) / f"{name}.txt"
            if not c.is_file():
                raise ValueError(f"camera2_calib: no calib {c} for sequence {name}")
            given = hyp.has_box3d
            hyp.location[given] -= read_calib(c).camera_offset(2)
        pairs[name] = (read_tracking_labels(g), hyp)
    res = benchmark_tracks(pairs, classes, score_cut=score_cut)
    return {"tracks_dir": str(tracks), "labels_dir": str(labels), "sequences": names, **res}
