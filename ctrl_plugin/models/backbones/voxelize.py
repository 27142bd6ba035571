"""Dynamic voxelisation in plain torch (CPU and CUDA; mmcv's DynamicScatter has no CPU kernel).

Shape shorthand: P points, V non-empty voxels, C point features. Voxel coordinates are
``(batch, z, y, x)`` int32, the layout spconv expects; points outside the range get voxel −1.
"""
from typing import NamedTuple
from typing import Sequence as Seq

import torch


class Voxels(NamedTuple):
    """Result of :func:`voxelize`.

    Attributes:
        coords: ``(V, 4)`` int32 ``(batch, z, y, x)``.
        features: ``(V, C)`` mean of the voxel's point features.
        point_voxel: ``(P,)`` int64 voxel index of each point (−1: outside the range).
        spatial_shape: ``[Z, Y, X]`` grid size.
    """

    coords: torch.Tensor
    features: torch.Tensor
    point_voxel: torch.Tensor
    spatial_shape: list


def voxelize(xyz: torch.Tensor, features: torch.Tensor, batch: torch.Tensor,
             voxel_size: Seq[float], point_cloud_range: Seq[float]) -> Voxels:
    """Mean-pool point ``features (P, C)`` into voxels of ``voxel_size`` (x, y, z metres)
    inside ``point_cloud_range`` (x0, y0, z0, x1, y1, z1 metres)."""
    vs = torch.as_tensor(voxel_size, dtype=xyz.dtype, device=xyz.device)
    lo = torch.as_tensor(point_cloud_range[:3], dtype=xyz.dtype, device=xyz.device)
    hi = torch.as_tensor(point_cloud_range[3:], dtype=xyz.dtype, device=xyz.device)
    shape_xyz = torch.round((hi - lo) / vs).long()
    grid = torch.floor((xyz - lo) / vs).long()
    inside = ((grid >= 0) & (grid < shape_xyz)).all(dim=1)
    nx, ny, nz = (int(v) for v in shape_xyz)
    key = ((batch.long() * nz + grid[:, 2]) * ny + grid[:, 1]) * nx + grid[:, 0]
    key = torch.where(inside, key, torch.full_like(key, -1))
    uniq, inverse = torch.unique(key[inside], return_inverse=True)
    v = uniq.numel()
    feats = features.new_zeros((v, features.shape[1]))
    feats.index_add_(0, inverse, features[inside])
    counts = torch.bincount(inverse, minlength=v).clamp(min=1).to(features.dtype)
    feats = feats / counts[:, None]
    x = uniq % nx
    y = (uniq // nx) % ny
    z = (uniq // (nx * ny)) % nz
    b = uniq // (nx * ny * nz)
    coords = torch.stack([b, z, y, x], dim=1).int()
    point_voxel = torch.full((xyz.shape[0],), -1, dtype=torch.long, device=xyz.device)
    point_voxel[inside] = inverse
    return Voxels(coords, feats, point_voxel, [nz, ny, nx])


def voxel_centres(coords: torch.Tensor, voxel_size: Seq[float],
                  point_cloud_range: Seq[float], dtype: torch.dtype = torch.float32
                  ) -> torch.Tensor:
    """``(V, 3)`` geometric centres ``(x, y, z)`` (metres) of voxels ``coords (V, 4)``
    ``(batch, z, y, x)`` of :func:`voxelize`."""
    vs = torch.as_tensor(voxel_size, dtype=dtype, device=coords.device)
    lo = torch.as_tensor(point_cloud_range[:3], dtype=dtype, device=coords.device)
    return (coords[:, [3, 2, 1]].to(dtype) + 0.5) * vs + lo
