"""TrackRefineHead: per proposal, a PointNet over the points of all frames of its track.

Shape shorthand: P points of the batch, F proposals of the batch, K (point, proposal) pairs,
C channels. All coordinates in the tracks' reference poses (metres).

Grouping: a point of track b belongs to proposal i of the same track when it lies inside the
proposal expanded by ``roi_margin`` metres (every frame of the track, not just the
proposal's own); at most ``max_points_per_roi`` random pairs per proposal are kept (a fixed
seed per track at inference, so a track's result does not depend on its batch). Pair
features: the backbone's point features, the point in the proposal's box frame normalised
by ``(l, w, h)`` (3), a flag "point from the proposal's own frame", the time difference
``0.01 · (point frame − proposal frame)`` and the proposal score. ``num_blocks`` PointNet
blocks (linear + LayerNorm + ReLU on pairs, max-pool per proposal, the pooled vector
concatenated back) are followed by a final max-pool and two MLPs: a classification logit
(target: the assigner's soft ``q``, binary cross entropy) and the box residual
(:mod:`~ctrl_plugin.models.task_modules.box_coder`, L1 on positive proposals).
``loss = cls_weight · L_cls + reg_weight · L_reg`` (paper: 1 and 2).

Optional ``track_context`` (our extension, off by default = the paper's head): a module such
as :class:`~ctrl_plugin.models.heads.TrackTemporalContext` whose output is concatenated to
each proposal embedding before the two MLPs, so that a proposal's score and box also read the
neighbouring proposals of its track; a linear map of its ``box_mean`` (zero at
initialisation) is added to the box residual. The last regression layer starts near zero
(refined box ≈ proposal at initialisation).
"""
from typing import Dict, NamedTuple, Optional
from typing import Sequence as Seq

import torch
from mmdet3d.registry import MODELS
from mmengine.model import BaseModule
from torch import nn
from torch.nn import functional as F

from ...geometry import point_box_pairs
from ..segment_ops import segment_max
from ..task_modules.box_coder import decode, encode


class RoiPairs(NamedTuple):
    """Grouping result: ``point_idx (K,)``, ``roi_idx (K,)`` (int64)."""

    point_idx: torch.Tensor
    roi_idx: torch.Tensor


def _by_track(batch: torch.Tensor, num_tracks: int):
    order = torch.argsort(batch, stable=True)
    ends = torch.cumsum(torch.bincount(batch, minlength=num_tracks), 0).tolist()
    starts = [0] + ends[:-1]
    return [order[a:b] for a, b in zip(starts, ends)]


def group_points(xyz: torch.Tensor, point_batch: torch.Tensor, proposals: torch.Tensor,
                 proposal_batch: torch.Tensor, margin: float, max_points: int,
                 generator: torch.Generator = None, seed: Optional[int] = None) -> RoiPairs:
    """Pairs of (point, proposal) of the same track with the point inside the proposal grown
    by ``margin`` m on each side; at most ``max_points`` random pairs per proposal.

    Each track is grouped on its own (points are never compared with another track's boxes),
    so a track's pairs do not depend on the other tracks of the batch. The random choice
    among a proposal's pairs draws from ``generator`` (or torch's global generator); with
    ``seed`` each track instead draws from its own generator seeded with ``seed``, so the
    choice is also independent of the batch (used at inference).

    Args:
        xyz: ``(P, 3)`` points; point_batch: ``(P,)`` track index of each point.
        proposals: ``(F, 7)`` boxes; proposal_batch: ``(F,)`` track index of each proposal.
        margin: metres added on each side of every proposal.
        max_points: pairs kept per proposal (0: all).
    """
    empty = torch.zeros(0, dtype=torch.long, device=xyz.device)
    if xyz.shape[0] == 0 or proposals.shape[0] == 0:
        return RoiPairs(empty, empty)
    boxes = proposals.detach().clone()
    boxes[:, 3:6] += 2 * margin
    boxes[:, 2] -= margin
    num_tracks = int(max(point_batch.max(), proposal_batch.max())) + 1
    pis, ris = [], []
    for pidx, ridx in zip(_by_track(point_batch.long(), num_tracks),
                          _by_track(proposal_batch.long(), num_tracks)):
        if pidx.numel() == 0 or ridx.numel() == 0:
            continue
        pairs = point_box_pairs(xyz[pidx].detach(), boxes[ridx])
        pi, ri = pairs.point_idx, pairs.box_idx  # local to the track
        if pi.numel() and max_points:
            gen = generator
            if seed is not None:
                gen = torch.Generator().manual_seed(int(seed))
            key = torch.rand(pi.numel(), generator=gen).to(pi.device)
            order = torch.argsort(ri.to(key.dtype) * 2 + key)  # by proposal, random inside
            pi, ri = pi[order], ri[order]
            first = torch.searchsorted(ri, ri)
            keep = (torch.arange(ri.numel(), device=ri.device) - first) < max_points
            pi, ri = pi[keep], ri[keep]
        pis.append(pidx[pi])
        ris.append(ridx[ri])
    if not pis:
        return RoiPairs(empty, empty)
    return RoiPairs(torch.cat(pis), torch.cat(ris))


@MODELS.register_module()
class TrackRefineHead(BaseModule):
    """Proposal head of the track-centric refiner (see module docstring).

    Args:
        in_channels: backbone point-feature channels.
        channels: channels of each PointNet block (its output is pooled and concatenated back,
            so the next block sees twice as many).
        num_blocks: PointNet blocks (paper: 6).
        mlp_channels: hidden channels of the classification and regression MLPs.
        roi_margin: expansion of each proposal for grouping, metres per side (paper: 0.5).
        max_points_per_roi: pairs kept per proposal.
        cls_weight, reg_weight: loss weights (paper: 1, 2).
        dropout: dropout of the MLPs.
        track_context: optional config of a context module (``MODELS``) built with
            ``in_channels=channels``; ``None``: the paper's head.
    """

    def __init__(self, *, in_channels: int, channels: int = 128, num_blocks: int = 6,
                 mlp_channels: Seq[int] = (256, 256), roi_margin: float = 0.5,
                 max_points_per_roi: int = 512, cls_weight: float = 1.0, reg_weight: float = 2.0,
                 dropout: float = 0.1, track_context: Optional[dict] = None,
                 init_cfg=None) -> None:
        super().__init__(init_cfg=init_cfg)
        self.roi_margin, self.max_points = roi_margin, max_points_per_roi
        self.cls_weight, self.reg_weight = cls_weight, reg_weight
        self.blocks = nn.ModuleList()
        c_in = in_channels + 6  # + local (3), own-frame flag, time difference, score
        for _ in range(num_blocks):
            self.blocks.append(nn.Sequential(nn.Linear(c_in, channels), nn.LayerNorm(channels),
                                             nn.ReLU()))
            c_in = 2 * channels
        self.embed_channels = channels
        self.track_context = self.box_skip = None
        c_head = channels
        if track_context is not None:
            self.track_context = MODELS.build(dict(track_context, in_channels=channels))
            c_head += self.track_context.out_channels
            self.box_skip = nn.Linear(self.track_context.box_channels, 7)
            nn.init.zeros_(self.box_skip.weight)
            nn.init.zeros_(self.box_skip.bias)

        def mlp(out: int) -> nn.Sequential:
            layers, c = [], c_head
            for h in mlp_channels:
                layers += [nn.Linear(c, h), nn.LayerNorm(h), nn.GELU(), nn.Dropout(dropout)]
                c = h
            return nn.Sequential(*layers, nn.Linear(c, out))

        self.cls_mlp = mlp(1)
        self.reg_mlp = mlp(7)
        nn.init.normal_(self.reg_mlp[-1].weight, std=1e-3)
        nn.init.zeros_(self.reg_mlp[-1].bias)

    def forward(self, point_feats: torch.Tensor, xyz: torch.Tensor, point_batch: torch.Tensor,
                point_frame: torch.Tensor, proposals: torch.Tensor,
                proposal_batch: torch.Tensor, proposal_frame: torch.Tensor,
                proposal_scores: torch.Tensor,
                proposal_source: Optional[torch.Tensor] = None) -> Dict[str, torch.Tensor]:
        """``{'cls_logit': (F,), 'reg_delta': (F, 7), 'num_points': (F,)}``.

        ``proposal_source (F,)``: :class:`~ctrl_plugin.structures.TrackSource` values (read
        by the track context only; missing = all observed)."""
        num = proposals.shape[0]
        pairs = group_points(xyz, point_batch, proposals, proposal_batch, self.roi_margin,
                             self.max_points, seed=None if self.training else 0)
        pi, ri = pairs.point_idx, pairs.roi_idx
        box = proposals[ri]
        d = xyz[pi] - box[:, :3]
        d[:, 2] -= box[:, 5] / 2
        cos, sin = torch.cos(box[:, 6]), torch.sin(box[:, 6])
        local = torch.stack([(d[:, 0] * cos + d[:, 1] * sin) / box[:, 3],
                             (-d[:, 0] * sin + d[:, 1] * cos) / box[:, 4], d[:, 2] / box[:, 5]],
                            dim=1)
        same = (point_frame[pi] == proposal_frame[ri]).to(xyz.dtype)[:, None]
        dt = 0.01 * (point_frame[pi] - proposal_frame[ri]).to(xyz.dtype)[:, None]
        x = torch.cat([point_feats[pi], local, same, dt, proposal_scores[ri][:, None]], dim=1)
        pooled = x.new_zeros((num, self.embed_channels))
        for block in self.blocks:
            h = block(x)
            pooled = segment_max(h, ri, num) if ri.numel() else pooled
            x = torch.cat([h, pooled[ri]], dim=1)
        feat, skip = pooled, 0.0
        if self.track_context is not None:
            observed = (torch.zeros_like(proposal_frame) if proposal_source is None
                        else proposal_source) == 0
            ctx = self.track_context(pooled, proposals, proposal_batch, proposal_frame,
                                     proposal_scores, observed)
            feat = torch.cat([pooled, ctx.features], dim=1)
            skip = self.box_skip(ctx.box_mean)
        return dict(cls_logit=self.cls_mlp(feat).squeeze(1),
                    reg_delta=self.reg_mlp(feat) + skip,
                    num_points=torch.bincount(ri, minlength=num))

    def loss(self, out: Dict[str, torch.Tensor], proposals: torch.Tensor,
             cls_target: torch.Tensor, reg_target: torch.Tensor,
             assigned_gt: torch.Tensor) -> Dict[str, torch.Tensor]:
        """``loss_cls`` (BCE with the soft target) and ``loss_reg`` (L1 of residuals on
        positives; 0 without positives), already weighted."""
        loss_cls = F.binary_cross_entropy_with_logits(out['cls_logit'], cls_target)
        pos = assigned_gt >= 0
        if pos.any():
            target = encode(reg_target[pos], proposals[pos])
            loss_reg = F.l1_loss(out['reg_delta'][pos], target, reduction='none').sum(1).mean()
        else:
            loss_reg = out['reg_delta'].sum() * 0.0
        return dict(loss_cls=self.cls_weight * loss_cls, loss_reg=self.reg_weight * loss_reg)

    @staticmethod
    def decode(out: Dict[str, torch.Tensor], proposals: torch.Tensor):
        """Refined boxes ``(F, 7)`` and scores ``(F,)`` (sigmoid of the logit)."""
        return decode(out['reg_delta'], proposals), torch.sigmoid(out['cls_logit'])
