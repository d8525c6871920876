"""2D box matching, shared by the front-ends and the noise fitting; the overlaps themselves
are :mod:`motslam.geometry`'s."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

from motslam.geometry import iou_2d, overlaps_2d

FloatArray = npt.NDArray[np.float64]


def _rows(boxes: npt.ArrayLike) -> FloatArray:
    return np.asarray(boxes, dtype=np.float64).reshape(-1, 4)


def box_overlaps(a: npt.ArrayLike, b: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(intersection (N, M), area_a (N,), area_b (M,))`` of boxes ``x1 y1 x2 y2``
    (:func:`motslam.geometry.overlaps_2d` of any number of rows, one box as a row)."""
    return overlaps_2d(_rows(a), _rows(b))


def box_iou(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """(N, M) IoU of boxes ``x1 y1 x2 y2`` (N, 4) and (M, 4); 0 where a union is empty
    (:func:`motslam.geometry.iou_2d`)."""
    return iou_2d(_rows(a), _rows(b))


def greedy_pairs(score: FloatArray, eligible: npt.NDArray[np.bool_]) -> list[tuple[int, int]]:
    """One-to-one pairs ``(row, col)`` of the eligible entries, taken by decreasing ``score``
    (ties: lower flat index first)."""
    pairs: list[tuple[int, int]] = []
    if score.size == 0:
        return pairs
    used_r: set[int] = set()
    used_c: set[int] = set()
    order = np.argsort(-np.where(eligible, score, -np.inf), axis=None, kind="stable")
    for flat in order:
        r, c = divmod(int(flat), score.shape[1])
        if not eligible[r, c]:
            break
        if r in used_r or c in used_c:
            continue
        pairs.append((r, c))
        used_r.add(r)
        used_c.add(c)
    return pairs


def match_boxes(
    a: npt.ArrayLike, b: npt.ArrayLike, iou_threshold: float = 0.5
) -> list[tuple[int, int, float]]:
    """One-to-one matching maximising total IoU (Hungarian); pairs ``(i, j, iou)``.

    Only pairs with ``iou >= iou_threshold`` are returned.
    """
    iou = box_iou(a, b)
    if iou.size == 0:
        return []
    rows, cols = linear_sum_assignment(-iou)
    return [
        (int(r), int(c), float(iou[r, c]))
        for r, c in zip(rows, cols, strict=True)
        if iou[r, c] >= iou_threshold
    ]
