"""Which points lie inside which LiDAR boxes (numpy or torch, CPU or CUDA).

Points are ``(N, C≥3)`` (only ``x, y, z`` are used), boxes ``(M, 7)``
``(x, y, z_bottom, l, w, h, yaw)``, both in the same frame, metres. A point is inside when its
coordinates in the box frame satisfy ``|x| < l/2``, ``|y| < w/2`` and
``z_bottom ≤ z ≤ z_bottom + h`` (mmcv's kernel semantics). CPU tensors use mmcv's
``points_in_boxes_cpu``; CUDA tensors use ``points_in_boxes_all``; the work is chunked over
points so the dense ``(chunk, M)`` mask stays below ~16 M entries.
"""
import numpy as np
import torch
from mmcv.ops import points_in_boxes_all, points_in_boxes_cpu

from ._array import Array, check_boxes, like, to_tensor

_MAX_MASK_ENTRIES = 1 << 24


def _check(points: Array, boxes: Array) -> None:
    if points.ndim != 2 or points.shape[1] < 3:
        raise ValueError(f'points: expected shape (N, C>=3), got {tuple(points.shape)}')
    check_boxes(boxes)
    if boxes.ndim != 2:
        raise ValueError(f'boxes: expected shape (M, 7), got {tuple(boxes.shape)}')


def _mask_tensor(points: torch.Tensor, boxes: torch.Tensor) -> torch.Tensor:
    """``(N, M)`` bool mask from float32 tensors on one device."""
    n, m = points.shape[0], boxes.shape[0]
    if n == 0 or m == 0:
        return torch.zeros((n, m), dtype=torch.bool, device=points.device)
    xyz = points[:, :3].contiguous()
    boxes = boxes[:, :7].contiguous()
    chunk = max(1, _MAX_MASK_ENTRIES // m)
    pieces = []
    for start in range(0, n, chunk):
        part = xyz[start:start + chunk]
        if part.is_cuda:
            mask = points_in_boxes_all(part[None], boxes[None])[0]
        else:
            mask = points_in_boxes_cpu(part[None], boxes[None])[0]
        pieces.append(mask.bool())
    return torch.cat(pieces, dim=0)


def points_in_boxes_mask(points: Array, boxes: Array) -> Array:
    """``(N, M)`` boolean: ``mask[i, j]`` is True when point ``i`` is inside box ``j``."""
    _check(points, boxes)
    pts = to_tensor(points)
    mask = _mask_tensor(pts, to_tensor(boxes).to(pts.device))
    return like(mask, points)


def points_in_boxes_index(points: Array, boxes: Array) -> Array:
    """``(N,)`` int64: index of the first box containing each point, ``-1`` for none."""
    _check(points, boxes)
    pts = to_tensor(points)
    mask = _mask_tensor(pts, to_tensor(boxes).to(pts.device))
    if mask.shape[1] == 0:
        index = torch.full((mask.shape[0],), -1, dtype=torch.int64, device=mask.device)
    else:
        hit = mask.any(dim=1)
        index = torch.where(hit, mask.to(torch.uint8).argmax(dim=1),
                            torch.full_like(hit, -1, dtype=torch.int64))
    return like(index, points)


def count_points_in_boxes(points: Array, boxes: Array) -> Array:
    """``(M,)`` int64: number of points inside each box (a point in two boxes counts twice)."""
    _check(points, boxes)
    pts = to_tensor(points)
    mask = _mask_tensor(pts, to_tensor(boxes).to(pts.device))
    counts = mask.sum(dim=0).to(torch.int64)
    if isinstance(points, np.ndarray):
        return counts.cpu().numpy()
    return counts
