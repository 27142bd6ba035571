"""TrackSparseUNet: a spconv Sparse UNet over all points of a batch of tracks — and, built with
``unet=``, the voxel backbone FSD and the refiner share (the paper's refiner backbone is FSD's
Sparse UNet), so an FSD checkpoint's ``backbone.`` weights load into the refiner."""
from typing import NamedTuple, Optional
from typing import Sequence as Seq

import spconv.pytorch as spconv
import torch
from mmdet3d.registry import MODELS
from mmengine.model import BaseModule
from torch import nn

from ..any_batch_norm import AnyBatchNorm1d
from .voxelize import voxelize


class VoxelFeatures(NamedTuple):
    """Output of :meth:`TrackSparseUNet.forward_voxels`: ``features (V, F)`` of the non-empty
    voxels, their ``coords (V, 4)`` int32 ``(batch, z, y, x)``, ``point_voxel (P,)`` int64
    voxel of every point (−1: outside the range)."""

    features: torch.Tensor
    coords: torch.Tensor
    point_voxel: torch.Tensor


def _block(c_in: int, c_out: int, key: str) -> spconv.SparseSequential:
    return spconv.SparseSequential(spconv.SubMConv3d(c_in, c_out, 3, padding=1, bias=False,
                                                     indice_key=key),
                                   AnyBatchNorm1d(c_out, eps=1e-3, momentum=0.01), nn.ReLU())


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
        out_channels: per-point output channels (a Linear on the UNet's output; None: none,
            the UNet's own channels — FSD).
        voxel_encoder: with ``unet``: a voxel feature encoder config (``DynamicScatterVFE``;
            its ``in_channels``, ``voxel_size`` and ``point_cloud_range`` are set from this
            module's); None: the mean of the point features per voxel.
        unet: a UNet config (``SimpleSparseUNet``, FSD's exact UNet; ``in_channels`` and the
            geometry are set here) used instead of the built-in stages above
            (``base_channels`` / ``encoder_channels`` / ``decoder_channels`` are then unused).
            ``init_cfg=dict(type='Pretrained', checkpoint=FSD_CKPT, prefix='backbone.')``
            starts this module from an FSD checkpoint (encoder and UNet; the output Linear
            stays fresh).
    """

    def __init__(self, *, in_channels: int, voxel_size: Seq[float] = (0.2, 0.2, 0.2),
                 point_cloud_range: Seq[float] = (-256.0, -256.0, -4.0, 256.0, 256.0, 8.0),
                 base_channels: int = 64,
                 encoder_channels: Seq[Seq[int]] = ((64,), (64, 64, 64), (64, 64, 64),
                                                    (128, 128, 128), (256, 256, 256)),
                 decoder_channels: Seq[Seq[int]] = ((256, 256, 128), (128, 128, 64),
                                                    (64, 64, 64), (64, 64, 64), (64, 64, 64)),
                 out_channels: Optional[int] = 128, voxel_encoder: Optional[dict] = None,
                 unet: Optional[dict] = None, init_cfg=None) -> None:
        super().__init__(init_cfg=init_cfg)
        self.in_channels = int(in_channels)
        self.voxel_size = tuple(voxel_size)
        self.point_cloud_range = tuple(point_cloud_range)
        if unet is not None:
            self._build_shared(voxel_encoder, unet, out_channels)
            return
        if voxel_encoder is not None:
            raise ValueError('TrackSparseUNet: voxel_encoder needs unet=dict(type=...)')
        if out_channels is None:
            raise ValueError('TrackSparseUNet: out_channels=None needs unet=dict(type=...)')
        if len(decoder_channels) != len(encoder_channels):
            raise ValueError('decoder_channels needs one stage per encoder stage')
        self.unet = self.voxel_encoder = None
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
                    AnyBatchNorm1d(chans[0], eps=1e-3, momentum=0.01), nn.ReLU()))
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
                    AnyBatchNorm1d(c, eps=1e-3, momentum=0.01), nn.ReLU()))
            self.lateral.append(_block(enc_out[level], c_lat, f'subm{level}'))
            self.merge.append(spconv.SparseSequential(_block(c + c_lat, c_merge, f'subm{level}'),
                                                      _block(c_merge, c_out, f'subm{level}')))
            c = c_out
        self.out = nn.Linear(c, out_channels)
        self.out_channels = out_channels

    def _build_shared(self, voxel_encoder: Optional[dict], unet: dict,
                      out_channels: Optional[int]) -> None:
        geometry = dict(voxel_size=list(self.voxel_size),
                        point_cloud_range=list(self.point_cloud_range))
        c = self.in_channels
        self.voxel_encoder = None
        if voxel_encoder is not None:
            self.voxel_encoder = MODELS.build(dict(voxel_encoder, in_channels=c, **geometry))
            c = int(voxel_encoder.get('feat_channels', (64, 64))[-1])
        self.unet = MODELS.build(dict(unet, in_channels=c, **geometry))
        c = self.unet.out_channels
        self.out = nn.Linear(c, out_channels) if out_channels is not None else nn.Identity()
        self.out_channels = int(out_channels if out_channels is not None else c)

    def init_weights(self) -> None:
        """As mmengine's, but a ``Pretrained`` ``init_cfg`` with a ``prefix`` loads through
        :func:`~ctrl_plugin.utils.checkpoint.load_prefixed` after the children are
        initialised (mmengine's prefix loading drops the metadata spconv kernels need)."""
        cfg = self.init_cfg
        if not (isinstance(cfg, dict) and cfg.get('type') == 'Pretrained' and cfg.get('prefix')):
            super().init_weights()
            return
        from mmengine.logging import print_log

        from ...utils.checkpoint import load_prefixed
        self.init_cfg = None
        try:
            super().init_weights()
        finally:
            self.init_cfg = cfg
        got = load_prefixed(self, cfg['checkpoint'], cfg['prefix'])
        print_log(f'TrackSparseUNet: {got.loaded} tensors from {cfg["checkpoint"]} '
                  f'({cfg["prefix"]}*); kept as initialised: {", ".join(got.missing) or "none"}',
                  logger='current')

    def forward_voxels(self, points: torch.Tensor, batch: torch.Tensor, batch_size: int
                       ) -> VoxelFeatures:
        """UNet features of the voxels of ``points (P, C)`` (x, y, z metres first) of samples
        ``batch (P,)`` (needs ``unet=``; before the output Linear)."""
        if self.unet is None:
            raise ValueError('TrackSparseUNet.forward_voxels needs the module built with '
                             'unet=dict(type=...)')
        return self._voxel_features(points[:, :3], points, batch, batch_size)

    def _voxel_features(self, xyz: torch.Tensor, features: torch.Tensor, batch: torch.Tensor,
                        batch_size: int) -> VoxelFeatures:
        """Voxelise (voxel encoder, or the mean of ``features`` per voxel) and run the UNet
        (``unet``, or the built-in stages)."""
        if self.voxel_encoder is not None:
            vox = self.voxel_encoder(features, batch)
        else:
            vox = voxelize(xyz, features, batch, self.voxel_size, self.point_cloud_range)
        if vox.features.shape[0] == 0:
            width = self.unet.out_channels if self.unet is not None else self.out.in_features
            return VoxelFeatures(features.new_zeros((0, width)), vox.coords, vox.point_voxel)
        if self.unet is not None:
            feats = self.unet(vox.features, vox.coords, batch_size, vox.spatial_shape)
        else:
            feats = self._builtin_unet(vox, batch_size)
        return VoxelFeatures(feats, vox.coords, vox.point_voxel)

    def _builtin_unet(self, vox, batch_size: int) -> torch.Tensor:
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
        return x.features

    def forward(self, xyz: torch.Tensor, features: torch.Tensor, batch: torch.Tensor,
                batch_size: int) -> torch.Tensor:
        """Per-point features ``(P, out_channels)`` (zeros for points outside the range);
        ``features`` hold x, y, z first when a voxel encoder is used."""
        vox = self._voxel_features(xyz, features, batch, batch_size)
        out = features.new_zeros((features.shape[0], self.out_channels))
        inside = vox.point_voxel >= 0
        if vox.features.shape[0]:
            out[inside] = self.out(vox.features)[vox.point_voxel[inside]]
        return out
