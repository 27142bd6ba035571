"""BEV and 3D IoU of LiDAR boxes, pairwise and aligned, numpy or torch, CPU or CUDA.

Boxes are ``(N, 7)`` ``(x, y, z_bottom, l, w, h, yaw)`` in one common frame. The rotated BEV
intersection is :func:`~ctrl_plugin.geometry.polygon.rect_intersection_area` (plain torch,
float64, CPU and CUDA; mmcv's ``box_iou_rotated`` is unstable for nearly identical boxes, see
that module), evaluated only on pairs whose circumscribed circles overlap; the vertical
overlap and the 3D union are plain torch. Outputs are float32 in the input's array kind and
device.
"""
from typing import NamedTuple

import numpy as np
import torch

from ._array import Array, check_boxes, like, to_tensor
from .polygon import rect_intersection_area

_MIN_SIZE = 1e-4  # metres; guards the kernel against zero-area boxes


class IoUParts(NamedTuple):
    """Intersection pieces of two box sets (float64 numpy arrays for numpy input, float32
    tensors for tensor input).

    Attributes:
        inter_bev: BEV intersection area, square metres, ``(N, M)`` or ``(N,)`` if aligned.
        inter_3d: intersection volume, cubic metres, same shape.
        area_a, area_b: BEV areas of the two sets, broadcastable to ``inter_bev``.
        vol_a, vol_b: volumes of the two sets, broadcastable to ``inter_3d``.
    """

    inter_bev: torch.Tensor
    inter_3d: torch.Tensor
    area_a: torch.Tensor
    area_b: torch.Tensor
    vol_a: torch.Tensor
    vol_b: torch.Tensor


def _pairwise_inter(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``(N, M)`` BEV intersection area, computed only for pairs whose
    circumscribed circles overlap (all other pairs are exactly 0). In a driving scene almost
    all pairs are far apart, so this is what makes a 200 × 200 IoU matrix cheap."""
    radius_a = 0.5 * torch.hypot(a[:, 3], a[:, 4])
    radius_b = 0.5 * torch.hypot(b[:, 3], b[:, 4])
    dist = torch.cdist(a[:, :2], b[:, :2])
    ia, ib = torch.nonzero(dist < radius_a[:, None] + radius_b[None], as_tuple=True)
    out = a.new_zeros((a.shape[0], b.shape[0]))
    if ia.numel():
        out[ia, ib] = _aligned_inter(a[ia], b[ib])
    return out


def _aligned_inter(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """BEV intersection area of aligned pairs (float32, square metres)."""
    cols = [0, 1, 3, 4, 6]
    return rect_intersection_area(a[:, cols], b[:, cols]).float()


def iou_parts(boxes_a: Array, boxes_b: Array, aligned: bool = False) -> IoUParts:
    """Intersection areas/volumes of ``boxes_a (N, 7)`` and ``boxes_b (M, 7)``.

    With ``aligned=True``, ``N == M`` and row ``i`` is compared with row ``i`` only.
    numpy in → numpy (float64) out, computed on CPU; tensors → float32 tensors on their
    own device.
    """
    check_boxes(boxes_a, 'boxes_a')
    check_boxes(boxes_b, 'boxes_b')
    if aligned and boxes_a.shape[0] != boxes_b.shape[0]:
        raise ValueError(f'aligned IoU needs equal counts, got {boxes_a.shape[0]} and '
                         f'{boxes_b.shape[0]}')
    if isinstance(boxes_a, np.ndarray) and isinstance(boxes_b, np.ndarray):
        return _iou_parts_numpy(np.asarray(boxes_a, np.float64).reshape(-1, boxes_a.shape[-1]),
                                np.asarray(boxes_b, np.float64).reshape(-1, boxes_b.shape[-1]),
                                aligned)
    a = to_tensor(boxes_a).reshape(-1, boxes_a.shape[-1])[:, :7]
    b = to_tensor(boxes_b).reshape(-1, boxes_b.shape[-1])[:, :7]
    b = b.to(a.device)
    area_a = a[:, 3].clamp(min=_MIN_SIZE) * a[:, 4].clamp(min=_MIN_SIZE)
    area_b = b[:, 3].clamp(min=_MIN_SIZE) * b[:, 4].clamp(min=_MIN_SIZE)
    vol_a, vol_b = area_a * a[:, 5], area_b * b[:, 5]
    bottom_a, top_a = a[:, 2], a[:, 2] + a[:, 5]
    bottom_b, top_b = b[:, 2], b[:, 2] + b[:, 5]
    if not aligned:  # broadcast (N, 1) against (1, M)
        area_a, vol_a, bottom_a, top_a = (v[:, None] for v in (area_a, vol_a, bottom_a, top_a))
        area_b, vol_b, bottom_b, top_b = (v[None] for v in (area_b, vol_b, bottom_b, top_b))
    if a.shape[0] == 0 or b.shape[0] == 0:
        shape = (a.shape[0],) if aligned else (a.shape[0], b.shape[0])
        zeros = a.new_zeros(shape)
        return IoUParts(zeros, zeros.clone(), area_a, area_b, vol_a, vol_b)
    inter_bev = _aligned_inter(a, b) if aligned else _pairwise_inter(a, b)
    overlap_h = torch.minimum(top_a, top_b) - torch.maximum(bottom_a, bottom_b)
    inter_3d = inter_bev * overlap_h.clamp(min=0.0)
    return IoUParts(inter_bev, inter_3d, area_a, area_b, vol_a, vol_b)


def _iou_parts_numpy(a: np.ndarray, b: np.ndarray, aligned: bool) -> IoUParts:
    """:func:`iou_parts` for float64 numpy boxes (no torch round trip)."""
    a, b = a[:, :7], b[:, :7]
    area_a = np.maximum(a[:, 3], _MIN_SIZE) * np.maximum(a[:, 4], _MIN_SIZE)
    area_b = np.maximum(b[:, 3], _MIN_SIZE) * np.maximum(b[:, 4], _MIN_SIZE)
    vol_a, vol_b = area_a * a[:, 5], area_b * b[:, 5]
    cols = [0, 1, 3, 4, 6]
    if aligned:
        inter = rect_intersection_area(a[:, cols], b[:, cols]) if len(a) else np.zeros(0)
        overlap_h = np.minimum(a[:, 2] + a[:, 5], b[:, 2] + b[:, 5]) - np.maximum(a[:, 2],
                                                                                   b[:, 2])
        return IoUParts(inter, inter * np.maximum(overlap_h, 0.0), area_a, area_b, vol_a, vol_b)
    inter = np.zeros((len(a), len(b)))
    inter3 = np.zeros((len(a), len(b)))
    ia, jb = near_pairs(a[:, :2], 0.5 * np.hypot(a[:, 3], a[:, 4]), b[:, :2],
                        0.5 * np.hypot(b[:, 3], b[:, 4]))
    if len(ia):
        pa, pb = a[ia], b[jb]
        vals = rect_intersection_area(pa[:, cols], pb[:, cols])
        overlap_h = np.minimum(pa[:, 2] + pa[:, 5], pb[:, 2] + pb[:, 5]) - np.maximum(
            pa[:, 2], pb[:, 2])
        inter[ia, jb] = vals
        inter3[ia, jb] = vals * np.maximum(overlap_h, 0.0)
    return IoUParts(inter, inter3, area_a[:, None], area_b[None], vol_a[:, None], vol_b[None])


def bev_iou(boxes_a: Array, boxes_b: Array, aligned: bool = False) -> Array:
    """BEV IoU: ``(N, M)`` pairwise, or ``(N,)`` with ``aligned=True``, values in [0, 1]
    (float32; numpy in → numpy out, tensors → tensors)."""
    parts = iou_parts(boxes_a, boxes_b, aligned)
    return _ratio(parts.inter_bev, parts.area_a + parts.area_b, boxes_a)


def iou_3d(boxes_a: Array, boxes_b: Array, aligned: bool = False) -> Array:
    """3D IoU: ``(N, M)`` pairwise, or ``(N,)`` with ``aligned=True``, values in [0, 1]
    (float32; numpy in → numpy out, tensors → tensors)."""
    parts = iou_parts(boxes_a, boxes_b, aligned)
    return _ratio(parts.inter_3d, parts.vol_a + parts.vol_b, boxes_a)


def _ratio(inter, total, reference) -> Array:
    """``inter / (total − inter)`` clipped to [0, 1], float32, as ``reference``'s kind."""
    if isinstance(inter, np.ndarray):
        out = inter / np.maximum(total - inter, 1e-8)
        return np.clip(out, 0.0, 1.0).astype(np.float32)
    return like((inter / (total - inter).clamp(min=1e-8)).clamp(0.0, 1.0), reference)


def giou_3d(boxes_a: Array, boxes_b: Array, max_distance: float = 10.0) -> Array:
    """Pairwise generalised 3D IoU ``(N, M)`` in ``[-1, 1]``.

    ``GIoU = IoU − (V_c − V_∪) / V_c`` with ``V_c`` = area of the convex hull of both boxes'
    BEV corners × the joint height span. Pairs whose centres are farther apart than the sum
    of their half diagonals plus ``max_distance`` metres get −1 without computation (their
    GIoU is below −0.5 for any realistic box size). numpy in, numpy out (float32).
    """
    from scipy.spatial import ConvexHull

    from .boxes import bev_corners
    a = np.asarray(boxes_a, np.float64).reshape(-1, 7)
    b = np.asarray(boxes_b, np.float64).reshape(-1, 7)
    out = np.full((len(a), len(b)), -1.0, dtype=np.float32)
    if len(a) == 0 or len(b) == 0:
        return out
    iou = iou_3d(a, b)
    reach = 0.5 * (np.hypot(a[:, 3], a[:, 4])[:, None] + np.hypot(b[:, 3], b[:, 4])[None])
    dist = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    ca, cb = bev_corners(a), bev_corners(b)
    vol_a, vol_b = a[:, 3] * a[:, 4] * a[:, 5], b[:, 3] * b[:, 4] * b[:, 5]
    for i, j in zip(*np.nonzero(dist < reach + max_distance)):
        hull = ConvexHull(np.concatenate([ca[i], cb[j]])).volume  # 2-D: area
        span = max(a[i, 2] + a[i, 5], b[j, 2] + b[j, 5]) - min(a[i, 2], b[j, 2])
        v_c = hull * span
        inter = iou[i, j] * (vol_a[i] + vol_b[j]) / (1.0 + iou[i, j])
        union = vol_a[i] + vol_b[j] - inter
        out[i, j] = iou[i, j] - (v_c - union) / max(v_c, 1e-9)
    return out


def near_pairs(xy_a: np.ndarray, radius_a: np.ndarray, xy_b: np.ndarray, radius_b: np.ndarray,
               group_a: np.ndarray = None, group_b: np.ndarray = None):
    """Index pairs ``(i, j)`` with ``‖xy_a[i] − xy_b[j]‖ < radius_a[i] + radius_b[j]`` (and,
    if given, ``group_a[i] == group_b[j]``), found by a sorted sweep over x instead of a
    dense distance matrix. numpy, ``(K,)`` int64 each, sorted by ``i``."""
    xy_a, xy_b = np.asarray(xy_a, np.float64), np.asarray(xy_b, np.float64)
    if len(xy_a) == 0 or len(xy_b) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    order = np.argsort(xy_b[:, 0], kind='stable')
    xs = xy_b[order, 0]
    reach = radius_a + radius_b.max()
    lo = np.searchsorted(xs, xy_a[:, 0] - reach)
    hi = np.searchsorted(xs, xy_a[:, 0] + reach, side='right')
    counts = hi - lo
    ia = np.repeat(np.arange(len(xy_a)), counts)
    pos = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts) + lo[ia]
    jb = order[pos]
    d = xy_a[ia] - xy_b[jb]
    keep = np.hypot(d[:, 0], d[:, 1]) < radius_a[ia] + radius_b[jb]
    if group_a is not None:
        keep &= np.asarray(group_a)[ia] == np.asarray(group_b)[jb]
    return ia[keep].astype(np.int64), jb[keep].astype(np.int64)
