"""Waymo-style detection metrics: AP and APH per class, LEVEL_1 and LEVEL_2, 3D or BEV IoU.

The semantics follow the official Waymo implementation (docs/design.md, "Evaluation"):

* GT with 0 LiDAR points are dropped (``num_points == -1``, unknown, is kept).
  LEVEL_2 = ``≤ 5`` points or annotated level 2 (``EvalSet.difficulty``).
* Per frame and class, predictions with ``score ≥ cutoff`` are matched to GT by the Hungarian
  algorithm on IoU; pairs below the class threshold (vehicle 0.7, pedestrian 0.5, cyclist
  0.5; the paper's strict 0.8 / 0.6 / 0.6) are never matched (:mod:`.matching`).
* Score cutoffs ``0.00, 0.01, …, 1.00`` (101). At each: ``TP`` = matched predictions,
  ``FP`` = unmatched predictions. LEVEL_2: ``FN`` = unmatched GT. LEVEL_1: all GT take part
  in the matching, a prediction matched to a LEVEL_2 GT still counts as a TP (not an FP), and
  only LEVEL_1 GT can be missed (``FN`` = unmatched LEVEL_1 GT).
* Heading accuracy of a match: ``1 − |Δheading| / π`` with Δheading wrapped to ``[0, π]``
  (:func:`heading_weight`). A match whose accuracy is 0 (a heading turned by exactly π) is a
  **TP with heading weight 0**: it counts in AP like any match and adds 0 to APH's numerator.
  This follows the official op's observed behaviour (run on boxes turned by exactly π it
  counts them as TPs; its ``min_heading_accuracy`` check does not drop them), not the
  reading of its source that such a match is skipped.
* ``precision = TP / (TP + FP)`` (0 where a cutoff keeps no prediction),
  ``recall = TP / (TP + FN)`` (0 without GT); a point with recall 0 gets precision 1.
  **APH** uses the heading-weighted precision ``Σ accuracy / (TP + FP)`` with the *plain*
  recall ``TP / (TP + FN)``: the official op weights only the precision ("none of the
  existing matcher implementations takes heading accuracy into account").
* AP from the (recall, precision) points (:func:`average_precision`): the max precision per
  distinct recall, plus ``(0, 1)``; from high recall to low the running max precision (the
  monotone envelope), with points inserted every 0.05 of recall inside gaps larger than
  ``0.05 + 1e-6``; the precision of the recall-0 point set to that of the next point;
  AP = trapezoidal area. A class with GT but no prediction therefore has AP = APH = 0 and
  counts in the mean; a class without GT has NaN and is left out of the mean.

Documented limits (not targets): the official op computes IoU and heading accuracy in
float32 and quantises IoU, so boxes within ~1e-6 of an IoU threshold, exact ties between
duplicate predictions may go either way.

Classes are indices into :data:`~ctrl_plugin.structures.DEFAULT_CLASSES`; Waymo calls class 0
VEHICLE.
"""
import math
from dataclasses import dataclass, field
from typing import Dict, List, Tuple
from typing import Sequence as Seq

import numpy as np

from ...geometry import iou_parts, wrap_yaw
from ...structures import DEFAULT_CLASSES
from .eval_set import EvalSet
from .matching import cutoff_count, match_all_cutoffs

CLASSES = DEFAULT_CLASSES
DEFAULT_IOU = {'Car': 0.7, 'Pedestrian': 0.5, 'Cyclist': 0.5}
STRICT_IOU = {'Car': 0.8, 'Pedestrian': 0.6, 'Cyclist': 0.6}
DEFAULT_CUTOFFS = np.round(np.linspace(0.0, 1.0, 101), 2)
RECALL_STEP = 0.05


def heading_weight(yaw_a: np.ndarray, yaw_b: np.ndarray) -> np.ndarray:
    """Heading accuracy ``1 − |Δ| / π`` in ``[0, 1]``, ``Δ`` the heading difference wrapped
    to ``[0, π]`` (each heading is first wrapped to ``[−π, π)``, as the official op does).

    Args:
        yaw_a, yaw_b: headings in radians, broadcastable shapes.
    """
    diff = np.abs(wrap_yaw(np.asarray(yaw_a, np.float64)) - wrap_yaw(np.asarray(yaw_b,
                                                                              np.float64)))
    diff = np.where(diff > math.pi, 2.0 * math.pi - diff, diff)
    return np.clip(1.0 - diff / math.pi, 0.0, 1.0)


def average_precision(recall: np.ndarray, precision: np.ndarray,
                      step: float = RECALL_STEP) -> float:
    """Waymo AP from (recall, precision) points (see module doc); NaN without points.

    Args:
        recall, precision: ``(C,)`` one point per score cutoff (non-finite points ignored).
        step: the largest recall gap left without inserted points.
    """
    recall = np.asarray(recall, np.float64)
    precision = np.asarray(precision, np.float64)
    ok = np.isfinite(recall) & np.isfinite(precision)
    recall, precision = recall[ok], precision[ok]
    if recall.size == 0:
        return float('nan')
    best: Dict[float, float] = {}
    for r, p in zip(recall, precision):
        best[r] = max(best.get(r, 0.0), p)
    best.setdefault(0.0, 1.0)
    rs = np.array(sorted(best, reverse=True))
    ps = np.array([best[r] for r in rs])
    env = np.maximum.accumulate(ps)                 # high recall → low recall
    pts_r, pts_p = [rs[0]], [env[0]]
    for i in range(1, len(rs)):
        hi_r, lo_r = rs[i - 1], rs[i]
        r = hi_r - step
        while r > lo_r + 1e-6:                      # gap > step: envelope is env[i-1]
            pts_r.append(r)
            pts_p.append(env[i - 1])
            r -= step
        pts_r.append(lo_r)
        pts_p.append(env[i])
    pts_r, pts_p = np.array(pts_r[::-1]), np.array(pts_p[::-1])
    if len(pts_p) > 1:
        pts_p[0] = pts_p[1]                         # recall-0 point gets the next precision
    return float(np.trapz(pts_p, pts_r))


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """``num / den`` per cutoff, 0 where ``den`` is 0 (the official convention)."""
    return np.divide(num, den, out=np.zeros(len(den)), where=den > 0)


@dataclass
class ClassCurve:
    """Counts per cutoff for one class, level and IoU setting (``(C,)`` arrays).

    Attributes:
        tp: true positives: every match, those with heading accuracy 0 (an exact π flip)
            included, as the official op counts them.
        tp_heading: sum of the heading accuracies of the true positives.
        fp: unmatched predictions.
        fn: unmatched GT (at LEVEL_1: unmatched LEVEL_1 GT).
        matched: all matches (equal to ``tp``; kept for the callers that read it).
    """

    tp: np.ndarray
    tp_heading: np.ndarray
    fp: np.ndarray
    fn: np.ndarray
    matched: np.ndarray

    @property
    def recall(self) -> np.ndarray:
        """TP / (TP + FN); 0 without GT (official)."""
        return _ratio(self.tp, self.tp + self.fn)

    def _precision(self, numerator: np.ndarray, recall: np.ndarray) -> np.ndarray:
        prec = _ratio(numerator, self.tp + self.fp)
        return np.where(recall == 0, 1.0, prec)  # official: recall 0 → precision 1

    @property
    def precision(self) -> np.ndarray:
        """TP / (TP + FP); 0 where a cutoff keeps no prediction, 1 where recall is 0."""
        return self._precision(self.tp, self.recall)

    def ap(self) -> float:
        """Average precision."""
        return average_precision(self.recall, self.precision)

    def aph(self) -> float:
        """Heading-weighted average precision (as the official op: the heading accuracy
        weights the precision only, the recall is the plain one)."""
        return average_precision(self.recall, self._precision(self.tp_heading, self.recall))


@dataclass
class DetectionResult:
    """AP/APH per class and level for one IoU setting.

    Attributes:
        iou_type: ``'3d'`` or ``'bev'``.
        thresholds: class name → IoU threshold.
        ap, aph: ``{(class name, level): value}`` with level 1 or 2 (NaN: no GT; 0: GT but
            no matching prediction).
        curves: the underlying counts per (class, level).
        num_gt: ``{(class name, level): GT count}``.
    """

    iou_type: str
    thresholds: Dict[str, float]
    ap: Dict[Tuple[str, int], float] = field(default_factory=dict)
    aph: Dict[Tuple[str, int], float] = field(default_factory=dict)
    curves: Dict[Tuple[str, int], ClassCurve] = field(default_factory=dict)
    num_gt: Dict[Tuple[str, int], int] = field(default_factory=dict)

    def mean(self, metric: str = 'aph', level: int = 2) -> float:
        """Mean over classes with GT of ``ap`` or ``aph`` at ``level`` (a class with GT and
        no prediction counts with 0; NaN when no class has GT)."""
        vals = [v for (c, lv), v in getattr(self, metric).items() if lv == level
                and np.isfinite(v)]
        return float(np.mean(vals)) if vals else float('nan')


class FramePairs:
    """IoU (3D and BEV) of one frame and class, stored sparse: only the candidate pairs
    (circumscribed circles overlapping; every other pair has IoU exactly 0), so memory grows
    with the pairs, not with ``P × G``. ``iou3d`` / ``ioubev`` give the dense ``(P, G)``
    matrices on demand; :meth:`weight_at` the heading accuracy of given pairs.

    Attributes:
        pred, gt: ``(P,)`` / ``(G,)`` indices into the prediction / GT EvalSet.
        pair_p, pair_g: ``(K,)`` local row / column of each candidate pair.
        pair_iou3d, pair_ioubev: ``(K,)`` IoU of the pairs, clipped to ``[0, 1]``.
        pred_yaw, gt_yaw: ``(P,)`` / ``(G,)`` headings, radians.
    """

    __slots__ = ('pred', 'gt', 'pair_p', 'pair_g', 'pair_iou3d', 'pair_ioubev', 'pred_yaw',
                 'gt_yaw')

    def __init__(self, pred: np.ndarray, gt: np.ndarray, pair_p: np.ndarray,
                 pair_g: np.ndarray, pair_iou3d: np.ndarray, pair_ioubev: np.ndarray,
                 pred_yaw: np.ndarray, gt_yaw: np.ndarray) -> None:
        self.pred, self.gt, self.pair_p, self.pair_g = pred, gt, pair_p, pair_g
        self.pair_iou3d, self.pair_ioubev = pair_iou3d, pair_ioubev
        self.pred_yaw, self.gt_yaw = pred_yaw, gt_yaw

    def _dense(self, values: np.ndarray) -> np.ndarray:
        out = np.zeros((len(self.pred), len(self.gt)))
        out[self.pair_p, self.pair_g] = values
        return out

    @property
    def iou3d(self) -> np.ndarray:
        """``(P, G)`` 3D IoU (built on each access)."""
        return self._dense(self.pair_iou3d)

    @property
    def ioubev(self) -> np.ndarray:
        """``(P, G)`` BEV IoU (built on each access)."""
        return self._dense(self.pair_ioubev)

    def weight_at(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Heading accuracy (:func:`heading_weight`) of the pairs ``(rows[i], cols[i])``."""
        return heading_weight(self.pred_yaw[rows], self.gt_yaw[cols])


def class_pairs(gt: EvalSet, pred: EvalSet, label: int) -> Tuple[List[FramePairs], dict]:
    """Per-frame pair data of one class, and the index arrays used by the accumulation.

    All candidate pairs of all frames (same frame, circumscribed circles overlapping) go
    through one batched intersection call; the rest of each frame's matrix is exactly 0.
    """
    g = np.flatnonzero((gt.labels == label) & (gt.num_points != 0))
    p = np.flatnonzero(pred.labels == label)
    g_by = _group(gt.frame_id[g])
    p_by = _group(pred.frame_id[p])
    blocks, cand_p, cand_g = [], [], []
    for f, pi in p_by.items():
        gi = g_by.get(f)
        if gi is None:
            continue
        pp, gg = p[pi], g[gi]
        pb, gb = pred.boxes[pp], gt.boxes[gg]
        dist = np.hypot(pb[:, None, 0] - gb[None, :, 0], pb[:, None, 1] - gb[None, :, 1])
        reach = 0.5 * (np.hypot(pb[:, 3], pb[:, 4])[:, None] + np.hypot(gb[:, 3], gb[:, 4]))
        ii, jj = np.nonzero(dist < reach)
        blocks.append((pp, gg, ii, jj))
        cand_p.append(pp[ii])
        cand_g.append(gg[jj])
    frames: List[FramePairs] = []
    if blocks:
        cp, cg = np.concatenate(cand_p), np.concatenate(cand_g)
        parts = iou_parts(pred.boxes[cp], gt.boxes[cg], aligned=True)
        inter_b, inter_3 = parts.inter_bev, parts.inter_3d
        iou_b = inter_b / np.maximum(parts.area_a + parts.area_b - inter_b, 1e-8)
        iou_3 = inter_3 / np.maximum(parts.vol_a + parts.vol_b - inter_3, 1e-8)
        iou_3, iou_b = np.clip(iou_3, 0, 1), np.clip(iou_b, 0, 1)
        start = 0
        for pp, gg, ii, jj in blocks:
            end = start + len(ii)
            frames.append(FramePairs(pp, gg, ii, jj, iou_3[start:end], iou_b[start:end],
                                     pred.boxes[pp, 6], gt.boxes[gg, 6]))
            start = end
    return frames, dict(gt=g, pred=p)


def _group(frame_ids: np.ndarray) -> Dict[int, np.ndarray]:
    order = np.argsort(frame_ids, kind='stable')
    uniq, starts = np.unique(frame_ids[order], return_index=True)
    ends = np.append(starts[1:], len(order))
    return {int(f): order[s:e] for f, s, e in zip(uniq, starts, ends)}


def accumulate(frames: List[FramePairs], index: dict, gt: EvalSet, pred: EvalSet,
               iou_type: str, threshold: float, cutoffs: np.ndarray
               ) -> Dict[int, ClassCurve]:
    """Counts per cutoff at LEVEL_1 and LEVEL_2 for one class and IoU setting."""
    n_cut = len(cutoffs)
    n_in = cutoff_count(pred.scores[index['pred']], cutoffs)
    n_pred = np.cumsum(np.bincount(n_in, minlength=n_cut + 1)[::-1])[::-1][1:]
    level2 = gt.difficulty[index['gt']] >= 2
    n_gt = {1: int((~level2).sum()), 2: int(level2.size)}
    diff = np.zeros((3, n_cut + 1))   # matched (= TP), Σ heading accuracy, matched L1 GT
    for fp in frames:
        iou = fp.iou3d if iou_type == '3d' else fp.ioubev
        m = match_all_cutoffs(iou, pred.scores[fp.pred], cutoffs, threshold)
        if m.pred.size == 0:
            continue
        w = fp.weight_at(m.pred, m.gt)
        l1 = gt.difficulty[fp.gt[m.gt]] < 2
        vals = np.stack([np.ones(m.pred.size), np.maximum(w, 0.0), l1.astype(float)])
        for row in range(3):
            np.add.at(diff[row], m.cut_lo, vals[row])
            np.add.at(diff[row], m.cut_hi, -vals[row])
    matched, tph, matched_l1gt = np.cumsum(diff, axis=1)[:, :n_cut]
    fp_count = n_pred - matched
    return {2: ClassCurve(matched, tph, fp_count, n_gt[2] - matched, matched),
            1: ClassCurve(matched, tph, fp_count, n_gt[1] - matched_l1gt, matched)}


def evaluate_detection(gt: EvalSet, pred: EvalSet, iou_type: str = '3d',
                       thresholds: Dict[str, float] = None,
                       classes: Seq[str] = CLASSES,
                       cutoffs: np.ndarray = DEFAULT_CUTOFFS,
                       pairs: Dict[int, tuple] = None) -> DetectionResult:
    """AP/APH of ``pred`` against ``gt`` for every class and both levels.

    Args:
        gt, pred: :class:`EvalSet` with shared ``frame_id`` values.
        iou_type: ``'3d'`` or ``'bev'``.
        thresholds: class name → IoU threshold (default vehicle 0.7, others 0.5).
        classes: class names in label order.
        cutoffs: ascending score cutoffs.
        pairs: ``{label: class_pairs(gt, pred, label)}`` computed once and shared by several
            calls (optional).
    """
    if iou_type not in ('3d', 'bev'):
        raise ValueError(f"iou_type must be '3d' or 'bev', got {iou_type!r}")
    thresholds = dict(DEFAULT_IOU if thresholds is None else thresholds)
    result = DetectionResult(iou_type, thresholds)
    for label, name in enumerate(classes):
        frames, index = pairs[label] if pairs else class_pairs(gt, pred, label)
        curves = accumulate(frames, index, gt, pred, iou_type, thresholds[name], cutoffs)
        level2 = gt.difficulty[index['gt']] >= 2
        for level, curve in curves.items():
            key = (name, level)
            result.curves[key] = curve
            result.num_gt[key] = int((~level2).sum() if level == 1 else level2.size)
            has_gt = result.num_gt[key] > 0
            result.ap[key] = curve.ap() if has_gt else float('nan')
            result.aph[key] = curve.aph() if has_gt else float('nan')
    return result
