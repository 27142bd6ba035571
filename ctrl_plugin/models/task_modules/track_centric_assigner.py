"""Registered adapter of the track-centric assigner (pure code in :mod:`.assignment`)."""
from typing import Dict, Optional

import numpy as np
from mmdet3d.registry import TASK_UTILS

from .assignment import AssignResult, assign_track

DEFAULT_TIOU = {0: 0.3, 1: 0.2, 2: 0.2}


@TASK_UTILS.register_module()
class TrackCentricAssigner:
    """Two-round TIoU assignment of a predicted track's proposals to GT tracks.

    Args:
        tiou_thresholds: round-1 TIoU threshold per class index (default vehicle 0.3,
            pedestrian / cyclist 0.2 — our choice; the paper gives no number).
        iou_mode: ``'3d'`` (default) or ``'bev'``.
        same_class_only: only GT tracks of the predicted track's class are candidates.
    """

    def __init__(self, *, tiou_thresholds: Optional[Dict[int, float]] = None,
                 iou_mode: str = '3d', same_class_only: bool = True) -> None:
        if iou_mode not in ('3d', 'bev'):
            raise ValueError(f"iou_mode must be '3d' or 'bev', got {iou_mode!r}")
        self.tiou_thresholds = {int(k): float(v) for k, v in
                                (tiou_thresholds or DEFAULT_TIOU).items()}
        self.iou_mode = iou_mode
        self.same_class_only = same_class_only

    def assign(self, *, label: int, proposal_frame: np.ndarray, proposals: np.ndarray,
               gt_frame: np.ndarray, gt_boxes: np.ndarray, gt_track: np.ndarray,
               gt_labels: np.ndarray) -> AssignResult:
        """Targets of one predicted track (all boxes in one frame, e.g. its reference pose)."""
        sel = (np.asarray(gt_labels) == label) if self.same_class_only else slice(None)
        return assign_track(np.asarray(proposal_frame), proposals,
                            np.asarray(gt_frame)[sel], np.asarray(gt_boxes).reshape(-1, 7)[sel],
                            np.asarray(gt_track)[sel],
                            self.tiou_thresholds.get(int(label), 0.3), self.iou_mode)
