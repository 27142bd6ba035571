"""``GroupCorrectionHead``: FSD's second stage (docs/design.md "FSD") — the network on the points
gathered in each enlarged RoI (:func:`~ctrl_plugin.geometry.gather_roi_points`) and the RoI box
coder; plain torch, CPU and CUDA.

RoIs are LiDAR boxes ``(x, y, z_bottom, l, w, h, yaw)`` (ego frame, metres, radians). Per
(point, RoI) pair the 13 geometry channels are the point's RoI-frame coordinates, its distances
to the six faces, the margin flag and the point minus the RoI's bottom centre (ego axes). Six
SIR blocks grouped by RoI (gate on geometry / 10; block input = [xyz / (20, 20, 4), other point
channels, previous features (the 195 RoI-stage point features first), geometry / 10]) give a
1536-d RoI feature (the 12 pooled vectors); ``cls`` and ``reg`` MLPs (Linear no bias + LN +
GELU + Dropout 0.1, last Linear with bias) give a score logit and 7 box deltas. RoIs without
points get zeros and ``non_empty`` False.

Flip classifier (ours, off by default; FSD has none): the deltas fold the heading into a half
turn around the RoI's, so the way a box points is the first stage's. With
``flip_classifier=True`` a third MLP of the same widths gives one logit per RoI, "the object
points the other way" (:func:`roi_flip_target`: the GT heading is more than π/2 from the
RoI's), trained on the positives; decoding turns the box by π where the logit is > 0. In the
RoI frame the points show which end is which (a car's cabin sits back, earlier sweeps trail),
the cue the first stage has to find in ego axes. With ``flip_detach=True`` the flip MLP reads the
RoI feature with its gradient stopped: the flip loss trains that MLP only, so the shared blocks,
``cls`` and ``reg`` learn as without it.

Box deltas (:func:`encode_roi_deltas`, mmdet3d's ``DeltaXYZWLHRBBoxCoder`` in the RoI's
canonical frame): the GT's bottom centre is moved into the RoI frame (minus the RoI bottom
centre, rotated by −yaw), the heading difference folded into (−π/2, π/2] (a π flip of the GT),
then ``(dx/diag, dy/diag, Δz_centre/h_roi, log l/l_roi, log w/w_roi, log h/h_roi, Δyaw)`` with
``diag = √(l_roi² + w_roi²)``.
"""
import math
from typing import NamedTuple, Optional, Sequence

import torch
from mmdet3d.registry import MODELS
from mmengine.model import BaseModule
from torch import nn

from ...geometry import box_corners_3d, wrap_yaw
from ...geometry.roi_points import RoIPointPairs, to_roi_frame
from ..backbones.sparse_instance_recognition import SIRBlock
from ..layers import linear_blocks


def _heading_offset(gt: torch.Tensor, rois: torch.Tensor) -> torch.Tensor:
    """``(R,)`` GT heading minus its RoI's, wrapped into [−π, π)."""
    return wrap_yaw(gt[:, 6] - rois[:, 6])


def _points_back(dyaw: torch.Tensor) -> torch.Tensor:
    """``(R,)`` bool: a wrapped heading offset beyond a quarter turn (the flip rule)."""
    return dyaw.abs() > math.pi / 2


def roi_flip_target(gt: torch.Tensor, rois: torch.Tensor) -> torch.Tensor:
    """``(R,)`` bool: the ``(R, 7)`` GT heading is more than π/2 from its ``(R, 7)`` RoI's
    (the π turn :func:`encode_roi_deltas` folds away)."""
    return _points_back(_heading_offset(gt, rois))


def encode_roi_deltas(gt: torch.Tensor, rois: torch.Tensor) -> torch.Tensor:
    """``(R, 7)`` GT boxes against their ``(R, 7)`` RoIs → ``(R, 7)`` deltas."""
    dyaw = _heading_offset(gt, rois)
    dyaw = torch.where(_points_back(dyaw), dyaw - torch.sign(dyaw) * math.pi, dyaw)
    local = to_roi_frame(gt[:, :3], rois, origin='bottom')
    diag = torch.hypot(rois[:, 3], rois[:, 4])
    z = (local[:, 2] + gt[:, 5] / 2 - rois[:, 5] / 2) / rois[:, 5]
    return torch.stack([local[:, 0] / diag, local[:, 1] / diag, z,
                        torch.log(gt[:, 3] / rois[:, 3]), torch.log(gt[:, 4] / rois[:, 4]),
                        torch.log(gt[:, 5] / rois[:, 5]), dyaw], 1)


def decode_roi_deltas(deltas: torch.Tensor, rois: torch.Tensor,
                      flip: Optional[torch.Tensor] = None) -> torch.Tensor:
    """Inverse of :func:`encode_roi_deltas` (the heading as RoI yaw + Δyaw); ``flip (R,)``
    bool turns those boxes by π (heading wrapped into [−π, π))."""
    diag = torch.hypot(rois[:, 3], rois[:, 4])
    size = rois[:, 3:6] * torch.exp(deltas[:, 3:6])
    lx, ly = deltas[:, 0] * diag, deltas[:, 1] * diag
    lz = deltas[:, 2] * rois[:, 5] + rois[:, 5] / 2 - size[:, 2] / 2
    c, s = torch.cos(rois[:, 6]), torch.sin(rois[:, 6])
    xyz = torch.stack([rois[:, 0] + lx * c - ly * s, rois[:, 1] + lx * s + ly * c,
                       rois[:, 2] + lz], 1)
    yaw = rois[:, 6] + deltas[:, 6]
    if flip is not None:
        yaw = wrap_yaw(yaw + flip.to(yaw) * math.pi)
    return torch.cat([xyz, size, yaw[:, None]], 1)


def corner_loss(pred: torch.Tensor, gt: torch.Tensor, delta: float = 1.0) -> torch.Tensor:
    """``(N,)`` FSD's corner loss (vehicle positives): per box the mean over the 8 corners of
    the Huber loss (``delta`` metres) of the distance between the predicted and GT corners, the
    GT taken as it is or turned by π, whichever is closer per corner."""
    flipped = gt.clone()
    flipped[:, 6] = flipped[:, 6] + math.pi
    pc = box_corners_3d(pred)
    d = torch.minimum((pc - box_corners_3d(gt)).norm(dim=2),
                      (pc - box_corners_3d(flipped)).norm(dim=2))
    huber = torch.where(d < delta, 0.5 * d * d, delta * (d - 0.5 * delta))
    return huber.mean(dim=1)


def roi_geometry(xyz: torch.Tensor, rois: torch.Tensor, pairs: RoIPointPairs) -> torch.Tensor:
    """``(K, 13)`` head geometry of the pairs: local xyz, six face distances, margin flag,
    point minus the RoI bottom centre."""
    g = pairs.geometry
    rel = xyz[pairs.point_idx] - rois[pairs.roi_idx, :3]
    return torch.cat([g[:, 3:6], g[:, 6:12], g[:, 12:13], rel], 1)


class RoIHeadOutput(NamedTuple):
    """``cls (R,)`` logits, ``reg (R, 7)`` deltas, ``non_empty (R,)`` bool, ``flip (R,)``
    flip logits (None without the flip classifier)."""

    cls: torch.Tensor
    reg: torch.Tensor
    non_empty: torch.Tensor
    flip: Optional[torch.Tensor] = None


@MODELS.register_module()
class GroupCorrectionHead(BaseModule):
    """FSD's RoI head network (see module docstring).

    Args:
        point_channels: raw point channels (xyz first; FSD 5).
        feat_channels: RoI-stage point features (FSD 195 = SIR 128 + seg 67).
        channels: block width (FSD 128); blocks: number of SIR blocks (FSD 6).
        hidden: cls / reg MLP widths (FSD (512, 512)); dropout: their dropout (FSD 0.1).
        xyz_normalizer: divisors of x, y, z in the block input (FSD (20, 20, 4)).
        flip_classifier: add the flip logit (ours; module docstring). Off: FSD's head.
        flip_detach: stop the flip loss's gradient at the RoI feature (module docstring);
            needs ``flip_classifier=True`` (ValueError otherwise: it would change nothing).
    """

    def __init__(self, *, point_channels: int = 5, feat_channels: int = 195,
                 channels: int = 128, blocks: int = 6, hidden: Sequence[int] = (512, 512),
                 dropout: float = 0.1, xyz_normalizer: Sequence[float] = (20.0, 20.0, 4.0),
                 flip_classifier: bool = False, flip_detach: bool = False,
                 init_cfg=None) -> None:
        super().__init__(init_cfg=init_cfg)
        if flip_detach and not flip_classifier:
            raise ValueError('GroupCorrectionHead: flip_detach=True needs flip_classifier=True '
                             '(without the flip logit there is no flip gradient to stop)')
        widths = [point_channels + feat_channels + 13] + [point_channels + channels + 13] * (
            blocks - 1)
        self.blocks = nn.ModuleList(SIRBlock(c, channels, gate_channels=13) for c in widths)
        roi = 2 * channels * blocks
        self.cls = linear_blocks([roi, *hidden], 'gelu', dropout=dropout, out=1)
        self.reg = linear_blocks([roi, *hidden], 'gelu', dropout=dropout, out=7)
        self.flip = linear_blocks([roi, *hidden], 'gelu', dropout=dropout, out=1
                                  ) if flip_classifier else None
        self.flip_detach = flip_detach
        self.register_buffer('xyz_normalizer', torch.tensor(xyz_normalizer), persistent=False)

    def forward(self, points: torch.Tensor, feats: torch.Tensor, rois: torch.Tensor,
                pairs: RoIPointPairs) -> RoIHeadOutput:
        """Score and deltas of every RoI from its gathered points."""
        r = len(rois)
        geo = roi_geometry(points[:, :3], rois, pairs) / 10.0
        p = points[pairs.point_idx]
        base = torch.cat([p[:, :3] / self.xyz_normalizer.to(p), p[:, 3:]], 1)
        prev, pooled = feats.index_select(0, pairs.point_idx), []
        for block in self.blocks:
            cf, prev = block(torch.cat([base, prev, geo], 1), geo * 10.0, pairs.roi_idx, r)
            pooled.append(cf)
        roi_feat = torch.cat(pooled, 1)
        non_empty = torch.zeros(r, dtype=torch.bool, device=rois.device)
        non_empty[pairs.roi_idx] = True
        cls = self.cls(roi_feat)[:, 0] * non_empty
        reg = self.reg(roi_feat) * non_empty[:, None]
        flip = None
        if self.flip is not None:
            flip_in = roi_feat.detach() if self.flip_detach else roi_feat
            flip = self.flip(flip_in)[:, 0] * non_empty
        return RoIHeadOutput(cls, reg, non_empty, flip)
