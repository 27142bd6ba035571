"""Per-frame Hungarian matching of predictions to GT, for all score cutoffs at once.

Waymo semantics: in each frame and class, predictions with ``score ≥ cutoff`` are matched to
GT by the Hungarian algorithm maximising the summed IoU over pairs with ``IoU ≥ threshold``;
pairs below the threshold are never matched. Doing this independently for 101 cutoffs is
expensive, so we use that the graph of admissible pairs splits into small connected
components: inside a component the matching only changes when one of *its* predictions drops
out, so each component is solved once per prefix of its score-sorted predictions, and the
results are spread over the cutoffs.

Shape shorthand: P predictions, G GT, C cutoffs, R matched rows (over all cutoffs).
"""
from typing import NamedTuple

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components


class CutoffMatches(NamedTuple):
    """Matched pairs of one frame for every cutoff prefix.

    Row ``r`` says: for cutoffs ``c`` with ``cut_lo[r] ≤ c < cut_hi[r]`` (cutoff indices),
    prediction ``pred[r]`` is matched to GT ``gt[r]`` with ``iou[r]``.
    """

    pred: np.ndarray    #: (R,) int64 prediction index
    gt: np.ndarray      #: (R,) int64 GT index
    iou: np.ndarray     #: (R,) float64
    cut_lo: np.ndarray  #: (R,) int64 first cutoff index where the pair holds
    cut_hi: np.ndarray  #: (R,) int64 one past the last cutoff index


def cutoff_count(scores: np.ndarray, cutoffs: np.ndarray) -> np.ndarray:
    """``(P,)`` number of cutoffs each score passes: prediction ``i`` is in at cutoff index
    ``c`` iff ``c < cutoff_count[i]`` (``score ≥ cutoffs[c]``, cutoffs ascending)."""
    return np.searchsorted(cutoffs, scores, side='right')


def match_all_cutoffs(iou: np.ndarray, scores: np.ndarray, cutoffs: np.ndarray,
                      threshold: float) -> CutoffMatches:
    """Hungarian matching of one frame/class for every score cutoff.

    Args:
        iou: ``(P, G)`` IoU of predictions with GT.
        scores: ``(P,)`` prediction scores.
        cutoffs: ``(C,)`` ascending score cutoffs.
        threshold: minimum IoU of a match.

    Returns:
        :class:`CutoffMatches` (empty arrays when nothing can match).
    """
    p, g = iou.shape
    empty = np.zeros(0, np.int64)
    if p == 0 or g == 0:
        return CutoffMatches(empty, empty, np.zeros(0), empty, empty)
    valid = iou >= threshold
    ip, ig = np.nonzero(valid)
    if ip.size == 0:
        return CutoffMatches(empty, empty, np.zeros(0), empty, empty)
    n_in = cutoff_count(scores, cutoffs)
    if valid.sum(axis=1).max() <= 1 and valid.sum(axis=0).max() <= 1:
        # every admissible pair is its own component: matched whenever its prediction is in
        return CutoffMatches(ip.astype(np.int64), ig.astype(np.int64),
                             iou[ip, ig].astype(np.float64), np.zeros(ip.size, np.int64),
                             n_in[ip].astype(np.int64))
    graph = coo_matrix((np.ones(ip.size), (ip, p + ig)), shape=(p + g, p + g))
    _, comp = connected_components(graph, directed=False)
    comp_p, comp_g = comp[:p], comp[p:]
    pair_comp = comp_p[ip]
    # components with exactly one admissible pair: matched whenever the prediction is in
    pairs_per_comp = np.bincount(pair_comp, minlength=p + g)
    single = pairs_per_comp[pair_comp] == 1
    rows = [(ip[single], ig[single], iou[ip[single], ig[single]],
             np.zeros(single.sum(), np.int64), n_in[ip[single]])]
    gts_per_comp = np.bincount(comp_g, minlength=p + g)
    one_gt = ~single & (gts_per_comp[pair_comp] == 1)
    if one_gt.any():
        rows.append(_one_gt_components(ip[one_gt], ig[one_gt], pair_comp[one_gt], iou, scores,
                                       n_in, threshold))
    multi = np.unique(pair_comp[~single & ~one_gt])
    if multi.size:
        # members of each component, predictions in descending score order (one sort)
        p_order = np.lexsort((-scores, comp_p))
        p_start = np.searchsorted(comp_p[p_order], multi, 'left')
        p_end = np.searchsorted(comp_p[p_order], multi, 'right')
        g_order = np.argsort(comp_g, kind='stable')
        g_start = np.searchsorted(comp_g[g_order], multi, 'left')
        g_end = np.searchsorted(comp_g[g_order], multi, 'right')
        out = ([], [], [], [], [])
        for c in range(multi.size):
            order = p_order[p_start[c]:p_end[c]]
            gts = g_order[g_start[c]:g_end[c]]
            _component(order, gts, iou, n_in, threshold, out)
        if out[0]:
            rows.append(tuple(np.concatenate(x) for x in out))
    cols = [np.concatenate(x) for x in zip(*rows)]
    return CutoffMatches(cols[0].astype(np.int64), cols[1].astype(np.int64),
                         cols[2].astype(np.float64), cols[3].astype(np.int64),
                         cols[4].astype(np.int64))


def _one_gt_components(ip: np.ndarray, ig: np.ndarray, comp: np.ndarray, iou: np.ndarray,
                       scores: np.ndarray, n_in: np.ndarray, threshold: float) -> tuple:
    """All components with one GT and several predictions at once (vectorised): every
    prediction of such a component is admissible to its GT, and the matching of a prefix of
    the score-sorted predictions is the prefix's best-IoU prediction (first of ties). Inputs
    are the components' pairs; returns the five CutoffMatches columns."""
    order = np.lexsort((-scores[ip], comp))
    ip, ig, comp = ip[order], ig[order], comp[order]
    vals = iou[ip, ig]
    start = np.r_[True, comp[1:] != comp[:-1]]
    rank = np.cumsum(start) - 1                      # segment number, increasing
    shifted = vals + 2.0 * rank                      # IoU <= 1: segments never mix
    run = np.maximum.accumulate(shifted)
    is_new = start | np.r_[True, shifted[1:] > run[:-1]]
    best = np.maximum.accumulate(np.where(is_new, np.arange(len(vals)), 0))
    counts = n_in[ip]
    last = np.r_[~start[1:], False]                  # a next prefix exists in the segment
    lo = np.where(last, np.r_[counts[1:], 0], 0)
    keep = counts > lo
    return ip[best[keep]], ig[keep], vals[best[keep]], lo[keep], counts[keep]


def _component(order: np.ndarray, gts: np.ndarray, iou: np.ndarray, n_in: np.ndarray,
               threshold: float, out: tuple) -> None:
    """Matches of one connected component for each prefix of its score-sorted predictions
    ``order`` (prefix ``m`` holds for cutoff indices ``[n_in[order[m]], n_in[order[m-1]])``),
    appended to the five lists of ``out``, by the Hungarian solver once per prefix (components
    with one GT go to :func:`_one_gt_components` instead)."""
    counts = n_in[order]
    sub = iou[np.ix_(order, gts)]
    lo_all = np.append(counts[1:], 0)
    live = np.flatnonzero(counts > lo_all)          # prefixes m = k + 1 with a cutoff range
    if live.size == 0:
        return
    weight = np.where(sub >= threshold, sub, 0.0)
    r_all, k_all, lo, hi, sizes = [], [], [], [], []
    for m in live + 1:
        r, k = linear_sum_assignment(weight[:m], maximize=True)
        ok = sub[r, k] >= threshold
        r_all.append(r[ok])
        k_all.append(k[ok])
        lo.append(lo_all[m - 1])
        hi.append(counts[m - 1])
        sizes.append(int(ok.sum()))
    r, k = np.concatenate(r_all), np.concatenate(k_all)
    out[0].append(order[r])
    out[1].append(gts[k])
    out[2].append(sub[r, k])
    out[3].append(np.repeat(lo, sizes).astype(np.int64))
    out[4].append(np.repeat(hi, sizes).astype(np.int64))
