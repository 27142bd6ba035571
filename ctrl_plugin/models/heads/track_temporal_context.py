"""TrackTemporalContext: per proposal, what the neighbouring proposals of its track say.

An extension of the paper's head (which sees other frames only through their points): for
proposal ``i`` it reads the ``2·window + 1`` proposals around it in its track (positions
``i − window … i + window``), each described by the neighbour's pooled point embedding
(projected), its box coded relative to proposal ``i`` (the regression target's space, see
:func:`~ctrl_plugin.models.task_modules.temporal_neighbours.relative_boxes`), the frame gap
``0.1 · Δframe``, its score and whether the tracker observed it (a detection) or predicted it.
A shared MLP runs on every pair; mean- and max-pooling over the neighbours, plus the max over
the whole track of the projected embeddings, form the context ``features (F, 3 · channels)``
that the head's classification and regression MLPs read next to the proposal's own
embedding; the track-wide max tells a proposal whether its track was ever well observed.
Besides, ``box_mean (F, 18)`` is the plain mean of the neighbours' relative boxes (9 values,
the proposal itself excluded) over all neighbours and over the observed ones only: the head
adds a linear map of it to its box residual, so temporal averaging of boxes (what smoothing
does) is available from the first step and the learned parts correct what it cannot.
"""
from typing import NamedTuple

import torch
from mmdet3d.registry import MODELS
from mmengine.model import BaseModule
from torch import nn

from ..segment_ops import segment_max, segment_mean
from ..task_modules.temporal_neighbours import relative_boxes, temporal_neighbours

_PAIR_GEOMETRY = 9 + 4  # relative box (9), frame gap, score, observed flag, is-self flag


class TemporalContext(NamedTuple):
    """Output of :class:`TrackTemporalContext` for ``F`` proposals."""

    features: torch.Tensor  #: ``(F, 3 · channels)`` learned context
    box_mean: torch.Tensor  #: ``(F, 18)`` mean relative box of all / observed neighbours


@MODELS.register_module()
class TrackTemporalContext(BaseModule):
    """Temporal context of proposals within their tracks (see module docstring).

    Args:
        in_channels: channels of the proposal embeddings (the head's PointNet output).
        channels: width of the pair MLP; the output has ``3 · channels``.
        window: neighbours on each side, in proposal positions (≈ frames) of the track.

    Attributes:
        out_channels: channels of ``features`` (``3 · channels``).
        box_channels: channels of ``box_mean`` (18).
    """

    def __init__(self, *, in_channels: int, channels: int = 64, window: int = 8,
                 init_cfg=None) -> None:
        super().__init__(init_cfg=init_cfg)
        self.window = int(window)
        self.project = nn.Linear(in_channels, channels)
        self.pair_mlp = nn.Sequential(
            nn.Linear(channels + _PAIR_GEOMETRY, channels), nn.LayerNorm(channels), nn.ReLU(),
            nn.Linear(channels, channels), nn.LayerNorm(channels), nn.ReLU())
        self.out_channels = 3 * channels
        self.box_channels = 18

    def forward(self, embed: torch.Tensor, proposals: torch.Tensor,
                proposal_batch: torch.Tensor, proposal_frame: torch.Tensor,
                proposal_scores: torch.Tensor,
                proposal_observed: torch.Tensor) -> TemporalContext:
        """Context of ``F`` proposals with embeddings ``(F, C)``; ``proposal_observed (F,)``
        bool: the box is a detection (not a motion-model prediction)."""
        num = embed.shape[0]
        if num == 0:
            return TemporalContext(embed.new_zeros((0, self.out_channels)),
                                   embed.new_zeros((0, self.box_channels)))
        pairs = temporal_neighbours(proposal_batch, self.window)
        c, n = pairs.centre, pairs.neighbour
        proj = self.project(embed)
        rel = relative_boxes(proposals.detach(), c, n)
        geo = torch.cat([
            rel,
            0.1 * (proposal_frame[n] - proposal_frame[c]).to(embed.dtype)[:, None],
            proposal_scores[n][:, None], proposal_observed[n].to(embed.dtype)[:, None],
            (pairs.step == 0).to(embed.dtype)[:, None]], dim=1)
        h = self.pair_mlp(torch.cat([proj[n], geo], dim=1))
        tracks = int(proposal_batch.max()) + 1
        track_max = segment_max(proj, proposal_batch, tracks)[proposal_batch]
        others = (pairs.step != 0).to(rel.dtype)[:, None]
        seen = others * proposal_observed[n].to(rel.dtype)[:, None]
        box_mean = torch.cat([segment_mean(rel, c, num, others),
                              segment_mean(rel, c, num, seen)], dim=1)
        return TemporalContext(torch.cat([segment_mean(h, c, num), segment_max(h, c, num),
                                          track_max], dim=1), box_mean)
