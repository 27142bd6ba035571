"""Greedy non-maximum suppression on BEV IoU (pure numpy, batched over boxes).

Boxes are LiDAR ``(x, y, z_bottom, l, w, h, yaw)`` in any one frame (metres, radians); only the
BEV rectangle ``(x, y, l, w, yaw)`` counts.
"""
import numpy as np

from .iou import bev_iou, near_pairs


def greedy_keep(boxes: np.ndarray, scores: np.ndarray, labels: np.ndarray,
                thresholds: np.ndarray, fixed: np.ndarray = None) -> np.ndarray:
    """Greedy suppression of world-frame boxes ``(N, 7)`` in descending score, the ``fixed``
    boxes (``(N,)`` bool, never suppressed) first: a box is dropped when its BEV IoU with a
    kept, higher-ranked box of the same label exceeds its own threshold ``thresholds (N,)``
    (NaN: never dropped). Only boxes whose BEV circles overlap are compared
    (:func:`~ctrl_plugin.geometry.near_pairs`, never an ``N × N`` matrix). Returns the
    ``(N,)`` keep mask."""
    n = len(boxes)
    keep = np.ones(n, bool)
    if n == 0:
        return keep
    fixed = np.zeros(n, bool) if fixed is None else np.asarray(fixed, bool)
    order = np.lexsort((np.arange(n), -np.asarray(scores, np.float64), ~fixed))
    rank = np.empty(n, np.int64)
    rank[order] = np.arange(n)
    radius = 0.5 * np.hypot(boxes[:, 3], boxes[:, 4])
    ia, jb = near_pairs(boxes[:, :2], radius, boxes[:, :2], radius, labels, labels)
    sel = (rank[jb] < rank[ia]) & ~fixed[ia] & ~np.isnan(thresholds[ia])
    ia, jb = ia[sel], jb[sel]
    if not len(ia):
        return keep
    over = bev_iou(boxes[ia], boxes[jb], aligned=True) > thresholds[ia]
    ia, jb = ia[over], jb[over]
    by = np.argsort(rank[ia], kind='stable')
    ia, jb = ia[by], jb[by]
    starts = np.searchsorted(rank[ia], rank[order])
    ends = np.searchsorted(rank[ia], rank[order], side='right')
    for k, i in enumerate(order):  # in rank order: drop when a kept higher-ranked box overlaps
        if starts[k] < ends[k] and keep[jb[starts[k]:ends[k]]].any():
            keep[i] = False
    return keep


def nms_bev(boxes: np.ndarray, scores: np.ndarray, iou_threshold: float,
            labels: np.ndarray = None) -> np.ndarray:
    """Greedy BEV-IoU NMS (class-wise with ``labels (N,)``); returns the kept indices in
    descending score order (ties: lower index first)."""
    if len(boxes) == 0:
        return np.zeros(0, np.int64)
    labels = np.zeros(len(boxes), np.int64) if labels is None else np.asarray(labels)
    keep = greedy_keep(boxes, scores, labels, np.full(len(boxes), float(iou_threshold)))
    order = np.argsort(-np.asarray(scores), kind='stable')
    return order[keep[order]]
