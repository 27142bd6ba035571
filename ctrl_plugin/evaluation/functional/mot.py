"""MOT metrics with Waymo semantics: MOTA, MOTP, miss / mismatch / FP ratios, per class.

Per class, at LEVEL_2 (every GT with > 0 points), for each score cutoff, each sequence is
walked frame by frame (CLEAR-MOT, as py-motmetrics does it):

1. a GT that was last matched to prediction track ``h`` keeps ``h`` if ``h`` is in this frame
   with ``IoU ≥ threshold``;
2. the remaining GT and predictions are matched by the Hungarian algorithm maximising IoU
   over pairs with ``IoU ≥ threshold``;
3. a match whose track differs from the GT's last matched track is a **mismatch** (ID switch).

``MOTA = 1 − (misses + FP + mismatches) / #GT``, ``MOTP = mean(1 − IoU)`` over matches (lower
is better). The reported numbers are those of the cutoff with the best MOTA. Predictions need
``track_ids ≥ 0``. Default cutoffs are every 0.05 (Waymo uses 0.01 steps; MOTA changes slowly
with the cutoff and 21 cutoffs keep the cost down).
"""
from dataclasses import dataclass
from typing import Dict
from typing import Sequence as Seq

import numpy as np
from scipy.optimize import linear_sum_assignment

from ...geometry import iou_3d
from .detection import CLASSES, DEFAULT_IOU
from .eval_set import EvalSet

MOT_CUTOFFS = np.round(np.linspace(0.0, 1.0, 21), 2)


@dataclass
class MOTResult:
    """MOT numbers of one class at its best cutoff (ratios are fractions of #GT)."""

    mota: float
    motp: float
    miss_ratio: float
    mismatch_ratio: float
    fp_ratio: float
    mismatches: int
    matches: int
    num_gt: int
    cutoff: float


@dataclass
class _Frame:
    gt_ids: np.ndarray
    pred_ids: np.ndarray
    pred_scores: np.ndarray
    iou: np.ndarray


def _frames(gt: EvalSet, pred: EvalSet, label: int, pairs: tuple = None) -> Dict[str, list]:
    """Per sequence name, time-ordered frames with IoU matrices of one class; ``pairs`` is
    this class's :func:`~.detection.class_pairs` result (its IoU matrices are reused)."""
    g = (gt.labels == label) & (gt.num_points != 0)
    p = pred.labels == label
    out: Dict[str, list] = {}
    gi_all, pi_all = np.flatnonzero(g), np.flatnonzero(p)
    g_sort = gi_all[np.argsort(gt.frame_id[gi_all], kind='stable')]
    p_sort = pi_all[np.argsort(pred.frame_id[pi_all], kind='stable')]
    g_f, p_f = gt.frame_id[g_sort], pred.frame_id[p_sort]
    keys = gt.frame_keys or pred.frame_keys
    known = {int(pred.frame_id[fp.pred[0]]): fp for fp in pairs[0]} if pairs else {}
    for fid in np.unique(np.concatenate([gt.frame_id[g], pred.frame_id[p]])).tolist():
        if fid in known:  # same selection and order as class_pairs: reuse its IoU
            fp = known[fid]
            gi, pi, iou = fp.gt, fp.pred, fp.iou3d
        else:
            gi = g_sort[np.searchsorted(g_f, fid, 'left'):np.searchsorted(g_f, fid, 'right')]
            pi = p_sort[np.searchsorted(p_f, fid, 'left'):np.searchsorted(p_f, fid, 'right')]
            iou = iou_3d(pred.boxes[pi], gt.boxes[gi]).astype(np.float64) if len(
                pi) and len(gi) else np.zeros((len(pi), len(gi)))
        seq_name, frame_idx = keys.get(fid, ('?', fid))
        out.setdefault(seq_name, []).append((frame_idx, _Frame(
            gt.track_ids[gi], pred.track_ids[pi], pred.scores[pi], iou)))
    return {k: [f for _, f in sorted(v, key=lambda t: t[0])] for k, v in out.items()}


def _count(sequences: Dict[str, list], cutoff: float, thr: float) -> tuple:
    misses = fps = mismatches = matches = 0
    dist = 0.0
    for frames in sequences.values():
        last: Dict[int, int] = {}
        for fr in frames:
            keep = fr.pred_scores >= cutoff
            pids = fr.pred_ids[keep]
            iou = fr.iou[keep]
            n_p, n_g = iou.shape
            gt_match = np.full(n_g, -1)
            pred_used = np.zeros(n_p, bool)
            for j, gid in enumerate(fr.gt_ids):
                h = last.get(int(gid))
                if h is None:
                    continue
                cand = np.flatnonzero((pids == h) & ~pred_used)
                if cand.size and iou[cand[0], j] >= thr:
                    gt_match[j] = cand[0]
                    pred_used[cand[0]] = True
            free_p, free_g = np.flatnonzero(~pred_used), np.flatnonzero(gt_match < 0)
            if free_p.size and free_g.size:
                sub = iou[np.ix_(free_p, free_g)]
                r, c = linear_sum_assignment(np.where(sub >= thr, sub, 0.0), maximize=True)
                ok = sub[r, c] >= thr
                for pi, gj in zip(free_p[r[ok]], free_g[c[ok]]):
                    gt_match[gj] = pi
                    pred_used[pi] = True
            for j, pi in enumerate(gt_match):
                gid = int(fr.gt_ids[j])
                if pi < 0:
                    misses += 1
                    continue
                matches += 1
                dist += 1.0 - iou[pi, j]
                h = int(pids[pi])
                if gid in last and last[gid] != h:
                    mismatches += 1
                last[gid] = h
            fps += int(n_p - pred_used.sum())
    return misses, fps, mismatches, matches, dist


def evaluate_mot(gt: EvalSet, pred: EvalSet, thresholds: Dict[str, float] = None,
                 classes: Seq[str] = CLASSES, cutoffs: np.ndarray = MOT_CUTOFFS,
                 pairs: Dict[int, tuple] = None) -> Dict[str, MOTResult]:
    """MOT metrics per class name (classes without GT are absent); ``pairs`` as in
    :func:`~.detection.evaluate_detection`."""
    thresholds = dict(DEFAULT_IOU if thresholds is None else thresholds)
    results = {}
    for label, name in enumerate(classes):
        num_gt = int(((gt.labels == label) & (gt.num_points != 0)).sum())
        if num_gt == 0:
            continue
        seqs = _frames(gt, pred, label, pairs[label] if pairs else None)
        best = None
        for cutoff in cutoffs:
            misses, fps, mism, matches, dist = _count(seqs, float(cutoff), thresholds[name])
            mota = 1.0 - (misses + fps + mism) / num_gt
            if best is None or mota > best.mota:
                best = MOTResult(mota, dist / matches if matches else float('nan'),
                                 misses / num_gt, mism / num_gt, fps / num_gt, mism, matches,
                                 num_gt, float(cutoff))
        results[name] = best
    return results
