"""Error statistics of a base detector against GT: how its errors behave along a track.

These are **our** definitions (no official metric exists); they are the calibration
statistics by which the simulated detector is compared with a real learned one (PointRCNN on
KITTI tracking, reference values in ``benchmarks/bench_detector_realism.py``).

Matching, per class and frame: the detections of the class (all scores) and the GT boxes of
the class are paired greedily by ascending BEV centre distance, a pair admissible below the
class's gate (:data:`GATES`, metres), each detection and GT box used once.

Error of a matched detection, in its GT box's frame (GT heading θ):

* ``long``, ``lat``: the BEV centre offset rotated by −θ (along / across the GT heading), m;
* ``z``: the offset of the box **centre** heights (``z_bottom + h / 2``), m;
* ``rel_l``, ``rel_w``, ``rel_h``: ``det / gt − 1``;
* ``yaw``: ``det − gt`` wrapped to (−π, π], then folded to (−π/2, π/2]; a wrapped error beyond
  π/2 is a **flip**, and its folded residual is the error.

Over the GT tracks with at least ``min_track_frames`` matched frames, per component:
``rms``; ``bias`` share (between-track share of the variance); ``rho1`` (Pearson correlation
of the within-track deviations of consecutive matched frames); ``ma5`` (RMS left by an ideal
5-frame smoother, relative to the RMS). Per class, over all matched detections: flip rate,
score~accuracy (Spearman of score against minus the BEV centre error), TP-vs-FP AUC
(probability that a matched detection scores above an unmatched one, ties half) and FP share.

Boxes: mmdet3d LiDAR ``(x, y, z_bottom, l, w, h, yaw)``, any frame shared by the GT and the
detections of a frame (ego frames in the project's sequences).
"""
import math
from dataclasses import dataclass, field
from typing import Dict, List, Mapping, NamedTuple, Optional, Sequence

import numpy as np
from scipy.stats import rankdata, spearmanr

from ...geometry import wrap_yaw
from ...structures import DEFAULT_CLASSES

#: matching gate of each class, BEV centre distance (m)
GATES = {'Car': 2.0, 'Pedestrian': 1.0, 'Cyclist': 1.5}
#: the error components, in table order
COMPONENTS = ('long', 'lat', 'z', 'rel_l', 'rel_w', 'rel_h', 'yaw')


@dataclass
class ComponentStats:
    """Statistics of one error component (see module docstring); NaN where undefined."""

    rms: float
    bias: float
    rho1: float
    ma5: float


@dataclass
class ClassErrorStats:
    """Error statistics of one class.

    Attributes:
        components: component name (:data:`COMPONENTS`) → :class:`ComponentStats`.
        tracks: GT tracks with at least ``min_track_frames`` matched frames.
        boxes: matched boxes of those tracks.
        matched, unmatched: matched / unmatched detections (all tracks, all scores).
        flip_rate, score_accuracy, auc, fp_share: per-class statistics (module docstring).
    """

    components: Dict[str, ComponentStats]
    tracks: int
    boxes: int
    matched: int
    unmatched: int
    flip_rate: float
    score_accuracy: float
    auc: float
    fp_share: float


@dataclass
class MatchedErrors:
    """The matched pairs of one class over many frames (inputs of the statistics).

    Attributes:
        track: ``(M,)`` str, the GT track of each match (made unique per sequence by the
            caller, e.g. ``'<sequence>/<track id>'``).
        frame: ``(M,)`` int, the frame index of each match within its sequence.
        errors: ``(M, 7)`` float, the components in :data:`COMPONENTS` order.
        flipped: ``(M,)`` bool, the heading error before folding exceeds π/2.
        bev_error: ``(M,)`` float, BEV centre distance (m).
        score: ``(M,)`` float, the matched detection's score.
        unmatched_scores: ``(U,)`` float, the scores of the unmatched detections.
    """

    track: np.ndarray
    frame: np.ndarray
    errors: np.ndarray
    flipped: np.ndarray
    bev_error: np.ndarray
    score: np.ndarray
    unmatched_scores: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def concatenate(cls, parts: Sequence['MatchedErrors']) -> 'MatchedErrors':
        """All matches of ``parts`` in one."""
        if not parts:
            return cls(np.zeros(0, str), np.zeros(0, np.int64), np.zeros((0, 7)),
                       np.zeros(0, bool), np.zeros(0), np.zeros(0))
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in (
            'track', 'frame', 'errors', 'flipped', 'bev_error', 'score', 'unmatched_scores')))


def greedy_centre_match(det_xy: np.ndarray, gt_xy: np.ndarray, gate: float) -> np.ndarray:
    """Greedy matching by ascending BEV centre distance.

    Args:
        det_xy: ``(D, 2)`` detection centres, m. gt_xy: ``(G, 2)`` GT centres, m.
        gate: a pair is admissible when its distance is strictly below ``gate`` (m).

    Returns:
        ``(D,)`` int: the matched GT index of each detection, ``-1`` for none.
    """
    out = np.full(len(det_xy), -1, np.int64)
    if not len(det_xy) or not len(gt_xy):
        return out
    dist = np.linalg.norm(det_xy[:, None, :2] - gt_xy[None, :, :2], axis=-1)
    di, gi = np.nonzero(dist < gate)
    order = np.argsort(dist[di, gi], kind='stable')
    used_g = np.zeros(len(gt_xy), bool)
    for k in order:
        d, g = di[k], gi[k]
        if out[d] < 0 and not used_g[g]:
            out[d] = g
            used_g[g] = True
    return out


def box_errors(det: np.ndarray, gt: np.ndarray) -> tuple:
    """Errors of ``(M, 7)`` detections against their ``(M, 7)`` GT boxes.

    Returns:
        ``(errors (M, 7) in COMPONENTS order, flipped (M,) bool, bev_error (M,) m)``.
    """
    det = np.asarray(det, np.float64).reshape(-1, 7)
    gt = np.asarray(gt, np.float64).reshape(-1, 7)
    dx, dy = det[:, 0] - gt[:, 0], det[:, 1] - gt[:, 1]
    c, s = np.cos(gt[:, 6]), np.sin(gt[:, 6])
    long, lat = c * dx + s * dy, -s * dx + c * dy
    dz = (det[:, 2] + det[:, 5] / 2) - (gt[:, 2] + gt[:, 5] / 2)
    rel = det[:, 3:6] / gt[:, 3:6] - 1.0
    wrapped = wrap_yaw(det[:, 6] - gt[:, 6])  # [−π, π): an exact flip is −π, folded to 0
    flipped = np.abs(wrapped) > np.pi / 2
    folded = np.where(wrapped > np.pi / 2, wrapped - np.pi,
                      np.where(wrapped <= -np.pi / 2, wrapped + np.pi, wrapped))
    errors = np.stack([long, lat, dz, rel[:, 0], rel[:, 1], rel[:, 2], folded], 1)
    return errors, flipped, np.hypot(dx, dy)


def match_frame(det_boxes: np.ndarray, det_scores: np.ndarray, gt_boxes: np.ndarray,
                gt_ids: np.ndarray, frame: int, gate: float, prefix: str = ''
                ) -> MatchedErrors:
    """Matches and errors of one class in one frame (detections and GT of that class)."""
    det_boxes = np.asarray(det_boxes, np.float64).reshape(-1, 7)
    gt_boxes = np.asarray(gt_boxes, np.float64).reshape(-1, 7)
    det_scores = np.asarray(det_scores, np.float64).reshape(-1)
    m = greedy_centre_match(det_boxes[:, :2], gt_boxes[:, :2], gate)
    hit = m >= 0
    errors, flipped, bev = box_errors(det_boxes[hit], gt_boxes[m[hit]])
    ids = np.asarray([f'{prefix}{t}' for t in np.asarray(gt_ids)[m[hit]]], dtype=str)
    return MatchedErrors(ids.reshape(-1), np.full(int(hit.sum()), frame, np.int64), errors,
                         flipped, bev, det_scores[hit], det_scores[~hit])


def component_stats(track: np.ndarray, frame: np.ndarray, values: np.ndarray
                    ) -> ComponentStats:
    """rms, bias share, rho1 and ma5 of one component over the given tracks.

    Args:
        track: ``(M,)`` track of each value; frame: ``(M,)`` frame index; values: ``(M,)``.
        Frames of one track must be unique.
    """
    values = np.asarray(values, np.float64)
    if len(values) == 0:
        return ComponentStats(*(float('nan'),) * 4)
    rms = float(np.sqrt(np.mean(values ** 2)))
    _, inv = np.unique(track, return_inverse=True)
    order = np.lexsort((frame, inv))
    inv, frame, values = inv[order], np.asarray(frame)[order], values[order]
    counts = np.bincount(inv)
    means = np.bincount(inv, weights=values) / counts
    grand = values.mean()
    total = float(np.sum((values - grand) ** 2))
    bias = float(np.sum(counts * (means - grand) ** 2) / total) if total > 0 else float('nan')
    dev = values - means[inv]
    nxt = (inv[1:] == inv[:-1]) & (frame[1:] == frame[:-1] + 1)
    a, b = dev[:-1][nxt], dev[1:][nxt]
    rho1 = (float(np.corrcoef(a, b)[0, 1]) if len(a) >= 2 and a.std() > 1e-12 and b.std() > 1e-12
            else float('nan'))
    # ideal 5-frame smoother: the mean over the same track's matched frames within ±2
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    smooth = np.empty_like(values)
    for s0, n in zip(starts, counts):
        f, v = frame[s0:s0 + n], values[s0:s0 + n]
        lo = np.searchsorted(f, f - 2, side='left')
        hi = np.searchsorted(f, f + 2, side='right')
        csum = np.concatenate([[0.0], np.cumsum(v)])
        smooth[s0:s0 + n] = (csum[hi] - csum[lo]) / (hi - lo)
    mean_sq = float(np.mean(values ** 2))
    ma5 = float(math.sqrt(np.mean(smooth ** 2) / mean_sq)) if mean_sq > 0 else float('nan')
    return ComponentStats(rms, bias, rho1, ma5)


def _auc(pos: np.ndarray, neg: np.ndarray) -> float:
    """P(pos > neg) + ½ P(pos = neg), by ranks (Mann–Whitney)."""
    if not len(pos) or not len(neg):
        return float('nan')
    ranks = rankdata(np.concatenate([pos, neg]))
    u = ranks[:len(pos)].sum() - len(pos) * (len(pos) + 1) / 2
    return float(u / (len(pos) * len(neg)))


def class_error_stats(matches: MatchedErrors, min_track_frames: int = 10) -> ClassErrorStats:
    """Statistics of one class from its matches (see module docstring)."""
    tracks, counts = np.unique(matches.track, return_counts=True)
    keep_tracks = tracks[counts >= min_track_frames]
    keep = np.isin(matches.track, keep_tracks)
    comps = {name: component_stats(matches.track[keep], matches.frame[keep],
                                   matches.errors[keep, i])
             for i, name in enumerate(COMPONENTS)}
    n_m, n_u = len(matches.score), len(matches.unmatched_scores)
    if n_m > 2 and np.ptp(matches.score) > 0 and np.ptp(matches.bev_error) > 0:
        score_acc = float(spearmanr(matches.score, -matches.bev_error)[0])
    else:
        score_acc = float('nan')
    return ClassErrorStats(
        comps, len(keep_tracks), int(keep.sum()), n_m, n_u,
        float(matches.flipped.mean()) if n_m else float('nan'), score_acc,
        _auc(matches.score, matches.unmatched_scores),
        n_u / (n_m + n_u) if n_m + n_u else float('nan'))


def detector_error_stats(frames: Sequence[Mapping], classes: Sequence[str],
                         gates: Optional[Mapping[str, float]] = None,
                         min_track_frames: int = 10) -> Dict[str, ClassErrorStats]:
    """Statistics per class over many frames.

    Args:
        frames: one mapping per frame with ``sequence`` (str), ``frame`` (int index within
            the sequence), ``gt_boxes`` ``(G, 7)``, ``gt_labels`` ``(G,)`` (index into
            ``classes``), ``gt_ids`` ``(G,)``, ``det_boxes`` ``(D, 7)``, ``det_scores``
            ``(D,)``, ``det_labels`` ``(D,)``; GT and detections in one frame.
        classes: class names by label index; the statistics are computed for those in
            ``gates``.
        gates: matching gate per class name (default :data:`GATES`).
        min_track_frames: matched frames a GT track needs to enter the track statistics.

    Returns:
        class name → :class:`ClassErrorStats`.
    """
    gates = dict(GATES if gates is None else gates)
    parts: Dict[str, List[MatchedErrors]] = {c: [] for c in classes if c in gates}
    for fr in frames:
        gl, dl = np.asarray(fr['gt_labels']), np.asarray(fr['det_labels'])
        for label, name in enumerate(classes):
            if name not in parts:
                continue
            g, d = gl == label, dl == label
            parts[name].append(match_frame(
                np.asarray(fr['det_boxes'])[d], np.asarray(fr['det_scores'])[d],
                np.asarray(fr['gt_boxes'])[g], np.asarray(fr['gt_ids'])[g],
                int(fr['frame']), gates[name], f'{fr["sequence"]}/'))
    return {name: class_error_stats(MatchedErrors.concatenate(p), min_track_frames)
            for name, p in parts.items()}


def error_decomposition(gt, pred, classes: Sequence[str] = DEFAULT_CLASSES,
                        gates: Optional[Mapping[str, float]] = None
                        ) -> Dict[str, ClassErrorStats]:
    """The errors of a stage's boxes per class, over **all** matched boxes (no track-length
    filter): what a stage fixes and what it leaves.

    Args:
        gt, pred: :class:`~.eval_set.EvalSet` of the GT and of the stage (same ``frame_id``
            space, each frame's boxes in one frame). GT boxes without LiDAR points are left
            out, as the detection metric drops them.
        classes: class names by label index.
        gates: matching gate per class (default :data:`GATES`).

    Returns:
        class name → :class:`ClassErrorStats` (``components[...].rms`` is the decomposition;
        bias / rho1 / ma5 are computed over every GT track with a match).
    """
    fids = np.array(sorted(gt.frame_keys), np.int64)
    keep = np.asarray(gt.num_points) != 0
    g = _by_frame(np.asarray(gt.frame_id)[keep], fids)
    p = _by_frame(np.asarray(pred.frame_id), fids)
    g_boxes, g_labels = np.asarray(gt.boxes)[keep][g.order], np.asarray(gt.labels)[keep][g.order]
    g_ids = np.asarray(gt.track_ids)[keep][g.order]
    p_boxes, p_scores = np.asarray(pred.boxes)[p.order], np.asarray(pred.scores)[p.order]
    p_labels = np.asarray(pred.labels)[p.order]
    frames = []
    for k, fid in enumerate(fids):
        gs, ps = slice(g.lo[k], g.hi[k]), slice(p.lo[k], p.hi[k])
        seq, idx = gt.frame_keys[int(fid)]
        frames.append(dict(sequence=seq, frame=idx, gt_boxes=g_boxes[gs], gt_labels=g_labels[gs],
                           gt_ids=g_ids[gs], det_boxes=p_boxes[ps], det_scores=p_scores[ps],
                           det_labels=p_labels[ps]))
    return detector_error_stats(frames, classes, gates, min_track_frames=1)


class _Groups(NamedTuple):
    """Rows grouped by frame: the rows of ``fids[k]`` are ``order[lo[k]:hi[k]]`` (in their
    original order)."""

    order: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


def _by_frame(frame_id: np.ndarray, fids: np.ndarray) -> _Groups:
    order = np.argsort(frame_id, kind='stable')
    ordered = frame_id[order]
    return _Groups(order, np.searchsorted(ordered, fids, 'left'),
                   np.searchsorted(ordered, fids, 'right'))
