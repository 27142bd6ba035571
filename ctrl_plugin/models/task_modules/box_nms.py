"""Rotated BEV NMS for the detector heads (pure; torch in and out, any device).

Boxes are LiDAR ``(x, y, z_bottom, l, w, h, yaw)`` (metres, radians). Greedy in descending
score: a box is dropped when its BEV IoU with a kept, higher-scored box of the same label
exceeds ``iou_threshold``. Only boxes whose circumscribed BEV circles overlap are compared
(:func:`~ctrl_plugin.tracking.association.nms_bev`, on the CPU), so the cost grows with the
overlapping pairs — ``mmcv.ops.nms_rotated``'s CPU kernel compares all ``N²`` pairs (5 s for
the ~3000 clusters of one synthetic frame early in training; this takes milliseconds) and
keeps the same boxes.
"""
from typing import Optional

import torch

from ...geometry.nms import nms_bev


def rotated_nms(boxes: torch.Tensor, scores: torch.Tensor, iou_threshold: float,
                labels: Optional[torch.Tensor] = None) -> torch.Tensor:
    """``(K,)`` int64 indices of the kept boxes in descending score (ties: lower index first),
    on the device of ``boxes``; ``labels (N,)`` makes it class-wise."""
    keep = nms_bev(boxes.detach().cpu().double().numpy(),
                   scores.detach().cpu().double().numpy(), iou_threshold,
                   None if labels is None else labels.detach().cpu().numpy())
    return torch.as_tensor(keep, dtype=torch.int64, device=boxes.device)
