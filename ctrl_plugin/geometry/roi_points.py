"""Points inside enlarged RoIs with their RoI-frame geometry (FSD's second-stage point
gathering, the CPU-and-CUDA replacement of TorchEx ``dynamic_point_pool``; docs/design.md "FSD").

Frames and units: points ``xyz (P, 3)`` and RoIs ``(R, 7)`` LiDAR boxes ``(x, y, z_bottom, l,
w, h, yaw)`` in one (ego) frame, metres / radians; ``point_batch (P,)`` and ``roi_batch (R,)``
sample indices (a point pairs only with RoIs of its own sample). A point is moved into the RoI
frame by translating by the RoI centre at **half height** and rotating by −yaw, giving local
``(lx, ly, lz)`` (:func:`to_roi_frame`); it is kept when inside the box enlarged by ``extra``
(total metres per dimension, FSD 0.5; the containment test of
:func:`~.points_in_boxes.point_box_pairs`, which finds the pairs through a grid, sample by
sample), and flagged ``margin`` when not strictly inside the original box.

Caps are deterministic: at most ``max_per_roi`` points per RoI (lowest point index first) and
at most ``max_pairs`` pairs per sample (in RoI order).
"""
from typing import NamedTuple, Sequence

import torch

from .boxes import expand_boxes
from .points_in_boxes import point_box_pairs

#: the 13 geometry columns of each pair
GEOMETRY_COLUMNS = ('x', 'y', 'z', 'lx', 'ly', 'lz', 'back', 'right', 'bottom', 'front', 'left',
                    'top', 'margin')


class RoIPointPairs(NamedTuple):
    """``point_idx (K,)`` and ``roi_idx (K,)`` int64, sorted by RoI then point index, and
    ``geometry (K, 13)`` (:data:`GEOMETRY_COLUMNS`: point xyz, local xyz, distances to the six
    faces ``lx + l/2, ly + w/2, lz + h/2, l/2 − lx, w/2 − ly, h/2 − lz``, margin flag)."""

    point_idx: torch.Tensor
    roi_idx: torch.Tensor
    geometry: torch.Tensor


def to_roi_frame(xyz: torch.Tensor, rois: torch.Tensor, origin: str = 'centre'
                 ) -> torch.Tensor:
    """Points ``(K, 3)`` in the frames of their RoIs ``(K, 7)``: minus the RoI's centre at half
    height (``origin='centre'``) or its bottom centre (``'bottom'``), rotated by −yaw."""
    if origin not in ('centre', 'bottom'):
        raise ValueError(f"origin must be 'centre' or 'bottom', got {origin!r}")
    d = xyz - rois[:, :3]
    if origin == 'centre':
        d = d - torch.stack([torch.zeros_like(rois[:, 5])] * 2 + [rois[:, 5] / 2], 1)
    c, s = torch.cos(rois[:, 6]), torch.sin(rois[:, 6])
    return torch.stack([d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c, d[:, 2]], dim=1)


def gather_roi_points(xyz: torch.Tensor, point_batch: torch.Tensor, rois: torch.Tensor,
                      roi_batch: torch.Tensor, extra: Sequence[float] = (0.5, 0.5, 0.5),
                      max_per_roi: int = 256, max_pairs: int = 50000) -> RoIPointPairs:
    """All (point, RoI) pairs of the module docstring."""
    dev = xyz.device
    grown = expand_boxes(rois, tuple(float(e) for e in extra))
    pts_out, roi_out = [], []
    for s in torch.unique(roi_batch).tolist():
        pidx = torch.nonzero(point_batch == s).flatten()
        ridx = torch.nonzero(roi_batch == s).flatten()
        if not len(pidx):
            continue
        pairs = point_box_pairs(xyz[pidx], grown[ridx])  # sorted by RoI, then point
        pts_out.append(pidx[pairs.point_idx])
        roi_out.append(ridx[pairs.box_idx])
    if not pts_out:
        empty = torch.zeros(0, dtype=torch.int64, device=dev)
        return RoIPointPairs(empty, empty, xyz.new_zeros((0, 13)))
    point_idx, roi_idx = torch.cat(pts_out), torch.cat(roi_out)
    order = torch.argsort(roi_idx * (len(xyz) + 1) + point_idx)
    point_idx, roi_idx = point_idx[order], roi_idx[order]
    keep = _rank_in_group(roi_idx) < max_per_roi
    point_idx, roi_idx = point_idx[keep], roi_idx[keep]
    keep = _rank_in_group(roi_batch[roi_idx]) < max_pairs  # pairs are in RoI order
    point_idx, roi_idx = point_idx[keep], roi_idx[keep]
    r = rois[roi_idx]
    local = to_roi_frame(xyz[point_idx], r)
    half = r[:, 3:6] / 2
    margin = ~(local.abs() < half).all(dim=1)
    geometry = torch.cat([xyz[point_idx], local, local + half, half - local,
                          margin[:, None].to(xyz.dtype)], dim=1)
    return RoIPointPairs(point_idx, roi_idx, geometry)


def _rank_in_group(group: torch.Tensor) -> torch.Tensor:
    """Position of each element within its run of equal values (``group`` sorted)."""
    n = group.numel()
    if n == 0:
        return group.new_zeros(0)
    pos = torch.arange(n, device=group.device)
    start = torch.ones(n, dtype=torch.bool, device=group.device)
    start[1:] = group[1:] != group[:-1]
    first = torch.cummax(torch.where(start, pos, torch.zeros_like(pos)), dim=0).values
    return pos - first
