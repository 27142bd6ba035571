"""Targets of FSD's second stage (docs/design.md "FSD", "Training assignment / sampling"), pure
torch, per sample. RoIs and GT are LiDAR boxes ``(x, y, z_bottom, l, w, h, yaw)`` (ego frame,
metres); labels index the classes (Car 0, Pedestrian 1, Cyclist 2).

* **Assignment** (:func:`assign_rois`): per class, RoIs predicted as that class against the GT
  of that class by rotated 3D IoU; a RoI is positive at ``IoU ≥ pos_iou[c]`` (0.45 / 0.35 /
  0.35); low-quality matches allowed — every GT's best RoI (IoU > 0) is positive for it too.
* **Sampling** (:func:`sample_rois`, FSD's ``IoUNegPiecewiseSampler`` with SST's semantics):
  ``num`` RoIs, at most ``pos_fraction`` positives; the negatives drawn 80 % from
  IoU ∈ [0.1, 0.55) and 20 % from IoU < 0.1, a piece's shortfall carried to the next; when there
  are fewer negatives than requested all are returned (no duplicates).
* **Classification target** (:func:`soft_cls_target`): positives
  ``clip((IoU − neg_c) / (pos_c − neg_c), 0, 1)`` with (0.80, 0.20) vehicles, (0.65, 0.15)
  pedestrians and cyclists; negatives 0.
"""
from typing import NamedTuple, Sequence, Tuple

import torch

from ...geometry import iou_3d


class RoIAssignment(NamedTuple):
    """Per RoI: ``max_iou (R,)``, ``gt_idx (R,)`` (−1: none) and ``positive (R,)``."""

    max_iou: torch.Tensor
    gt_idx: torch.Tensor
    positive: torch.Tensor


def assign_rois(rois: torch.Tensor, roi_labels: torch.Tensor, gt: torch.Tensor,
                gt_labels: torch.Tensor, pos_iou: Sequence[float] = (0.45, 0.35, 0.35)
                ) -> RoIAssignment:
    """Class-aware max-IoU assignment (see module docstring)."""
    r = len(rois)
    max_iou = rois.new_zeros(r)
    gt_idx = torch.full((r,), -1, dtype=torch.int64, device=rois.device)
    positive = torch.zeros(r, dtype=torch.bool, device=rois.device)
    for c, thr in enumerate(pos_iou):
        ri = torch.nonzero(roi_labels == c).flatten()
        gi = torch.nonzero(gt_labels == c).flatten()
        if not len(ri) or not len(gi):
            continue
        iou = iou_3d(rois[ri], gt[gi]).to(rois)
        best, arg = iou.max(dim=1)
        max_iou[ri], gt_idx[ri] = best, gi[arg]
        positive[ri] = best >= thr
        g_best, g_arg = iou.max(dim=0)  # low-quality matches: each GT's best RoI
        ok = g_best > 0
        rows = ri[g_arg[ok]]
        positive[rows] = True
        gt_idx[rows] = gi[torch.nonzero(ok).flatten()]
        max_iou[rows] = g_best[ok]
    return RoIAssignment(max_iou, gt_idx, positive)


def sample_rois(assign: RoIAssignment, num: int = 256, pos_fraction: float = 0.55,
                pieces: Sequence[Tuple[float, float, float]] = ((0.1, 0.55, 0.8),
                                                                (0.0, 0.1, 0.2)),
                generator: torch.Generator = None) -> torch.Tensor:
    """Indices of the sampled RoIs, positives first (see module docstring)."""
    def pick(idx, k):
        if k >= len(idx):
            return idx
        perm = torch.randperm(len(idx), generator=generator, device='cpu').to(idx.device)
        return idx[perm[:k]]

    pos = pick(torch.nonzero(assign.positive).flatten(), int(num * pos_fraction))
    want = num - len(pos)
    neg_all = torch.nonzero(~assign.positive).flatten()
    if len(neg_all) <= want:
        return torch.cat([pos, neg_all])
    chosen, carry = [], 0
    for k, (lo, hi, frac) in enumerate(pieces):
        iou = assign.max_iou[neg_all]
        cand = neg_all[(iou >= lo) & (iou < hi)]
        k_want = want - sum(len(c) for c in chosen) if k == len(pieces) - 1 else int(
            round(want * frac)) + carry
        got = pick(cand, k_want)
        carry = k_want - len(got)
        chosen.append(got)
    neg = torch.cat(chosen)
    if len(neg) < want:  # pieces did not cover everything: fill from the rest, no duplicates
        rest = neg_all[~torch.isin(neg_all, neg)]
        neg = torch.cat([neg, pick(rest, want - len(neg))])
    return torch.cat([pos, neg])


def soft_cls_target(iou: torch.Tensor, positive: torch.Tensor, labels: torch.Tensor,
                    pos_neg: Sequence[Tuple[float, float]] = ((0.8, 0.2), (0.65, 0.15),
                                                              (0.65, 0.15))) -> torch.Tensor:
    """Soft classification targets of RoIs (see module docstring)."""
    hi = iou.new_tensor([p for p, _ in pos_neg])[labels]
    lo = iou.new_tensor([n for _, n in pos_neg])[labels]
    return torch.where(positive, ((iou - lo) / (hi - lo)).clamp(0, 1), torch.zeros_like(iou))
