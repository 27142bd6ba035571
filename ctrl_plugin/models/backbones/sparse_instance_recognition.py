"""``SparseInstanceRecognition`` (SIR): FSD's per-cluster point encoder (docs/design.md "FSD").

Input per (class-duplicated) foreground point: ``points (N, 5)`` (x, y, z metres in the ego
frame, then the point features), ``feats (N, F)`` (FSD: seg logits 3 + raw votes 9 + seg
features 67 = 79), ``f_cluster (N, 3)`` = xyz minus its cluster centre (the mean of the
cluster's voted centres, metres) and ``cluster (N,)`` int64 in ``[0, K)``. Each of the blocks:
input = [xyz / (20, 20, 4), other point channels, previous features]; a relative-position
gate MLP(f_cluster / 10) (3 → 16 → 32 → C_in, Linear no bias + LayerNorm + GELU) multiplied
element-wise onto it; Linear → LN → GELU → per-cluster max, concatenated back to each point,
Linear → LN → GELU → per-cluster max. A block's cluster feature is its two pooled vectors;
the output is their concatenation over the blocks (``(K, 2 · 128 · blocks)``, FSD 768) and the
last block's point features (``(N, 128)``). Group-by in plain torch (CPU and CUDA).
"""
from typing import NamedTuple, Sequence

import torch
from mmdet3d.registry import MODELS
from mmengine.model import BaseModule
from torch import nn

from ..layers import linear_blocks
from ..segment_ops import segment_max


def _mlp(dims: Sequence[int]) -> nn.Sequential:
    return linear_blocks(dims, 'gelu', norm_eps=1e-3)


class SIROutput(NamedTuple):
    """``cluster_feats (K, D)`` and ``point_feats (N, C)``."""

    cluster_feats: torch.Tensor
    point_feats: torch.Tensor


class SIRBlock(nn.Module):
    """One SIR block: ``gate_channels`` → 16 → 32 → ``in_channels`` relative-position gate,
    then two Linear → LN → GELU layers with per-group max (shared by SIR and FSD's RoI head,
    whose gate reads the 13 RoI geometry channels)."""

    def __init__(self, in_channels: int, channels: int, gate_channels: int = 3) -> None:
        super().__init__()
        self.rel_mlp = _mlp([gate_channels, 16, 32, in_channels])
        self.first = _mlp([in_channels, channels])
        self.second = _mlp([2 * channels, channels])

    def forward(self, x: torch.Tensor, rel: torch.Tensor, group: torch.Tensor, k: int):
        """``x (N, in)`` gated by MLP(``rel`` / 10), grouped by ``group (N,)`` into ``k``;
        returns ``(pooled (k, 2·channels), point features (N, channels))``."""
        x = x * self.rel_mlp(rel / 10.0)
        h1 = self.first(x)
        p1 = segment_max(h1, group, k)
        h2 = self.second(torch.cat([h1, p1.index_select(0, group)], dim=1))
        p2 = segment_max(h2, group, k)
        return torch.cat([p1, p2], dim=1), h2


@MODELS.register_module()
class SparseInstanceRecognition(BaseModule):
    """SIR (see module docstring).

    Args:
        in_channels: block input widths (FSD 1 frame: (84, 133, 133) = 5 + 79, 5 + 128; with
            the time channel (85, 134, 134)).
        point_channels: raw point channels (xyz first; FSD 5).
        channels: block width (FSD 128).
        xyz_normalizer: divisors of x, y, z in the block input (FSD (20, 20, 4)).
    """

    def __init__(self, *, in_channels: Sequence[int] = (84, 133, 133), point_channels: int = 5,
                 channels: int = 128, xyz_normalizer: Sequence[float] = (20.0, 20.0, 4.0),
                 init_cfg=None) -> None:
        super().__init__(init_cfg=init_cfg)
        for k, c in enumerate(in_channels[1:], 1):
            if c != point_channels + channels:
                raise ValueError(f'in_channels[{k}] = {c}: blocks after the first take '
                                 f'point_channels + channels = {point_channels + channels}')
        self.blocks = nn.ModuleList(SIRBlock(c, channels) for c in in_channels)
        self.point_channels = point_channels
        self.register_buffer('xyz_normalizer', torch.tensor(xyz_normalizer), persistent=False)

    def forward(self, points: torch.Tensor, feats: torch.Tensor, f_cluster: torch.Tensor,
                cluster: torch.Tensor, num_clusters: int) -> SIROutput:
        """Encode the points of ``num_clusters`` clusters."""
        base = torch.cat([points[:, :3] / self.xyz_normalizer.to(points), points[:, 3:]], 1)
        prev, pooled = feats, []
        for block in self.blocks:
            cf, prev = block(torch.cat([base, prev], dim=1), f_cluster, cluster, num_clusters)
            pooled.append(cf)
        return SIROutput(torch.cat(pooled, dim=1), prev)
