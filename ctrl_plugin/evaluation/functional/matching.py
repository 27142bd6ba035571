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
    rows = []
    pair_comp = comp_p[ip]
    # fast path: components with exactly one admissible pair
    pairs_per_comp = np.bincount(pair_comp, minlength=p + g)
    single = pairs_per_comp[pair_comp] == 1
    rows.append((ip[single], ig[single], iou[ip[single], ig[single]],
                 np.zeros(single.sum(), np.int64), n_in[ip[single]]))
    for c in np.unique(pair_comp[~single]):
        preds = np.flatnonzero(comp_p == c)
        gts = np.flatnonzero(comp_g == c)
        order = preds[np.argsort(-scores[preds], kind='stable')]
        counts = n_in[order]
        sub = iou[np.ix_(order, gts)]
        weight = np.where(sub >= threshold, sub, 0.0)
        for m in range(1, len(order) + 1):
            hi = counts[m - 1]                       # prefix m holds while c < counts[m-1]
            lo = counts[m] if m < len(order) else 0  # ... and c >= counts[m]
            if hi <= lo:
                continue
            r, k = linear_sum_assignment(weight[:m], maximize=True)
            ok = sub[r, k] >= threshold
            r, k = r[ok], k[ok]
            rows.append((order[r], gts[k], sub[r, k], np.full(r.size, lo, np.int64),
                         np.full(r.size, hi, np.int64)))
    cols = [np.concatenate(x) for x in zip(*rows)]
    return CutoffMatches(cols[0].astype(np.int64), cols[1].astype(np.int64),
                         cols[2].astype(np.float64), cols[3].astype(np.int64),
                         cols[4].astype(np.int64))
