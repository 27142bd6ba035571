"""The paper's inspection metrics (§5.3): T-FN, H-FP and H-TP, per class at LEVEL_2.

* **T-FN** (totally missed): GT boxes that overlap no prediction of their class in their frame
  (BEV IoU > 0 with none of the frame's 200 highest-scoring predictions).
* **H-FP** (high-score false positives): false positives with a score at or above ``s50``,
  the highest score cutoff at which the 3D-IoU recall (class threshold) still reaches 50 %;
  when recall never reaches 50 %, ``s50`` is the lowest cutoff.
* **H-TP** (high-quality true positives): GT matched (Hungarian, all predictions) by a
  prediction with BEV IoU ≥ 0.9 for vehicles, ≥ 0.7 for pedestrians and cyclists.

Counts and percentages of the LEVEL_2 GT count (GT with > 0 points).
"""
from dataclasses import dataclass
from typing import Dict
from typing import Sequence as Seq

import numpy as np

from ...geometry import bev_iou
from .detection import CLASSES, DEFAULT_CUTOFFS, DEFAULT_IOU, _group, accumulate, class_pairs
from .eval_set import EvalSet

HTP_BEV_IOU = {'Car': 0.9, 'Pedestrian': 0.7, 'Cyclist': 0.7}
T_FN_MAX_PREDICTIONS = 200


@dataclass
class InspectionResult:
    """Inspection counts of one class (percentages are of ``num_gt``)."""

    num_gt: int
    t_fn: int
    h_fp: int
    h_tp: int
    score_at_50_recall: float

    @property
    def t_fn_pct(self) -> float:
        """T-FN as % of GT."""
        return 100.0 * self.t_fn / self.num_gt if self.num_gt else float('nan')

    @property
    def h_fp_pct(self) -> float:
        """H-FP as % of GT."""
        return 100.0 * self.h_fp / self.num_gt if self.num_gt else float('nan')

    @property
    def h_tp_pct(self) -> float:
        """H-TP as % of GT."""
        return 100.0 * self.h_tp / self.num_gt if self.num_gt else float('nan')


def totally_missed(gt: EvalSet, pred: EvalSet, label: int,
                   max_predictions: int = T_FN_MAX_PREDICTIONS) -> int:
    """Number of T-FN GT boxes of class ``label``."""
    g = np.flatnonzero((gt.labels == label) & (gt.num_points != 0))
    p = np.flatnonzero(pred.labels == label)
    p_by = _group(pred.frame_id[p])
    missed = 0
    for f, gi in _group(gt.frame_id[g]).items():
        pi = p_by.get(f)
        if pi is None:
            missed += len(gi)
            continue
        pi = p[pi]
        if len(pi) > max_predictions:
            pi = pi[np.argsort(-pred.scores[pi], kind='stable')[:max_predictions]]
        overlap = bev_iou(gt.boxes[g[gi]], pred.boxes[pi]) > 0
        missed += int((~overlap.any(axis=1)).sum())
    return missed


def evaluate_inspection(gt: EvalSet, pred: EvalSet, classes: Seq[str] = CLASSES,
                        thresholds: Dict[str, float] = None,
                        htp_iou: Dict[str, float] = None,
                        cutoffs: np.ndarray = DEFAULT_CUTOFFS
                        ) -> Dict[str, InspectionResult]:
    """T-FN / H-FP / H-TP per class name (classes without GT are absent)."""
    thresholds = dict(DEFAULT_IOU if thresholds is None else thresholds)
    htp_iou = dict(HTP_BEV_IOU if htp_iou is None else htp_iou)
    out = {}
    for label, name in enumerate(classes):
        frames, index = class_pairs(gt, pred, label)
        num_gt = len(index['gt'])
        if num_gt == 0:
            continue
        curve = accumulate(frames, index, gt, pred, '3d', thresholds[name], cutoffs)[2]
        reach = np.flatnonzero(np.nan_to_num(curve.recall, nan=0.0) >= 0.5)
        k50 = int(reach.max()) if reach.size else 0
        htp = accumulate(frames, index, gt, pred, 'bev', htp_iou[name], cutoffs)[2]
        out[name] = InspectionResult(num_gt, totally_missed(gt, pred, label),
                                     int(curve.fp[k50]), int(htp.tp[0]), float(cutoffs[k50]))
    return out
