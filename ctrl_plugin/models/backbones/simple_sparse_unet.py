"""``SimpleSparseUNet``: FSD's Sparse UNet (docs/design.md "FSD") — mmdet3d 1.x's PartA2
``SparseUNet`` (spconv 2 when importable, as mmdet3d selects it; CPU and CUDA) without its
dense BEV output branch.

Input: voxel features ``(V, C_in)`` and voxel coordinates ``(V, 4)`` int ``(batch, z, y, x)``
(as :func:`~ctrl_plugin.models.backbones.voxelize.voxelize` and ``DynamicScatterVFE`` give them).
Output: ``(V, out_channels)`` features of the **same voxels in the same order** (the finest
decoder level is a submanifold convolution sharing the input's indices), so
``features[point_voxel]`` gives every point its voxel's feature.
"""
from typing import Optional, Sequence

import torch
from mmdet3d.models.middle_encoders import SparseUNet
from mmdet3d.registry import MODELS

try:  # mmdet3d's own switch: spconv 2 when it is installed, else mmcv's sparse ops
    from spconv.pytorch import SparseConvTensor
except ImportError:  # pragma: no cover - spconv is a dependency of the project
    from mmcv.ops import SparseConvTensor


def grid_shape(voxel_size: Sequence[float], point_cloud_range: Sequence[float]) -> list:
    """``[Z, Y, X]`` cells of ``voxel_size`` (x, y, z metres) in ``point_cloud_range``."""
    return [int(round((point_cloud_range[3 + a] - point_cloud_range[a]) / voxel_size[a]))
            for a in (2, 1, 0)]


@MODELS.register_module()
class SimpleSparseUNet(SparseUNet):
    """PartA2's Sparse UNet returning per-voxel features at the input resolution.

    Args:
        in_channels: voxel feature channels (FSD: the VFE's 64).
        voxel_size: ``(x, y, z)`` metres; with ``point_cloud_range`` it gives the sparse shape
            (override with ``sparse_shape``; FSD Waymo pads z from 30 to 32 cells).
        point_cloud_range: ``(x0, y0, z0, x1, y1, z1)`` metres.
        sparse_shape: ``[Z, Y, X]`` grid (default from the two above).
        base_channels, encoder_channels, encoder_paddings, decoder_channels,
        decoder_paddings: as mmdet3d's ``SparseUNet`` (defaults: FSD's, docs/design.md "FSD":
            channels 64 / 64 / 64 / 128 / 256, stride 16, 18,034,048 parameters at 64 in).
        norm_cfg: mmdet3d norm config (FSD: BN1d, eps 1e-3, momentum 0.01; default our
            ``AnyBN1d``, the same layer that also trains on a one-voxel batch).
    """

    def __init__(self, *, in_channels: int = 64, voxel_size: Sequence[float] = (0.25, 0.25, 0.2),
                 point_cloud_range: Sequence[float] = (-80, -80, -2, 80, 80, 4),
                 sparse_shape: Optional[Sequence[int]] = None, base_channels: int = 64,
                 encoder_channels=((64,), (64, 64, 64), (64, 64, 64), (128, 128, 128),
                                   (256, 256, 256)),
                 encoder_paddings=((1,), (1, 1, 1), (1, 1, 1), ((0, 1, 1), 1, 1), (1, 1, 1)),
                 decoder_channels=((256, 256, 128), (128, 128, 64), (64, 64, 64), (64, 64, 64),
                                   (64, 64, 64)),
                 decoder_paddings=((1, 1), (1, 1), (1, 1), (1, 1), (1, 1)),
                 norm_cfg: Optional[dict] = None, init_cfg=None) -> None:
        shape = list(sparse_shape) if sparse_shape is not None else grid_shape(
            voxel_size, point_cloud_range)
        super().__init__(in_channels=in_channels, sparse_shape=shape,
                         norm_cfg=norm_cfg or dict(type='AnyBN1d', eps=1e-3, momentum=0.01),
                         base_channels=base_channels,
                         output_channels=decoder_channels[-1][-1],
                         encoder_channels=tuple(tuple(c) for c in encoder_channels),
                         encoder_paddings=tuple(tuple(p) for p in encoder_paddings),
                         decoder_channels=tuple(tuple(c) for c in decoder_channels),
                         decoder_paddings=tuple(tuple(p) for p in decoder_paddings),
                         init_cfg=init_cfg)
        del self.conv_out  # FSD has no dense output branch
        self.out_channels = int(decoder_channels[-1][-1])

    def forward(self, voxel_features: torch.Tensor, coors: torch.Tensor, batch_size: int,
                spatial_shape: Optional[Sequence[int]] = None) -> torch.Tensor:
        """``(V, out_channels)`` features of the input voxels (same order); ``spatial_shape``
        overrides the configured ``[Z, Y, X]`` (it must hold every coordinate)."""
        shape = list(spatial_shape) if spatial_shape is not None else self.sparse_shape
        x = SparseConvTensor(voxel_features, coors.int(), shape, batch_size)
        x = self.conv_input(x)
        skips = []
        for layer in self.encoder_layers:
            x = layer(x)
            skips.append(x)
        for i in range(self.stage_num, 0, -1):
            x = self.decoder_layer_forward(skips[i - 1], x, getattr(self, f'lateral_layer{i}'),
                                           getattr(self, f'merge_layer{i}'),
                                           getattr(self, f'upsample_layer{i}'))
        return x.features
