"""FSD's point-level glue between its stages (docs/design.md "FSD"), pure torch, CPU and CUDA.

* :func:`voxel_to_point` — the voxel→point neck: each point's voxel feature with its offset
  to the voxel's geometric centre appended (metres, un-normalised; FSD 64 + 3 = 67).
* :func:`pre_voxelize` — every per-point float tensor averaged within cubes of ``size``
  metres (FSD 0.1 m) per sample; the later stages work on these averaged "points".
"""
from typing import Dict, NamedTuple, Sequence

import torch

from ..backbones.voxelize import voxel_centres, voxelize
from ..segment_ops import segment_mean


def voxel_to_point(voxel_feats: torch.Tensor, coords: torch.Tensor, point_voxel: torch.Tensor,
                   xyz: torch.Tensor, voxel_size: Sequence[float],
                   point_cloud_range: Sequence[float]) -> torch.Tensor:
    """``(P', F + 3)`` features of the points inside the range (``point_voxel >= 0``, in
    order): ``voxel_feats[point_voxel]`` and ``xyz − voxel centre``; ``coords (V, 4)`` are
    ``(batch, z, y, x)``."""
    inside = point_voxel >= 0
    pv = point_voxel[inside]
    centre = voxel_centres(coords, voxel_size, point_cloud_range, xyz.dtype)
    return torch.cat([voxel_feats.index_select(0, pv), xyz[inside] - centre[pv]], dim=1)


class PreVoxelized(NamedTuple):
    """``tensors``: each input averaged per cube (``(V, ·)``); ``batch (V,)``; ``inverse
    (P,)`` cube of each input point (−1 outside the range)."""

    tensors: Dict[str, torch.Tensor]
    batch: torch.Tensor
    inverse: torch.Tensor


def pre_voxelize(xyz: torch.Tensor, batch: torch.Tensor, tensors: Dict[str, torch.Tensor],
                 size: float, point_cloud_range: Sequence[float]) -> PreVoxelized:
    """Average ``tensors`` (each ``(P, ·)`` float, e.g. points, seg logits, votes, features)
    within cubes of ``size`` metres per sample."""
    vox = voxelize(xyz, xyz[:, :1], batch, [size] * 3, point_cloud_range)
    inside = vox.point_voxel >= 0
    pv, v = vox.point_voxel[inside], vox.coords.shape[0]
    out = {k: segment_mean(t[inside].reshape(int(inside.sum()), -1).to(xyz.dtype), pv, v)
           .reshape((v,) + t.shape[1:]) for k, t in tensors.items()}
    return PreVoxelized(out, vox.coords[:, 0].long(), vox.point_voxel)
