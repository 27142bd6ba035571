"""MOT metrics with the semantics of Waymo's tracking op: MOTA, MOTP, miss / mismatch / FP
ratios, per class.

Per class, at LEVEL_2 (every GT with > 0 points), for each score cutoff (101 by default,
``0.00 … 1.00``), each sequence is walked frame by frame (CLEAR-MOT's mapping procedure as the
official ``mot.cc`` implements it), with a one-to-one mapping ``M`` of GT track → prediction
track carried from frame to frame:

1. **continuation**: a pair ``(o, h)`` of ``M`` is kept if both are in this frame and
   ``IoU(o, h) ≥ threshold``;
2. the remaining GT and predictions are matched by the Hungarian algorithm maximising IoU
   over pairs with ``IoU ≥ threshold``;
3. **mismatches** of a new match ``(o, h)``: +1 if ``M`` mapped ``o`` to another track; +1 if
   ``M`` mapped ``h`` to another GT ``o'`` that is absent from this frame;
4. update: ``M[o] = h`` for every match of the frame, and a GT ``o'`` whose track ``h`` was
   taken by another GT (and that is not matched itself in this frame) is **evicted** from
   ``M`` — so its later re-acquisition by any track is not a switch.

py-motmetrics differs in 3–4: it keeps ``last[o]`` for ever and never evicts
(``rules='motmetrics'`` reproduces it, for the cross-check against ``motmetrics``).

``MOTA = 1 − (misses + FP + mismatches) / #GT``, ``MOTP = mean(1 − IoU)`` over matches (lower
is better; 0 without matches). The reported numbers are those of the lowest cutoff with the
best MOTA; as in the official op, **if no cutoff reaches MOTA > 0 every number is 0** (with
``rules='motmetrics'``: the best MOTA, however negative, and MOTP NaN without matches).
Predictions need ``track_ids ≥ 0``.

Speed: the official walk runs once per cutoff; here each frame is processed for all cutoffs
at once (``(C, K)`` arrays over cutoffs × admissible pairs); the Hungarian step is only run
where a cutoff's remaining admissible pairs are not already one-to-one, once per distinct
set of available pairs.

**Id flicker** (ours, not an official metric): at the chosen cutoff, the share of GT objects
(LEVEL_2 GT tracks of the class) whose matched track id changes at least twice within
``FLICKER_WINDOW`` (10) consecutive frames — what a person reviewing the labels sees as
flicker, e.g. an object covered by a chain of one-frame tracks. A change is a matched frame
whose track differs from the object's previous matched frame (frames without a match do not
count; re-acquiring the same track is no change). Not computed with ``rules='motmetrics'``.

Documented limits (not targets): float32 IoU of the official op near a threshold, and
duplicate track ids inside one frame (the official op ignores all but one of them; here each
counts).
"""
from dataclasses import dataclass
from typing import Dict, NamedTuple, Optional, Tuple
from typing import Sequence as Seq

import numpy as np
from scipy.optimize import linear_sum_assignment

from ...geometry import iou_3d
from .detection import CLASSES, DEFAULT_CUTOFFS, DEFAULT_IOU
from .eval_set import EvalSet

MOT_CUTOFFS = DEFAULT_CUTOFFS
MOT_RULES = ('waymo', 'motmetrics')
FLICKER_WINDOW = 10


@dataclass
class MOTResult:
    """MOT numbers of one class at its best cutoff (ratios are fractions of #GT).

    Attributes:
        mota, motp: MOTA and MOTP (mean ``1 − IoU`` of the matches).
        miss_ratio, mismatch_ratio, fp_ratio: misses, mismatches and FP over #GT.
        mismatches, matches: counts at the chosen cutoff.
        num_gt: LEVEL_2 GT boxes of the class (> 0 points).
        cutoff: the chosen score cutoff (0 when no cutoff has MOTA > 0).
        flicker: share of GT objects with id flicker at that cutoff (module doc; NaN with
            ``rules='motmetrics'``); num_objects: GT objects of the class.
    """

    mota: float
    motp: float
    miss_ratio: float
    mismatch_ratio: float
    fp_ratio: float
    mismatches: int
    matches: int
    num_gt: int
    cutoff: float
    flicker: float = float('nan')
    num_objects: int = 0

    @property
    def flicker_pct(self) -> float:
        """Id flicker as % of the GT objects."""
        return 100.0 * self.flicker


@dataclass
class _Frame:
    """One frame of one class: ids, scores, and the IoU either as a dense ``(P, G)`` matrix
    or as the sparse pairs of a :class:`~.detection.FramePairs` (memory ∝ pairs)."""

    gt_ids: np.ndarray
    pred_ids: np.ndarray
    pred_scores: np.ndarray
    dense: Optional[np.ndarray] = None
    pairs: Optional[object] = None
    frame_idx: int = -1

    @property
    def iou(self) -> np.ndarray:
        """``(P, G)`` IoU (built on access when stored sparse)."""
        return self.dense if self.dense is not None else self.pairs.iou3d

    def admissible(self, thr: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows, columns and IoU of the pairs with ``IoU >= thr``, row-major order."""
        if self.dense is not None:
            ii, jj = np.nonzero(self.dense >= thr)
            return ii, jj, self.dense[ii, jj]
        fp = self.pairs
        keep = np.flatnonzero(fp.pair_iou3d >= thr)
        order = keep[np.lexsort((fp.pair_g[keep], fp.pair_p[keep]))]
        return fp.pair_p[order], fp.pair_g[order], fp.pair_iou3d[order]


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
            gi, pi, iou = fp.gt, fp.pred, None
        else:
            gi = g_sort[np.searchsorted(g_f, fid, 'left'):np.searchsorted(g_f, fid, 'right')]
            pi = p_sort[np.searchsorted(p_f, fid, 'left'):np.searchsorted(p_f, fid, 'right')]
            iou = iou_3d(pred.boxes[pi], gt.boxes[gi]).astype(np.float64) if len(
                pi) and len(gi) else np.zeros((len(pi), len(gi)))
        seq_name, frame_idx = keys.get(fid, ('?', fid))
        out.setdefault(seq_name, []).append((frame_idx, _Frame(
            gt.track_ids[gi], pred.track_ids[pi], pred.scores[pi], iou,
            known.get(fid) if iou is None else None, int(frame_idx))))
    return {k: [f for _, f in sorted(v, key=lambda t: t[0])] for k, v in out.items()}


def _count_motmetrics(sequences: Dict[str, list], cutoff: float, thr: float) -> tuple:
    """py-motmetrics' rules at one cutoff: ``last[gt]`` kept for ever, no eviction."""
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


class _Counts(NamedTuple):
    """Per-cutoff ``(C,)`` totals of one class."""

    misses: np.ndarray
    fps: np.ndarray
    mismatches: np.ndarray
    matches: np.ndarray
    dist: np.ndarray


def _dense(ids: np.ndarray) -> Tuple[np.ndarray, int]:
    uniq, inv = np.unique(ids, return_inverse=True)
    return inv.astype(np.int64), len(uniq)


def _count_waymo(sequences: Dict[str, list], cutoffs: np.ndarray, thr: float,
                 record: Optional[list] = None) -> _Counts:
    """The official walk (module doc) for all cutoffs at once; with ``record`` (one cutoff)
    the matches are appended to it as ``(sequence, frame index, GT ids, track ids)``."""
    n_c = len(cutoffs)
    tot = _Counts(*(np.zeros(n_c) for _ in range(5)))
    for seq_name, frames in sequences.items():
        g_all, n_g = _dense(np.concatenate([f.gt_ids for f in frames] + [np.zeros(0, int)]))
        p_all, n_p = _dense(np.concatenate([f.pred_ids for f in frames] + [np.zeros(0, int)]))
        gm = np.full((n_c, max(n_g, 1)), -1, np.int64)   # M: GT → prediction track
        pm = np.full((n_c, max(n_p, 1)), -1, np.int64)   # its inverse
        go = po = 0
        for fr in frames:
            gid, pid = g_all[go:go + len(fr.gt_ids)], p_all[po:po + len(fr.pred_ids)]
            go, po = go + len(gid), po + len(pid)
            inside = cutoffs[:, None] <= fr.pred_scores[None, :]          # (C, P)
            n_in = inside.sum(axis=1)
            ii, jj, piou = fr.admissible(thr)
            if ii.size == 0:
                tot.misses[:] += len(gid)
                tot.fps[:] += n_in
                continue
            pg, pp = gid[jj], pid[ii]                                     # (K,) track ids
            cont = inside[:, ii] & (gm[:, pg] == pp[None, :])             # (C, K)
            used_p = np.zeros_like(inside)
            used_g = np.zeros((n_c, len(gid)), bool)
            cr, ck = np.nonzero(cont)
            used_p[cr, ii[ck]] = True
            used_g[cr, jj[ck]] = True
            avail = inside[:, ii] & ~used_p[:, ii] & ~used_g[:, jj]
            deg_p = np.zeros_like(used_p, dtype=np.int64)
            deg_g = np.zeros_like(used_g, dtype=np.int64)
            ar, ak = np.nonzero(avail)
            np.add.at(deg_p, (ar, ii[ak]), 1)
            np.add.at(deg_g, (ar, jj[ak]), 1)
            matched = cont | (avail & (deg_p[:, ii] == 1) & (deg_g[:, jj] == 1))
            hard = avail & ~matched
            if hard.any():
                _hungarian(matched, avail, np.flatnonzero(hard.any(axis=1)), ii, jj, piou)
            n_match = matched.sum(axis=1)
            tot.misses[:] += len(gid) - n_match
            tot.fps[:] += n_in - n_match
            tot.matches[:] += n_match
            tot.dist[:] += (matched * (1.0 - piou)[None, :]).sum(axis=1)
            # mismatches and the mapping update, over the matched (cutoff, pair) cells
            mr, mk = np.nonzero(matched)
            mg, mp = pg[mk], pp[mk]
            if record is not None:
                record.append((seq_name, fr.frame_idx, mg, mp))
            prev, other = gm[mr, mg], pm[mr, mp]
            present = np.zeros(max(n_g, 1), bool)
            present[gid] = True
            newly = np.zeros((n_c, max(n_g, 1)), bool)
            newly[mr, mg] = True
            switch = (prev >= 0) & (prev != mp)
            taken = (other >= 0) & (other != mg)
            mism = switch.astype(np.int64) + (taken & ~present[np.maximum(other, 0)])
            np.add.at(tot.mismatches, mr, mism)
            evict = taken & ~newly[mr, np.maximum(other, 0)]
            gm[mr[evict], other[evict]] = -1
            pm[mr[switch], prev[switch]] = -1
            gm[mr, mg] = mp
            pm[mr, mp] = mg
    return tot


def _hungarian(matched: np.ndarray, avail: np.ndarray, cut_rows: np.ndarray, ii: np.ndarray,
               jj: np.ndarray, piou: np.ndarray) -> None:
    """Fill ``matched[c]`` for the cutoffs ``cut_rows`` whose available admissible pairs are
    not one-to-one: one solve per distinct availability row. The pairs of a GT whose
    predictions have no other available GT (a star around the GT, the common case) take the
    best-IoU prediction directly; only the remaining pairs go to the Hungarian solver."""
    uniq, inverse = np.unique(avail[cut_rows], axis=0, return_inverse=True)
    inverse = inverse.ravel()
    n_p, n_g = int(ii.max()) + 1, int(jj.max()) + 1
    for u, row in enumerate(uniq):
        ks = np.flatnonzero(row)
        p_k, g_k = ii[ks], jj[ks]
        deg_p = np.bincount(p_k, minlength=n_p)
        bad_g = np.bincount(g_k, weights=(deg_p[p_k] > 1).astype(float), minlength=n_g)
        star = bad_g[g_k] == 0
        s_ks = ks[star]
        s_ks = s_ks[np.lexsort((-piou[s_ks], jj[s_ks]))]
        first = np.ones(len(s_ks), bool)
        first[1:] = jj[s_ks][1:] != jj[s_ks][:-1]
        chosen = [s_ks[first]]
        rest = ks[~star]
        if rest.size:
            ps, pi = np.unique(ii[rest], return_inverse=True)
            gs, gi = np.unique(jj[rest], return_inverse=True)
            weight = np.zeros((len(ps), len(gs)))
            weight[pi, gi] = piou[rest]
            r, c = linear_sum_assignment(weight, maximize=True)
            lookup = np.full((len(ps), len(gs)), -1)
            lookup[pi, gi] = rest
            picked = lookup[r, c]
            chosen.append(picked[picked >= 0])
        chosen = np.concatenate(chosen)
        cuts = cut_rows[inverse == u]
        matched[np.ix_(cuts, ks)] = False
        matched[np.ix_(cuts, chosen)] = True


def id_flicker(matches: list, num_objects: int, window: int = FLICKER_WINDOW) -> float:
    """Share of ``num_objects`` GT objects with id flicker (module doc) from the recorded
    matches ``[(sequence, frame index, GT ids (M,), track ids (M,))]`` of one cutoff."""
    if num_objects == 0:
        return float('nan')
    if not matches:
        return 0.0
    seq = np.concatenate([np.full(len(m[2]), i) for i, m in enumerate(matches)])
    names = {}
    seq_id = np.array([names.setdefault(matches[i][0], len(names)) for i in seq], np.int64)
    frame = np.concatenate([np.full(len(m[2]), m[1]) for m in matches]).astype(np.int64)
    gid = np.concatenate([m[2] for m in matches]).astype(np.int64)
    tid = np.concatenate([m[3] for m in matches]).astype(np.int64)
    order = np.lexsort((frame, gid, seq_id))
    seq_id, frame, gid, tid = seq_id[order], frame[order], gid[order], tid[order]
    same = (seq_id[1:] == seq_id[:-1]) & (gid[1:] == gid[:-1])
    change = np.flatnonzero(same & (tid[1:] != tid[:-1])) + 1  # rows where the id changes
    if len(change) < 2:
        return 0.0
    # two changes of one object less than `window` frames apart
    c_obj = seq_id[change] * (gid.max() + 1) + gid[change]
    close = (c_obj[1:] == c_obj[:-1]) & (frame[change[1:]] - frame[change[:-1]] < window)
    return len(np.unique(c_obj[1:][close])) / num_objects


def evaluate_mot(gt: EvalSet, pred: EvalSet, thresholds: Dict[str, float] = None,
                 classes: Seq[str] = CLASSES, cutoffs: np.ndarray = MOT_CUTOFFS,
                 pairs: Dict[int, tuple] = None, rules: str = 'waymo') -> Dict[str, MOTResult]:
    """MOT metrics per class name (classes without GT are absent).

    Args:
        gt, pred: :class:`EvalSet` with shared ``frame_id`` values; ``pred.track_ids ≥ 0``.
        thresholds: class name → IoU threshold (default vehicle 0.7, others 0.5).
        classes: class names in label order.
        cutoffs: ascending score cutoffs (default the official 101).
        pairs: ``{label: class_pairs(gt, pred, label)}`` as in
            :func:`~.detection.evaluate_detection` (optional, saves the IoU).
        rules: ``'waymo'`` (official, default) or ``'motmetrics'`` (py-motmetrics' mismatch
            rule and reporting; see the module doc).
    """
    if rules not in MOT_RULES:
        raise ValueError(f'evaluate_mot: rules must be one of {MOT_RULES}, got {rules!r}')
    thresholds = dict(DEFAULT_IOU if thresholds is None else thresholds)
    cutoffs = np.asarray(cutoffs, np.float64)
    results = {}
    for label, name in enumerate(classes):
        num_gt = int(((gt.labels == label) & (gt.num_points != 0)).sum())
        if num_gt == 0:
            continue
        seqs = _frames(gt, pred, label, pairs[label] if pairs else None)
        if rules == 'waymo':
            best = _best_waymo(_count_waymo(seqs, cutoffs, thresholds[name]), cutoffs, num_gt)
            matches: list = []
            _count_waymo(seqs, np.array([best.cutoff]), thresholds[name], record=matches)
            g = (gt.labels == label) & (gt.num_points != 0)
            best.num_objects = len({(gt.frame_keys.get(int(f), ('?', 0))[0], int(t)) for f, t
                                    in zip(gt.frame_id[g], gt.track_ids[g])})
            best.flicker = id_flicker(matches, best.num_objects)
            results[name] = best
            continue
        best = None
        for cutoff in cutoffs:
            misses, fps, mism, matches, dist = _count_motmetrics(seqs, float(cutoff),
                                                                 thresholds[name])
            mota = 1.0 - (misses + fps + mism) / num_gt
            if best is None or mota > best.mota:
                best = MOTResult(mota, dist / matches if matches else float('nan'),
                                 misses / num_gt, mism / num_gt, fps / num_gt, mism, matches,
                                 num_gt, float(cutoff))
        results[name] = best
    return results


def _best_waymo(counts: _Counts, cutoffs: np.ndarray, num_gt: int) -> MOTResult:
    """The official choice: the lowest cutoff with the highest MOTA, if that MOTA is > 0;
    otherwise every number is 0."""
    mota = 1.0 - (counts.misses + counts.fps + counts.mismatches) / num_gt
    k = int(np.argmax(mota))
    if not mota[k] > 0:
        return MOTResult(0.0, 0.0, 0.0, 0.0, 0.0, 0, 0, num_gt, 0.0)
    m = counts.matches[k]
    return MOTResult(float(mota[k]), float(counts.dist[k] / m) if m else 0.0,
                     float(counts.misses[k] / num_gt), float(counts.mismatches[k] / num_gt),
                     float(counts.fps[k] / num_gt), int(counts.mismatches[k]), int(m), num_gt,
                     float(cutoffs[k]))
