"""HOTA, DetA and AssA of 2D tracks under the KITTI rules, computed by TrackEval.

TrackEval (the HOTA authors' evaluator, the ``trackeval`` package) is run as the KITTI tracking
benchmark runs it: its ``Kitti2DBox`` dataset reads the label and track files (written to a
temporary folder in the layout it expects) and applies the KITTI preprocessing (distractor
``Van`` / ``Person``, occlusion > 2, truncation > 0, unmatched boxes at most 25 px high or
half inside ``DontCare`` dropped), then its ``HOTA`` and ``Identity`` metrics score each
sequence and combine them. HOTA and its parts are means over TrackEval's 19 localisation
thresholds (IoU 0.05 ... 0.95), in [0, 1]. TrackEval evaluates ``Car`` and ``Pedestrian``
only.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from motslam.data import write_tracking_labels

if TYPE_CHECKING:
    from motslam.data import TrackingLabels

#: Classes the KITTI dataset of TrackEval evaluates.
HOTA_CLASSES = ("Car", "Pedestrian")
#: TrackEval's fields reported (means over its localisation thresholds where it has several).
_HOTA_FIELDS = ("HOTA", "DetA", "AssA", "DetRe", "DetPr", "AssRe", "AssPr", "LocA")
_TRACKER = "motslam"


def _import_trackeval() -> Any:
    try:
        # TrackEval prints a line when one of its optional datasets cannot be imported
        with contextlib.redirect_stdout(io.StringIO()):
            import trackeval
    except ImportError as exc:
        raise ImportError(
            "HOTA needs the trackeval package (scripts/install.sh installs it)"
        ) from exc
    return trackeval


def _fields(hota: Mapping[str, Any], identity: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {k.lower(): float(np.mean(hota[k])) for k in _HOTA_FIELDS}
    out["hota_0"] = float(hota["HOTA(0)"])
    out["loca_0"] = float(hota["LocA(0)"])
    out["idf1"] = float(identity["IDF1"])
    out["idtp"] = int(identity["IDTP"])
    out["idfp"] = int(identity["IDFP"])
    out["idfn"] = int(identity["IDFN"])
    return out


def hota_kitti(
    sequences: Mapping[str, tuple[TrackingLabels, TrackingLabels]], class_name: str = "Car"
) -> dict[str, Any]:
    """HOTA of 2D tracks, per sequence and over all, by TrackEval's KITTI evaluation.

    Args:
        sequences: name -> ``(gt, hyp)`` KITTI tracking labels (ground truth with its
            ``DontCare`` rows; the tracks' 2D boxes are scored).
        class_name: ``"Car"`` or ``"Pedestrian"``.

    Returns:
        ``{"class", "sequences": {name: m}, "overall": m}``; each ``m`` has ``hota``, ``deta``,
        ``assa``, ``detre``, ``detpr``, ``assre``, ``asspr``, ``loca`` (means over the
        localisation thresholds), ``hota_0`` and ``loca_0`` (at the lowest), ``idf1``,
        ``idtp``, ``idfp`` and ``idfn``.
    """
    if class_name not in HOTA_CLASSES:
        raise ValueError(
            f"class_name: TrackEval's KITTI evaluates {HOTA_CLASSES}, got {class_name!r}"
        )
    if not sequences:
        raise ValueError("sequences must name at least one (gt, hyp) pair")
    for name in sequences:
        if not name or Path(name).name != name:
            raise ValueError(f"sequences: a sequence name must be a plain file name, got {name!r}")
    trackeval = _import_trackeval()
    cls = class_name.lower()
    with tempfile.TemporaryDirectory(prefix="motslam_hota_") as tmp:
        root = Path(tmp)
        (root / "gt" / "label_02").mkdir(parents=True)
        (root / "trackers" / _TRACKER / "data").mkdir(parents=True)
        seqmap = []
        for name, (gt, hyp) in sequences.items():
            write_tracking_labels(root / "gt" / "label_02" / f"{name}.txt", gt)
            write_tracking_labels(root / "trackers" / _TRACKER / "data" / f"{name}.txt", hyp)
            frames = np.concatenate([gt.frame, hyp.frame])
            length = int(frames.max()) + 1 if len(frames) else 1
            seqmap.append(f"{name} empty 000000 {length:06d}")
        (root / "gt" / "evaluate_tracking.seqmap.training").write_text("\n".join(seqmap) + "\n")
        config = {
            "GT_FOLDER": str(root / "gt"),
            "TRACKERS_FOLDER": str(root / "trackers"),
            "OUTPUT_FOLDER": str(root / "out"),
            "TRACKERS_TO_EVAL": [_TRACKER],
            "CLASSES_TO_EVAL": [cls],
            "SPLIT_TO_EVAL": "training",
            "PRINT_CONFIG": False,
        }
        try:
            dataset = trackeval.datasets.Kitti2DBox(config)
            hota = trackeval.metrics.HOTA()
            identity = trackeval.metrics.Identity({"PRINT_CONFIG": False})
            per_hota: dict[str, Any] = {}
            per_id: dict[str, Any] = {}
            for name in sequences:
                data = dataset.get_preprocessed_seq_data(
                    dataset.get_raw_seq_data(_TRACKER, name), cls
                )
                per_hota[name] = hota.eval_sequence(data)
                per_id[name] = identity.eval_sequence(data)
        except trackeval.utils.TrackEvalException as exc:
            raise ValueError(f"TrackEval: {exc}") from exc
    return {
        "class": class_name,
        "sequences": {n: _fields(per_hota[n], per_id[n]) for n in sequences},
        "overall": _fields(hota.combine_sequences(per_hota), identity.combine_sequences(per_id)),
    }
