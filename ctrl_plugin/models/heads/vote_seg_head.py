"""``VoteSegHead``: FSD's per-point segmentation and centre voting (docs/design.md "FSD").

Points: ``xyz (P, 3)`` in the ego frame (metres) with sample index ``batch (P,)``; features
``(P, in_channels)`` (FSD: the voxel feature + offset to the voxel centre, 67). Outputs per
point one sigmoid logit per class (no background logit) and a 3-d vote per class, encoded as
``sign(d)·sqrt(|d|)`` of the offset ``d`` (metres) from the point to its object's gravity
centre (decoded ``v·|v|``). Targets: the class of the first GT box (LiDAR ``(x, y, z_bottom, l,
w, h, yaw)``, same frame) containing the point, else background (``num_classes``). Losses:
sigmoid focal (γ 3, α 0.8) over all points × classes, L1 on the votes of foreground points and
only for their GT class.
"""
from typing import List, NamedTuple, Optional, Sequence

import torch
from mmdet3d.registry import MODELS
from mmengine.model import BaseModule
from torch import nn

from ...geometry import points_in_boxes_index
from ..any_batch_norm import AnyBatchNorm1d


class SegOutput(NamedTuple):
    """``logits (P, C)`` and encoded ``votes (P, 3·C)`` (class ``c`` at ``3c … 3c+2``)."""

    logits: torch.Tensor
    votes: torch.Tensor


class SegTargets(NamedTuple):
    """``labels (P,)`` int64 (``num_classes`` = background) and encoded ``votes (P, 3)``
    (zeros for background points)."""

    labels: torch.Tensor
    votes: torch.Tensor


def encode_votes(offset: torch.Tensor) -> torch.Tensor:
    """``sign(d)·sqrt(|d|)`` per axis."""
    return torch.sign(offset) * offset.abs().sqrt()


def decode_votes(votes: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`encode_votes`: ``v·|v|`` (metres)."""
    return votes * votes.abs()


@MODELS.register_module()
class VoteSegHead(BaseModule):
    """Per-point segmentation + voting (see module docstring).

    Args:
        in_channels: per-point feature channels (FSD 67).
        hidden_channels: MLP widths, each Linear (no bias) → BatchNorm1d → ReLU (FSD (128, 128)).
        num_classes: foreground classes (3: Car, Pedestrian, Cyclist).
        loss_seg, loss_vote: loss configs (``MODELS``; default FSD's: sigmoid focal γ 3, α 0.8;
            L1, weight 1).
    """

    def __init__(self, *, in_channels: int = 67, hidden_channels: Sequence[int] = (128, 128),
                 num_classes: int = 3,
                 loss_seg: Optional[dict] = None, loss_vote: Optional[dict] = None,
                 init_cfg=None) -> None:
        super().__init__(init_cfg=init_cfg)
        layers, c = [], in_channels
        for h in hidden_channels:
            layers += [nn.Linear(c, h, bias=False), AnyBatchNorm1d(h, eps=1e-3, momentum=0.01),
                       nn.ReLU(inplace=True)]
            c = h
        self.mlp = nn.Sequential(*layers)
        self.conv_seg = nn.Linear(c, num_classes)
        self.voting = nn.Linear(c, 3 * num_classes)
        nn.init.normal_(self.conv_seg.weight, std=0.01)
        nn.init.zeros_(self.conv_seg.bias)
        self.num_classes = num_classes
        self.loss_seg = MODELS.build(loss_seg or dict(
            type='mmdet.FocalLoss', use_sigmoid=True, gamma=3.0, alpha=0.8, loss_weight=1.0))
        self.loss_vote = MODELS.build(loss_vote or dict(type='mmdet.L1Loss', loss_weight=1.0))

    def forward(self, feats: torch.Tensor) -> SegOutput:
        """Logits and encoded votes of every point."""
        x = self.mlp(feats)
        return SegOutput(self.conv_seg(x), self.voting(x))

    def get_targets(self, xyz: torch.Tensor, batch: torch.Tensor,
                    gt_boxes: List[torch.Tensor], gt_labels: List[torch.Tensor]) -> SegTargets:
        """Targets of the points of every sample ``b`` from its GT ``gt_boxes[b] (G, 7)`` and
        ``gt_labels[b] (G,)`` (labels outside ``[0, num_classes)`` are ignored)."""
        labels = torch.full((len(xyz),), self.num_classes, dtype=torch.int64,
                            device=xyz.device)
        votes = xyz.new_zeros((len(xyz), 3))
        for b, (boxes, lab) in enumerate(zip(gt_boxes, gt_labels)):
            keep = (lab >= 0) & (lab < self.num_classes)
            boxes, lab = boxes[keep].to(xyz), lab[keep]
            sel = torch.nonzero(batch == b).flatten()
            if not len(sel) or not len(boxes):
                continue
            box = points_in_boxes_index(xyz[sel], boxes)
            inside = box >= 0
            pts, hit = sel[inside], box[inside]
            labels[pts] = lab[hit].long()
            centre = boxes[hit, :3].clone()
            centre[:, 2] += boxes[hit, 5] / 2  # gravity centre
            votes[pts] = encode_votes(centre - xyz[pts])
        return SegTargets(labels, votes)

    def loss(self, out: SegOutput, targets: SegTargets) -> dict:
        """``loss_sem_seg`` (focal, mean over points × classes) and ``loss_vote`` (L1 on the
        foreground points' own-class votes)."""
        loss_seg = self.loss_seg(out.logits, targets.labels)
        fg = torch.nonzero(targets.labels < self.num_classes).flatten()
        if len(fg):
            cls = targets.labels[fg]
            cols = (3 * cls)[:, None] + torch.arange(3, device=cls.device)
            pred = out.votes[fg[:, None], cols]
            loss_vote = self.loss_vote(pred, targets.votes[fg])
        else:
            loss_vote = out.votes.sum() * 0.0
        return dict(loss_sem_seg=loss_seg, loss_vote=loss_vote)
