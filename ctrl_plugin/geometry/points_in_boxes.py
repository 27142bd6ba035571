"""Which points lie inside which LiDAR boxes (numpy or torch, CPU or CUDA).

Points are ``(N, C≥3)`` (only ``x, y, z`` are used), boxes ``(M, 7)``
``(x, y, z_bottom, l, w, h, yaw)``, both in the same frame, metres. A point is inside when its
coordinates in the box frame satisfy ``|x| < l/2``, ``|y| < w/2`` and
``z_bottom ≤ z ≤ z_bottom + h`` — the semantics of mmcv's ``points_in_boxes_cpu`` /
``points_in_boxes_all`` kernels, which the tests use as the reference.

Algorithm (plain torch, so the same code runs on CPU and CUDA): the points are sorted once
by a square grid cell (half the largest box radius, order ``cell_y, cell_x``); each box then
covers at most five runs of consecutive points (one per row of cells), found with
``searchsorted``; the exact box-frame test runs on those candidate pairs only. A frame of 110k
points × 150 boxes costs a few tens of milliseconds instead of a dense N × M test.
:func:`point_box_pairs` is the sparse core; the mask, index and count functions derive from it.
"""
from typing import NamedTuple

import numpy as np
import torch

from ._array import Array, check_boxes, like, to_tensor


class PointBoxPairs(NamedTuple):
    """All (point, box) containment pairs, sorted by box then point (int64 tensors, K pairs).

    Attributes:
        point_idx: ``(K,)`` index into the points.
        box_idx: ``(K,)`` index into the boxes.
    """

    point_idx: torch.Tensor
    box_idx: torch.Tensor


def _check(points: Array, boxes: Array) -> None:
    if points.ndim != 2 or points.shape[1] < 3:
        raise ValueError(f'points: expected shape (N, C>=3), got {tuple(points.shape)}')
    check_boxes(boxes)
    if boxes.ndim != 2:
        raise ValueError(f'boxes: expected shape (M, 7), got {tuple(boxes.shape)}')


def _pairs_tensor(xyz: torch.Tensor, boxes: torch.Tensor, sort: bool = True) -> PointBoxPairs:
    """Containment pairs for float32 ``xyz (N, 3)`` and ``boxes (M, 7)`` on one device;
    ``sort=False`` skips the final (box, point) sort (the order is still deterministic)."""
    device = xyz.device
    empty = torch.zeros(0, dtype=torch.int64, device=device)
    n = xyz.shape[0]
    if n == 0 or boxes.shape[0] == 0:
        return PointBoxPairs(empty, empty.clone())
    radius = 0.5 * torch.hypot(boxes[:, 3], boxes[:, 4])
    # square cells of half the largest box radius: a box covers ≤ 5 × 5 cells, and in the
    # order (cell_y, cell_x) each covered row of cells is one contiguous run of points
    n_rows = 5
    cell = float(radius.max().clamp(min=0.25)) / 2
    origin = torch.minimum(xyz[:, :2].min(0).values, (boxes[:, :2] - radius[:, None]).min(0)
                           .values) - cell
    cxy = torch.floor((xyz[:, :2] - origin) / cell).long()
    width = int(cxy[:, 0].max()) + n_rows
    key = cxy[:, 1] * width + cxy[:, 0]
    order = torch.argsort(key, stable=True)
    skey = key[order].contiguous()
    lo_c = torch.floor((boxes[:, :2] - radius[:, None] - origin) / cell).long()
    hi_c = torch.floor((boxes[:, :2] + radius[:, None] - origin) / cell).long()
    rows = torch.arange(n_rows, device=device)
    row_y = lo_c[:, 1:2] + rows[None]                             # (M, 3)
    valid = row_y <= hi_c[:, 1:2]
    lo = torch.searchsorted(skey, (row_y * width + lo_c[:, 0:1]).contiguous())
    hi = torch.searchsorted(skey, (row_y * width + hi_c[:, 0:1]).contiguous(), right=True)
    counts = torch.where(valid, (hi - lo).clamp(min=0), torch.zeros_like(lo)).reshape(-1)
    total = int(counts.sum())
    if total == 0:
        return PointBoxPairs(empty, empty.clone())
    seg = torch.repeat_interleave(torch.arange(counts.numel(), device=device), counts)
    starts = torch.cumsum(counts, 0) - counts
    pos = torch.arange(total, device=device) - starts[seg] + lo.reshape(-1)[seg]
    box_idx = seg // n_rows
    point_idx = order[pos]
    b = boxes[box_idx]
    p = xyz[point_idx]
    cos_b, sin_b = torch.cos(boxes[:, 6]), torch.sin(boxes[:, 6])
    cos, sin = cos_b[box_idx], sin_b[box_idx]
    dx, dy = p[:, 0] - b[:, 0], p[:, 1] - b[:, 1]
    local_x = dx * cos + dy * sin
    local_y = -dx * sin + dy * cos
    inside = ((local_x.abs() < b[:, 3] / 2) & (local_y.abs() < b[:, 4] / 2)
              & ((p[:, 2] - (b[:, 2] + b[:, 5] / 2)).abs() <= b[:, 5] / 2))
    point_idx, box_idx = point_idx[inside], box_idx[inside]
    if not sort:  # grouped by box already (segments are box-major), points in grid order
        return PointBoxPairs(point_idx, box_idx)
    # sort by (box, point) so results do not depend on the grid order
    order = torch.argsort(box_idx * n + point_idx)
    return PointBoxPairs(point_idx[order], box_idx[order])


def point_box_pairs(points: Array, boxes: Array, sort: bool = True) -> PointBoxPairs:
    """Every ``(point, box)`` pair with the point inside the box (see module doc); sorted by
    (box, point) unless ``sort=False`` (then grouped by box, deterministic order)."""
    _check(points, boxes)
    xyz = to_tensor(points)[:, :3]
    return _pairs_tensor(xyz, to_tensor(boxes).to(xyz.device)[:, :7], sort)


def points_in_boxes_mask(points: Array, boxes: Array) -> Array:
    """``(N, M)`` boolean: ``mask[i, j]`` is True when point ``i`` is inside box ``j``."""
    pairs = point_box_pairs(points, boxes)
    pts = to_tensor(points)
    mask = torch.zeros((points.shape[0], boxes.shape[0]), dtype=torch.bool, device=pts.device)
    mask[pairs.point_idx, pairs.box_idx] = True
    return like(mask, points)


def points_in_boxes_index(points: Array, boxes: Array) -> Array:
    """``(N,)`` int64: index of the first (lowest-index) box containing each point, -1 if none."""
    pairs = point_box_pairs(points, boxes)
    pts = to_tensor(points)
    big = boxes.shape[0]
    index = torch.full((points.shape[0],), big, dtype=torch.int64, device=pts.device)
    index.scatter_reduce_(0, pairs.point_idx, pairs.box_idx, reduce='amin')
    index[index == big] = -1
    return like(index, points)


def count_points_in_boxes(points: Array, boxes: Array) -> Array:
    """``(M,)`` int64: number of points inside each box (a point in two boxes counts twice)."""
    pairs = point_box_pairs(points, boxes)
    counts = torch.bincount(pairs.box_idx, minlength=boxes.shape[0])
    if isinstance(points, np.ndarray):
        return counts.cpu().numpy()
    return counts
