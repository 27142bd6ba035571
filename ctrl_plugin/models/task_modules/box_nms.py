"""Rotated BEV NMS for the detector heads (pure; torch in and out, any device).

Boxes are LiDAR ``(x, y, z_bottom, l, w, h, yaw)`` (metres, radians). Greedy in descending
score: a box is dropped when its BEV IoU with a kept, higher-scored box of the same label
exceeds ``iou_threshold``. Only boxes whose circumscribed BEV circles overlap are compared
(:func:`~ctrl_plugin.tracking.association.greedy_keep`, on the CPU), so the cost grows with the
overlapping pairs — ``mmcv.ops.nms_rotated``'s CPU kernel compares all ``N²`` pairs (5 s for
the ~3000 clusters of one synthetic frame early in training; this takes milliseconds) and
keeps the same boxes.
"""
from typing import Optional

import numpy as np
import torch

from ...tracking.association import greedy_keep


def rotated_nms(boxes: torch.Tensor, scores: torch.Tensor, iou_threshold: float,
                labels: Optional[torch.Tensor] = None) -> torch.Tensor:
    """``(K,)`` int64 indices of the kept boxes in descending score (ties: lower index first),
    on the device of ``boxes``; ``labels (N,)`` makes it class-wise."""
    n = len(boxes)
    if n == 0:
        return torch.zeros(0, dtype=torch.int64, device=boxes.device)
    b = boxes.detach().cpu().double().numpy()
    s = scores.detach().cpu().double().numpy()
    lab = (np.zeros(n, np.int64) if labels is None else labels.detach().cpu().numpy())
    keep = greedy_keep(b, s, lab, np.full(n, float(iou_threshold)))
    order = np.lexsort((np.arange(n), -s))
    return torch.as_tensor(order[keep[order]], dtype=torch.int64, device=boxes.device)
