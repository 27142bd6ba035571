"""TrackSparseUNet: a spconv Sparse UNet over all points of a batch of tracks."""
from typing import Sequence as Seq

import spconv.pytorch as spconv
import torch
from mmdet3d.registry import MODELS
from mmengine.model import BaseModule
from torch import nn

from .voxelize import voxelize


def _block(c_in: int, c_out: int, key: str) -> spconv.SparseSequential:
    return spconv.SparseSequential(spconv.SubMConv3d(c_in, c_out, 3, padding=1, bias=False,
                                                     indice_key=key),
                                   nn.BatchNorm1d(c_out, eps=1e-3, momentum=0.01), nn.ReLU())


@MODELS.register_module()
class TrackSparseUNet(BaseModule):
    """Voxelise track points, run a Sparse UNet, return per-point features.

    Points of a whole track are in its reference pose (metres); each track of the batch is a
    separate spconv batch element.

    Args:
        in_channels: point feature channels fed to the voxels (mean per voxel).
        voxel_size: ``(x, y, z)`` metres (paper / official code 0.2 m).
        point_cloud_range: ``(x0, y0, z0, x1, y1, z1)`` metres (paper: ±256 m in x/y).
        base_channels: channels after the input convolution.
        encoder_channels: per stage, the channels of its convolutions; stages after the first
            start with a stride-2 sparse convolution (aggressive down-sampling).
        decoder_channels: per stage from the deepest, ``(lateral, merge, out)`` channels; the
            lateral branch reads the encoder skip of the same level; inverse convolutions go
            up one level between stages.
        out_channels: per-point output channels.
    """

    def __init__(self, *, in_channels: int, voxel_size: Seq[float] = (0.2, 0.2, 0.2),
                 point_cloud_range: Seq[float] = (-256.0, -256.0, -4.0, 256.0, 256.0, 8.0),
                 base_channels: int = 64,
                 encoder_channels: Seq[Seq[int]] = ((64,), (64, 64, 64), (64, 64, 64),
                                                    (128, 128, 128), (256, 256, 256)),
                 decoder_channels: Seq[Seq[int]] = ((256, 256, 128), (128, 128, 64),
                                                    (64, 64, 64), (64, 64, 64), (64, 64, 64)),
                 out_channels: int = 128, init_cfg=None) -> None:
        super().__init__(init_cfg=init_cfg)
        if len(decoder_channels) != len(encoder_channels):
            raise ValueError('decoder_channels needs one stage per encoder stage')
        self.in_channels = int(in_channels)
        self.voxel_size = tuple(voxel_size)
        self.point_cloud_range = tuple(point_cloud_range)
        self.input_conv = _block(in_channels, base_channels, 'subm0')
        self.down = nn.ModuleList()
        self.enc = nn.ModuleList()
        c = base_channels
        enc_out = []
        for i, chans in enumerate(encoder_channels):
            if i > 0:
                self.down.append(spconv.SparseSequential(
                    spconv.SparseConv3d(c, chans[0], 3, stride=2, padding=1, bias=False,
                                        indice_key=f'down{i}'),
                    nn.BatchNorm1d(chans[0], eps=1e-3, momentum=0.01), nn.ReLU()))
                c = chans[0]
            layers = []
            for c_next in chans:
                layers.append(_block(c, c_next, f'subm{i}'))
                c = c_next
            self.enc.append(spconv.SparseSequential(*layers))
            enc_out.append(c)
        self.up = nn.ModuleList()
        self.lateral = nn.ModuleList()
        self.merge = nn.ModuleList()
        levels = len(encoder_channels)
        for j, (c_lat, c_merge, c_out) in enumerate(decoder_channels):
            level = levels - 1 - j
            if j > 0:
                self.up.append(spconv.SparseSequential(
                    spconv.SparseInverseConv3d(c, c, 3, bias=False,
                                               indice_key=f'down{level + 1}'),
                    nn.BatchNorm1d(c, eps=1e-3, momentum=0.01), nn.ReLU()))
            self.lateral.append(_block(enc_out[level], c_lat, f'subm{level}'))
            self.merge.append(spconv.SparseSequential(_block(c + c_lat, c_merge, f'subm{level}'),
                                                      _block(c_merge, c_out, f'subm{level}')))
            c = c_out
        self.out = nn.Linear(c, out_channels)
        self.out_channels = out_channels

    def forward(self, xyz: torch.Tensor, features: torch.Tensor, batch: torch.Tensor,
                batch_size: int) -> torch.Tensor:
        """Per-point features ``(P, out_channels)`` (zeros for points outside the range)."""
        vox = voxelize(xyz, features, batch, self.voxel_size, self.point_cloud_range)
        if vox.features.shape[0] == 0:
            return xyz.new_zeros((xyz.shape[0], self.out_channels))
        x = spconv.SparseConvTensor(vox.features, vox.coords, vox.spatial_shape, batch_size)
        x = self.input_conv(x)
        skips = []
        for i, stage in enumerate(self.enc):
            if i > 0:
                x = self.down[i - 1](x)
            x = stage(x)
            skips.append(x)
        levels = len(self.enc)
        for j in range(levels):
            level = levels - 1 - j
            if j > 0:
                x = self.up[j - 1](x)
            lat = self.lateral[j](skips[level])
            x = x.replace_feature(torch.cat([x.features, lat.features], dim=1))
            x = self.merge[j](x)
        voxel_feats = self.out(x.features)
        out = voxel_feats.new_zeros((xyz.shape[0], self.out_channels))
        inside = vox.point_voxel >= 0
        out[inside] = voxel_feats[vox.point_voxel[inside]]
        return out
