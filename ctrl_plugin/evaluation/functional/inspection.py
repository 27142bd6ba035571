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
from typing import Dict, List
from typing import Sequence as Seq

import numpy as np

from .detection import CLASSES, DEFAULT_CUTOFFS, DEFAULT_IOU, FramePairs, accumulate, class_pairs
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


def totally_missed(frames: List[FramePairs], pred: EvalSet, num_gt: int,
                   max_predictions: int = T_FN_MAX_PREDICTIONS) -> int:
    """Number of T-FN GT boxes, from a class's :func:`class_pairs` frames (``num_gt`` = GT
    of the class; GT in frames without predictions are all missed)."""
    covered = 0
    for fp in frames:
        iou = fp.ioubev
        if len(fp.pred) > max_predictions:
            top = np.argsort(-pred.scores[fp.pred], kind='stable')[:max_predictions]
            iou = iou[top]
        covered += int((iou > 0).any(axis=0).sum())
    return num_gt - covered


def evaluate_inspection(gt: EvalSet, pred: EvalSet, classes: Seq[str] = CLASSES,
                        thresholds: Dict[str, float] = None,
                        htp_iou: Dict[str, float] = None,
                        cutoffs: np.ndarray = DEFAULT_CUTOFFS,
                        pairs: Dict[int, tuple] = None) -> Dict[str, InspectionResult]:
    """T-FN / H-FP / H-TP per class name (classes without GT are absent); ``pairs`` as in
    :func:`~.detection.evaluate_detection`."""
    thresholds = dict(DEFAULT_IOU if thresholds is None else thresholds)
    htp_iou = dict(HTP_BEV_IOU if htp_iou is None else htp_iou)
    out = {}
    for label, name in enumerate(classes):
        frames, index = pairs[label] if pairs else class_pairs(gt, pred, label)
        num_gt = len(index['gt'])
        if num_gt == 0:
            continue
        curve = accumulate(frames, index, gt, pred, '3d', thresholds[name], cutoffs)[2]
        reach = np.flatnonzero(curve.recall >= 0.5)
        k50 = int(reach.max()) if reach.size else 0
        htp = accumulate(frames, index, gt, pred, 'bev', htp_iou[name], cutoffs)[2]
        out[name] = InspectionResult(num_gt, totally_missed(frames, pred, num_gt),
                                     int(curve.fp[k50]), int(htp.matched[0]), float(cutoffs[k50]))
    return out
