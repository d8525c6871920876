"""2D box overlap and one-to-one matching, shared by the front-ends and the noise fitting."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

FloatArray = npt.NDArray[np.float64]


def box_overlaps(a: npt.ArrayLike, b: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(intersection (N, M), area_a (N,), area_b (M,))`` of boxes ``x1 y1 x2 y2``."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    x1 = np.maximum(a[:, None, 0], b[None, :, 0])
    y1 = np.maximum(a[:, None, 1], b[None, :, 1])
    x2 = np.minimum(a[:, None, 2], b[None, :, 2])
    y2 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(x2 - x1, 0, None) * np.clip(y2 - y1, 0, None)
    area_a = np.clip(a[:, 2] - a[:, 0], 0, None) * np.clip(a[:, 3] - a[:, 1], 0, None)
    area_b = np.clip(b[:, 2] - b[:, 0], 0, None) * np.clip(b[:, 3] - b[:, 1], 0, None)
    return inter, area_a, area_b


def box_iou(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """(N, M) IoU of boxes ``x1 y1 x2 y2`` (N, 4) and (M, 4); 0 where a union is empty."""
    inter, area_a, area_b = box_overlaps(a, b)
    union = area_a[:, None] + area_b[None, :] - inter
    out = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
    return np.nan_to_num(np.asarray(out, dtype=np.float64), nan=0.0)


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
