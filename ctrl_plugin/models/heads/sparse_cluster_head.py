"""``SparseClusterHead``: FSD's first-stage head on cluster features (docs/design.md "FSD").

Clusters: ``feats (K, 768)`` from SIR, ``centres (K, 3)`` (mean voted centre, metres, ego
frame), ``batch (K,)`` sample index. A shared MLP (Linear no bias + LayerNorm + ReLU) feeds one
task head per class, each applied to **every** cluster: centre offset (3), log size (3),
sin/cos yaw (2), score (1). Box code (8, :func:`encode_cluster_boxes`): ``gt_xyz − centre``
with ``gt_xyz`` the **bottom** centre of the LiDAR box ``(x, y, z_bottom, l, w, h, yaw)``,
``log(l, w, h + 1e-6)``, ``sin yaw``, ``cos yaw``. Assignment per task ``t``: a cluster is
positive when its centre lies inside a GT box of class ``t`` of its sample (the first such box).
Losses per task: sigmoid focal (γ 2, α 0.25, weight 2, averaged over the clusters) and L1 on
centre (0.5), size (0.5) and the sin/cos pair (0.2), averaged over the positives.

Direction classifier (ours, off by default; FSD has none): with
``use_direction_classifier=True`` each task also has a ``dir`` branch of 2 logits, the half
turn the heading lies in, ``bin = ⌊((yaw − dir_offset) mod 2π) / π⌋`` (mmdet3d's anchor-head
convention), trained by cross entropy (0.2) on the positives; ``direction_tasks`` limits the
branch to some classes (e.g. ``[0]``: cars only). At decoding the regressed yaw is
folded into ``[dir_offset, dir_offset + π)`` and turned by ``π · argmax`` of the logits
(:func:`apply_direction_bins`): the sin/cos regression gives the axis, the classifier the way
it points. Without it the way a box points comes only from the regressed sin/cos pair (the
second stage keeps it). No target can tell the way an object symmetric front to back points.
"""
import math
from typing import Dict, List, NamedTuple, Optional, Sequence

import torch
from mmdet3d.registry import MODELS
from mmengine.model import BaseModule
from torch import nn

from ...geometry import points_in_boxes_index, wrap_yaw
from ..layers import linear_blocks


def encode_cluster_boxes(boxes: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
    """``(K, 7)`` LiDAR boxes and ``(K, 3)`` cluster centres → ``(K, 8)`` codes."""
    return torch.cat([boxes[:, :3] - centres, torch.log(boxes[:, 3:6] + 1e-6),
                      torch.sin(boxes[:, 6:7]), torch.cos(boxes[:, 6:7])], dim=1)


def decode_cluster_boxes(codes: torch.Tensor, centres: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`encode_cluster_boxes` (yaw = atan2(sin, cos))."""
    return torch.cat([codes[:, :3] + centres, torch.exp(codes[:, 3:6]) - 1e-6,
                      torch.atan2(codes[:, 6:7], codes[:, 7:8])], dim=1)


def direction_bins(yaw: torch.Tensor, dir_offset: float) -> torch.Tensor:
    """``(…,)`` yaw (radians) → ``(…,)`` int64 half-turn bin in {0, 1} (module docstring)."""
    rot = torch.remainder(yaw - dir_offset, 2 * math.pi)
    return torch.clamp(torch.floor(rot / math.pi), 0, 1).to(torch.int64)


def apply_direction_bins(yaw: torch.Tensor, bins: torch.Tensor, dir_offset: float
                         ) -> torch.Tensor:
    """Regressed ``yaw (…,)`` folded into ``[dir_offset, dir_offset + π)``, turned by
    ``π · bins (…,)``, wrapped to ``[−π, π)`` (radians)."""
    folded = torch.remainder(yaw - dir_offset, math.pi) + dir_offset + math.pi * bins.to(yaw)
    return wrap_yaw(folded)


class ClusterHeadOutput(NamedTuple):
    """Per cluster and task (class): ``scores (K, C)`` logits, ``codes (K, C, 8)`` and, with
    the direction classifier, ``dir_logits (K, C, 2)`` (None without; zeros for a task
    without the branch, which decoding leaves as regressed)."""

    scores: torch.Tensor
    codes: torch.Tensor
    dir_logits: Optional[torch.Tensor] = None


class Proposals(NamedTuple):
    """One sample's proposals: ``boxes (M, 7)`` LiDAR, ``scores (M,)``, ``labels (M,)``."""

    boxes: torch.Tensor
    scores: torch.Tensor
    labels: torch.Tensor


class ClusterTargets(NamedTuple):
    """Per task: ``positive (K, C)`` bool and ``codes (K, C, 8)`` (zeros where negative)."""

    positive: torch.Tensor
    codes: torch.Tensor


@MODELS.register_module()
class SparseClusterHead(BaseModule):
    """First-stage cluster head (see module docstring).

    Args:
        in_channels: cluster feature width (FSD 768).
        shared_channels: shared MLP widths (FSD (1024, 1024)).
        num_classes: task heads, one per class.
        head_channels: hidden width of each branch (two layers; FSD 128).
        loss_cls, loss_center, loss_size, loss_rot: loss configs (``MODELS``; default FSD's).
        use_direction_classifier: add the 2-bin direction branch (ours; module docstring).
        dir_offset: start of bin 0, radians (−π/4: cars along the axes sit mid-bin).
        loss_dir: its loss config (default cross entropy, weight 0.2); unused without it.
        direction_tasks: the tasks (class indices) that get the branch; None: all of them.
    """

    BRANCHES = (('center', 3), ('dim', 3), ('rot', 2), ('score', 1))

    def __init__(self, *, in_channels: int = 768, shared_channels: Sequence[int] = (1024, 1024),
                 num_classes: int = 3, head_channels: int = 128,
                 loss_cls: Optional[dict] = None, loss_center: Optional[dict] = None,
                 loss_size: Optional[dict] = None, loss_rot: Optional[dict] = None,
                 use_direction_classifier: bool = False, dir_offset: float = -math.pi / 4,
                 loss_dir: Optional[dict] = None,
                 direction_tasks: Optional[Sequence[int]] = None, init_cfg=None) -> None:
        super().__init__(init_cfg=init_cfg)
        self.shared = linear_blocks([in_channels, *shared_channels], 'relu')
        c = shared_channels[-1]
        if direction_tasks is None:
            direction_tasks = range(num_classes)
        bad = [t for t in direction_tasks if not 0 <= int(t) < num_classes]
        if bad:
            raise ValueError(f'SparseClusterHead: direction_tasks {list(direction_tasks)} '
                             f'names tasks outside 0..{num_classes - 1}: {bad}')
        self.direction_tasks = tuple(sorted({int(t) for t in direction_tasks})
                                     ) if use_direction_classifier else ()
        self.tasks = nn.ModuleList(nn.ModuleDict({
            name: linear_blocks([c, head_channels, head_channels], 'relu', out=out)
            for name, out in self.BRANCHES + ((('dir', 2),) if t in self.direction_tasks
                                              else ())}) for t in range(num_classes))
        self.dir_offset = float(dir_offset)
        self.loss_dir = MODELS.build(loss_dir or dict(
            type='mmdet.CrossEntropyLoss', use_sigmoid=False, loss_weight=0.2)
        ) if use_direction_classifier else None
        self.num_classes = num_classes
        self.loss_cls = MODELS.build(loss_cls or dict(
            type='mmdet.FocalLoss', use_sigmoid=True, gamma=2.0, alpha=0.25, loss_weight=2.0))
        self.loss_center = MODELS.build(loss_center or dict(type='mmdet.L1Loss', loss_weight=0.5))
        self.loss_size = MODELS.build(loss_size or dict(type='mmdet.L1Loss', loss_weight=0.5))
        self.loss_rot = MODELS.build(loss_rot or dict(type='mmdet.L1Loss', loss_weight=0.2))

    def forward(self, feats: torch.Tensor) -> ClusterHeadOutput:
        """Scores and box codes of every cluster for every task."""
        x = self.shared(feats)
        scores, codes, dirs = [], [], []
        for task in self.tasks:
            scores.append(task['score'](x)[:, 0])
            codes.append(torch.cat([task['center'](x), task['dim'](x), task['rot'](x)], 1))
            if self.direction_tasks:
                dirs.append(task['dir'](x) if 'dir' in task else x.new_zeros((len(x), 2)))
        return ClusterHeadOutput(torch.stack(scores, 1), torch.stack(codes, 1),
                                 torch.stack(dirs, 1) if dirs else None)

    def get_targets(self, centres: torch.Tensor, batch: torch.Tensor,
                    gt_boxes: List[torch.Tensor], gt_labels: List[torch.Tensor]
                    ) -> ClusterTargets:
        """Positives and box codes per task (see module docstring)."""
        k = len(centres)
        positive = torch.zeros((k, self.num_classes), dtype=torch.bool, device=centres.device)
        codes = centres.new_zeros((k, self.num_classes, 8))
        for b, (boxes, labels) in enumerate(zip(gt_boxes, gt_labels)):
            sel = torch.nonzero(batch == b).flatten()
            for t in range(self.num_classes):
                g = boxes[labels == t].to(centres)
                if not len(sel) or not len(g):
                    continue
                hit = points_in_boxes_index(centres[sel], g)
                inside = hit >= 0
                rows = sel[inside]
                positive[rows, t] = True
                codes[rows, t] = encode_cluster_boxes(g[hit[inside]], centres[rows])
        return ClusterTargets(positive, codes)

    def loss(self, out: ClusterHeadOutput, targets: ClusterTargets) -> Dict[str, torch.Tensor]:
        """Losses per task, suffixed ``.task{t}``."""
        losses = {}
        k = max(out.scores.shape[0], 1)
        for t in range(self.num_classes):
            pos = targets.positive[:, t]
            label = torch.where(pos, 0, 1)  # one foreground class per task; 1 = background
            losses[f'loss_cls.task{t}'] = self.loss_cls(out.scores[:, t:t + 1], label,
                                                        avg_factor=k)
            n = max(int(pos.sum()), 1)
            pred, tgt = out.codes[pos, t], targets.codes[pos, t]
            zero = out.codes.sum() * 0.0
            for name, cols, loss in (('center', slice(0, 3), self.loss_center),
                                     ('size', slice(3, 6), self.loss_size),
                                     ('rot', slice(6, 8), self.loss_rot)):
                losses[f'loss_{name}.task{t}'] = loss(pred[:, cols], tgt[:, cols],
                                                      avg_factor=n) if pos.any() else zero
            if t in self.direction_tasks:
                yaw = torch.atan2(tgt[:, 6], tgt[:, 7])
                losses[f'loss_dir.task{t}'] = self.loss_dir(
                    out.dir_logits[pos, t], direction_bins(yaw, self.dir_offset),
                    avg_factor=n) if pos.any() else out.dir_logits.sum() * 0.0
        return losses

    @torch.no_grad()
    def get_proposals(self, out: ClusterHeadOutput, centres: torch.Tensor, batch: torch.Tensor,
                      num_samples: int, score_thr: float = 0.1, nms_thr: Optional[float] = None,
                      max_num: int = 500) -> List[Proposals]:
        """Per sample and task: sigmoid score > ``score_thr``, decode, rotated BEV NMS at
        ``nms_thr`` (None: none — FSD in training; 0.25 at test;
        :func:`~ctrl_plugin.models.task_modules.box_nms.rotated_nms`), the ``max_num`` best;
        tasks concatenated with their class as label (no gradient: proposals are inputs
        of the second stage)."""
        from ..task_modules.box_nms import rotated_nms
        result = []
        for b in range(num_samples):
            sel = torch.nonzero(batch == b).flatten()
            boxes, scores, labels = [], [], []
            for t in range(self.num_classes):
                s = out.scores[sel, t].sigmoid()
                keep = s > score_thr
                if not keep.any():
                    continue
                box = decode_cluster_boxes(out.codes[sel[keep], t], centres[sel[keep]])
                if out.dir_logits is not None and t in self.direction_tasks:
                    bins = out.dir_logits[sel[keep], t].argmax(1)
                    box[:, 6] = apply_direction_bins(box[:, 6], bins, self.dir_offset)
                s = s[keep]
                if nms_thr is not None:
                    idx = rotated_nms(box, s, float(nms_thr))
                else:
                    idx = torch.argsort(s, descending=True)
                idx = idx[:max_num]
                boxes.append(box[idx])
                scores.append(s[idx])
                labels.append(torch.full((len(idx),), t, dtype=torch.int64, device=s.device))
            if boxes:
                result.append(Proposals(torch.cat(boxes), torch.cat(scores), torch.cat(labels)))
            else:
                result.append(Proposals(centres.new_zeros((0, 7)), centres.new_zeros(0),
                                        torch.zeros(0, dtype=torch.int64, device=centres.device)))
        return result
