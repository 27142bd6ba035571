"""Data association of predicted track boxes with detections (pure functions).

Shape shorthand: T tracks, D detections; boxes are world-frame LiDAR ``(·, 7)``.
"""
from typing import NamedTuple, Optional, Tuple

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..geometry import giou_3d, iou_3d
from ..geometry.nms import greedy_keep


class Association(NamedTuple):
    """Result of :func:`associate` (int64 index arrays).

    Attributes:
        track_idx, det_idx: ``(K,)`` matched pairs.
        affinity: ``(K,)`` IoU (or GIoU) of each pair.
        unmatched_tracks: ``(T − K,)``; unmatched_dets: ``(D − K,)``.
    """

    track_idx: np.ndarray
    det_idx: np.ndarray
    affinity: np.ndarray
    unmatched_tracks: np.ndarray
    unmatched_dets: np.ndarray


def affinity(track_boxes: np.ndarray, det_boxes: np.ndarray, metric: str = 'iou'
             ) -> np.ndarray:
    """``(T, D)`` float64 3D IoU (``'iou'``) or GIoU (``'giou'``) of world-frame boxes."""
    if metric == 'iou':
        return iou_3d(track_boxes, det_boxes).astype(np.float64)
    if metric == 'giou':
        return giou_3d(track_boxes, det_boxes).astype(np.float64)
    raise ValueError(f"metric must be 'iou' or 'giou', got {metric!r}")


def associate(track_boxes: np.ndarray, det_boxes: np.ndarray, threshold: float = 0.1,
              metric: str = 'iou', aff: np.ndarray = None) -> Association:
    """Hungarian matching maximising the summed affinity over pairs with affinity ≥
    ``threshold`` (cost ``1 − affinity``); ``metric`` is ``'iou'`` (3D IoU) or ``'giou'``;
    a precomputed ``(T, D)`` affinity ``aff`` may be passed instead of being computed."""
    t, d = len(track_boxes), len(det_boxes)
    empty = np.zeros(0, np.int64)
    if t == 0 or d == 0:
        return Association(empty, empty, np.zeros(0), np.arange(t), np.arange(d))
    if aff is None:
        aff = affinity(track_boxes, det_boxes, metric)
    ok = aff >= threshold
    if not ok.any():
        return Association(empty, empty, np.zeros(0), np.arange(t), np.arange(d))
    rows = np.flatnonzero(ok.any(axis=1))
    cols = np.flatnonzero(ok.any(axis=0))
    sub = aff[np.ix_(rows, cols)]
    cost = np.where(sub >= threshold, 1.0 - sub, 1e6)
    r, c = linear_sum_assignment(cost)
    good = sub[r, c] >= threshold
    ti, di = rows[r[good]], cols[c[good]]
    free_t, free_d = np.ones(t, bool), np.ones(d, bool)
    free_t[ti] = False
    free_d[di] = False
    return Association(ti.astype(np.int64), di.astype(np.int64), aff[ti, di],
                       np.flatnonzero(free_t), np.flatnonzero(free_d))


def associate_sparse(num_tracks: int, num_dets: int, track_idx: np.ndarray,
                     det_idx: np.ndarray, aff: np.ndarray, threshold: float = 0.1
                     ) -> Association:
    """:func:`associate` from candidate pairs only (``track_idx``, ``det_idx``, ``aff``:
    ``(K,)`` each; all other pairs have affinity 0 < threshold, i.e. cannot match)."""
    ok = aff >= threshold
    ti_all, dj_all, a_all = track_idx[ok], det_idx[ok], aff[ok]
    empty = np.zeros(0, np.int64)
    if ti_all.size == 0:
        return Association(empty, empty, np.zeros(0), np.arange(num_tracks),
                           np.arange(num_dets))
    rows, r_inv = np.unique(ti_all, return_inverse=True)
    cols, c_inv = np.unique(dj_all, return_inverse=True)
    cost = np.full((len(rows), len(cols)), 1e6)
    cost[r_inv, c_inv] = 1.0 - a_all
    r, c = linear_sum_assignment(cost)
    good = cost[r, c] < 1e6
    ti, di = rows[r[good]], cols[c[good]]
    sub_aff = np.zeros((len(rows), len(cols)))
    sub_aff[r_inv, c_inv] = a_all
    free_t, free_d = np.ones(num_tracks, bool), np.ones(num_dets, bool)
    free_t[ti] = False
    free_d[di] = False
    return Association(ti.astype(np.int64), di.astype(np.int64), sub_aff[r[good], c[good]],
                       np.flatnonzero(free_t), np.flatnonzero(free_d))


def associate_cascade(num_tracks: int, num_dets: int, track_idx: np.ndarray,
                      det_idx: np.ndarray, aff: np.ndarray, priority: np.ndarray,
                      threshold: float = 0.1) -> Association:
    """Two-tier :func:`associate_sparse`: the tracks with ``priority`` (``(T,)`` bool) are
    matched first; the others then compete for the detections left."""
    first = associate_sparse(num_tracks, num_dets, track_idx, det_idx,
                             np.where(priority[track_idx], aff, 0.0), threshold)
    taken_t = np.zeros(num_tracks, bool)
    taken_t[first.track_idx] = True
    taken_d = np.zeros(num_dets, bool)
    taken_d[first.det_idx] = True
    rest = ~taken_t[track_idx] & ~taken_d[det_idx]
    second = associate_sparse(num_tracks, num_dets, track_idx[rest], det_idx[rest], aff[rest],
                              threshold)
    ti = np.concatenate([first.track_idx, second.track_idx])
    di = np.concatenate([first.det_idx, second.det_idx])
    taken_t[ti] = True
    taken_d[di] = True
    return Association(ti, di, np.concatenate([first.affinity, second.affinity]),
                       np.flatnonzero(~taken_t), np.flatnonzero(~taken_d))


def associate_by_distance(track_xy: np.ndarray, det_xy: np.ndarray, track_labels: np.ndarray,
                          det_labels: np.ndarray, gates: np.ndarray) -> Association:
    """Hungarian matching on BEV centre distance: pairs of the same label with distance
    ``<= gates[track]`` (metres, ``(T,)``) are admissible, closer pairs preferred (affinity
    ``1 / (1 + d)``); ``track_xy (T, 2)``, ``det_xy (D, 2)`` in one frame."""
    dist = np.hypot(track_xy[:, None, 0] - det_xy[None, :, 0],
                    track_xy[:, None, 1] - det_xy[None, :, 1])
    ok = (dist <= gates[:, None]) & (track_labels[:, None] == det_labels[None, :])
    ti, dj = np.nonzero(ok)
    return associate_sparse(len(track_xy), len(det_xy), ti, dj, 1.0 / (1.0 + dist[ti, dj]), 0.0)


def associate_by_displacement(track_xy: np.ndarray, track_yaw: np.ndarray,
                              det_xy: np.ndarray, track_labels: np.ndarray,
                              det_labels: np.ndarray, along_gates: np.ndarray,
                              across_gates: np.ndarray) -> Association:
    """Hungarian matching on BEV centre distance with a gate per track that is long along
    its box heading and narrow across it: a same-label pair is admissible when the
    displacement from ``track_xy (T, 2)`` (heading ``track_yaw (T,)``, radians; its sign does
    not matter) to ``det_xy (D, 2)`` has ``|along| <= along_gates[track]`` and ``|across| <=
    across_gates[track]`` (metres, ``(T,)``); closer pairs preferred (affinity ``1 / (1 +
    d)``). A vehicle moves along its heading, so a fast one (or, in the sensor frame, one
    passing the moving ego) is found far ahead or behind but never far to the side."""
    dx = det_xy[None, :, 0] - track_xy[:, None, 0]
    dy = det_xy[None, :, 1] - track_xy[:, None, 1]
    c, s = np.cos(track_yaw)[:, None], np.sin(track_yaw)[:, None]
    along, across = dx * c + dy * s, -dx * s + dy * c
    ok = ((np.abs(along) <= along_gates[:, None]) & (np.abs(across) <= across_gates[:, None])
          & (track_labels[:, None] == det_labels[None, :]))
    ti, dj = np.nonzero(ok)
    dist = np.hypot(dx[ti, dj], dy[ti, dj])
    return associate_sparse(len(track_xy), len(det_xy), ti, dj, 1.0 / (1.0 + dist), 0.0)


class DistanceGates(NamedTuple):
    """Gates of the distance round, per class index (``(C,)`` arrays, metres and m/s).

    Attributes:
        base: the gate of a track seen in the previous frame with a velocity.
        max_speeds: a track seen once (no velocity) grows its gate by this per second lost.
        gate_growth: a track with a velocity grows its gate by this per second lost.
        along_speeds: the fast pass (None: off): a track seen once, in the previous frame,
            left over by the first pass may match a leftover detection up to ``base +
            along_speed · Δt`` along its heading and ``base + max_speed · Δt`` across it
            (classes whose value is not above ``max_speeds`` have no fast pass).
    """

    base: np.ndarray
    max_speeds: np.ndarray
    gate_growth: float
    along_speeds: Optional[np.ndarray] = None


def distance_round(track_xy: np.ndarray, track_yaw: np.ndarray, det_xy: np.ndarray,
                   track_labels: np.ndarray, det_labels: np.ndarray, num_obs: np.ndarray,
                   lost_s: np.ndarray, fresh: np.ndarray, gates: DistanceGates
                   ) -> Tuple[np.ndarray, np.ndarray]:
    """The tracker's distance round over candidate tracks (predicted ``track_xy (T, 2)``,
    heading ``track_yaw (T,)``, ``num_obs (T,)`` observations, ``lost_s (T,)`` seconds since
    the last one, ``fresh (T,)`` seen in the previous frame) and leftover detections
    ``det_xy (D, 2)``: :func:`associate_by_distance` within each track's circular gate, then
    the fast pass (:class:`DistanceGates`) with :func:`associate_by_displacement`. Returns
    the matched ``(track positions, detection positions)``, int64."""
    young = num_obs < 2
    circle = gates.base[track_labels] + np.where(
        young, gates.max_speeds[track_labels], gates.gate_growth) * lost_s
    first = associate_by_distance(track_xy, det_xy, track_labels, det_labels, circle)
    ti, dj = first.track_idx, first.det_idx
    if gates.along_speeds is None:
        return ti, dj
    t_left, d_left = first.unmatched_tracks, first.unmatched_dets
    lab = track_labels[t_left]
    t_left = t_left[young[t_left] & fresh[t_left]
                    & (gates.along_speeds[lab] > gates.max_speeds[lab])]
    if not len(t_left) or not len(d_left):
        return ti, dj
    lab, lost = track_labels[t_left], lost_s[t_left]
    fast = associate_by_displacement(
        track_xy[t_left], track_yaw[t_left], det_xy[d_left], lab, det_labels[d_left],
        gates.base[lab] + gates.along_speeds[lab] * lost,
        gates.base[lab] + gates.max_speeds[lab] * lost)
    return (np.concatenate([ti, t_left[fast.track_idx]]),
            np.concatenate([dj, d_left[fast.det_idx]]))


def suppress_births(birth_boxes: np.ndarray, birth_scores: np.ndarray,
                    birth_labels: np.ndarray, kept_boxes: np.ndarray, kept_labels: np.ndarray,
                    iou_threshold) -> np.ndarray:
    """Which unmatched detections may start a track: greedy in descending score, a birth
    candidate ``(B, 7)`` is suppressed when its BEV IoU with a same-label box already kept —
    a detection matched to a track in this frame (``kept_boxes (K, 7)``) or a higher-scored
    birth — exceeds ``iou_threshold`` (a float, or one per label: indexable by label, None
    for a label that is never suppressed). Returns a ``(B,)`` bool mask (True: may start a
    track); :func:`greedy_keep` with the matched detections fixed in front.

    This is the duplicate rule of birth only: a detector's shifted second box of an object
    that is already tracked starts no track of its own (NMS before association would instead
    let a high-scored false positive suppress the true detection it overlaps)."""
    b, k = len(birth_boxes), len(kept_boxes)
    if b == 0:
        return np.ones(0, bool)
    labels = np.asarray(birth_labels, np.int64)
    if np.isscalar(iou_threshold):
        thr = np.full(b, float(iou_threshold))
    else:
        per = np.array([np.nan if t is None else float(t) for t in iou_threshold])
        thr = per[labels]
    boxes = np.concatenate([np.asarray(kept_boxes).reshape(k, 7), birth_boxes])
    return greedy_keep(boxes, np.concatenate([np.zeros(k), birth_scores]),
                       np.concatenate([np.asarray(kept_labels, np.int64), labels]),
                       np.concatenate([np.full(k, np.nan), thr]),
                       np.arange(k + b) < k)[k:]
