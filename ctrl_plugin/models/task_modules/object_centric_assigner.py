"""Registered object-centric assigner (the paper's ablation baseline)."""
from typing import Dict, Optional

import numpy as np
from mmdet3d.registry import TASK_UTILS

from .assignment import AssignResult, assign_object_centric

DEFAULT_POS_IOU = {0: 0.45, 1: 0.35, 2: 0.35}


@TASK_UTILS.register_module()
class ObjectCentricAssigner:
    """Per-frame max-IoU assignment, positive at ``IoU ≥ pos_iou[label]``.

    Args:
        pos_iou: positive IoU per class index (paper: vehicle 0.45, pedestrian 0.35; cyclist
            0.35 is our choice).
        iou_mode: ``'3d'`` or ``'bev'``.
    """

    def __init__(self, *, pos_iou: Optional[Dict[int, float]] = None,
                 iou_mode: str = '3d') -> None:
        self.pos_iou = {int(k): float(v) for k, v in (pos_iou or DEFAULT_POS_IOU).items()}
        self.iou_mode = iou_mode

    def assign(self, *, label: int, proposal_frame: np.ndarray, proposals: np.ndarray,
               gt_frame: np.ndarray, gt_boxes: np.ndarray, gt_track: np.ndarray,
               gt_labels: np.ndarray) -> AssignResult:
        """Targets of one predicted track (same interface as TrackCentricAssigner)."""
        sel = np.asarray(gt_labels) == label
        return assign_object_centric(np.asarray(proposal_frame), proposals,
                                     np.asarray(gt_frame)[sel],
                                     np.asarray(gt_boxes).reshape(-1, 7)[sel],
                                     np.asarray(gt_track)[sel], self.pos_iou.get(label, 0.45),
                                     self.iou_mode)
