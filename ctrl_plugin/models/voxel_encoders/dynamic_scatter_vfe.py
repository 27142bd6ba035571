"""``DynamicScatterVFE``: FSD's dynamic voxel feature encoder (docs/design.md "FSD") in plain torch
(group-by via :func:`~ctrl_plugin.models.backbones.voxelize` and ``scatter_reduce``; no
torch_scatter, no mmcv DynamicScatter, so CPU and CUDA).

Input: points ``(P, C)`` (x, y, z metres in the ego frame first, then the other features) and
their sample index ``batch (P,)``. Per point the input is ``C`` raw features + xyz minus the
mean xyz of its voxel + xyz minus its voxel's geometric centre; each layer is
Linear (no bias) → BatchNorm1d (eps 1e-3, momentum 0.01) → ReLU → per-voxel max, and every
layer but the last feeds ``[point feature, its voxel's max]`` to the next. Points outside
``point_cloud_range`` are dropped (``point_voxel`` −1).
"""
from typing import NamedTuple, Sequence

import torch
from mmdet3d.registry import MODELS
from mmengine.model import BaseModule
from torch import nn

from ..any_batch_norm import AnyBatchNorm1d
from ..backbones.voxelize import voxel_centres, voxelize
from ..segment_ops import segment_max


class VFEOutput(NamedTuple):
    """``features (V, F)`` per non-empty voxel, ``coords (V, 4)`` int32 ``(batch, z, y, x)``
    (sorted), ``point_voxel (P,)`` int64 voxel of each point (−1 outside the range),
    ``spatial_shape`` ``[Z, Y, X]``."""

    features: torch.Tensor
    coords: torch.Tensor
    point_voxel: torch.Tensor
    spatial_shape: list


@MODELS.register_module()
class DynamicScatterVFE(BaseModule):
    """Dynamic voxel feature encoder (see module docstring).

    Args:
        in_channels: raw point features ``C`` (FSD Waymo 1 frame: 5; with the time channel 6).
        feat_channels: output channels of each layer (FSD: (64, 64)).
        voxel_size: ``(x, y, z)`` metres (FSD: 0.2 m).
        point_cloud_range: ``(x0, y0, z0, x1, y1, z1)`` metres.
        with_cluster_center: add xyz minus the voxel's mean xyz (3 channels).
        with_voxel_center: add xyz minus the voxel's geometric centre (3 channels).
    """

    def __init__(self, *, in_channels: int = 5, feat_channels: Sequence[int] = (64, 64),
                 voxel_size: Sequence[float] = (0.2, 0.2, 0.2),
                 point_cloud_range: Sequence[float] = (-80, -80, -2, 80, 80, 4),
                 with_cluster_center: bool = True, with_voxel_center: bool = True,
                 init_cfg=None) -> None:
        super().__init__(init_cfg=init_cfg)
        self.voxel_size = [float(v) for v in voxel_size]
        self.point_cloud_range = [float(v) for v in point_cloud_range]
        self.with_cluster_center, self.with_voxel_center = with_cluster_center, with_voxel_center
        c = in_channels + 3 * int(with_cluster_center) + 3 * int(with_voxel_center)
        layers = []
        for k, out in enumerate(feat_channels):
            inp = c if k == 0 else 2 * feat_channels[k - 1]
            layers.append(nn.Sequential(nn.Linear(inp, out, bias=False),
                                        AnyBatchNorm1d(out, eps=1e-3, momentum=0.01),
                                        nn.ReLU(inplace=True)))
        self.layers = nn.ModuleList(layers)

    def forward(self, points: torch.Tensor, batch: torch.Tensor) -> VFEOutput:
        """Encode ``points (P, C)`` of samples ``batch (P,)`` into voxel features."""
        xyz = points[:, :3]
        vox = voxelize(xyz, xyz, batch, self.voxel_size, self.point_cloud_range)
        inside = vox.point_voxel >= 0
        pv = vox.point_voxel[inside]
        pts = points[inside]
        parts = [pts]
        if self.with_cluster_center:
            parts.append(pts[:, :3] - vox.features[pv])
        if self.with_voxel_center:
            centre = voxel_centres(vox.coords, self.voxel_size, self.point_cloud_range,
                                   pts.dtype)
            parts.append(pts[:, :3] - centre[pv])
        x = torch.cat(parts, dim=1)
        v = vox.coords.shape[0]
        for k, layer in enumerate(self.layers):
            x = layer(x)
            pooled = segment_max(x, pv, v)
            if k < len(self.layers) - 1:
                x = torch.cat([x, pooled.index_select(0, pv)], dim=1)
        return VFEOutput(pooled, vox.coords, vox.point_voxel, vox.spatial_shape)
