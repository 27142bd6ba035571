"""Forward immortal tracking of one sequence: the per-track state and the per-frame update
(pure numpy; no registry). :mod:`.finalize` turns the state into tracks.

World frame, LiDAR boxes ``(x, y, z_bottom, l, w, h, yaw)``; input detections are in the ego
frame of their ``ego2world`` pose; timestamps in seconds. Track rows index the state arrays in
birth order; the row is the track's id.
"""
from typing import List, NamedTuple

import numpy as np

from ..geometry import ego_to_world_boxes, iou_3d, near_pairs
from ..geometry.nms import nms_bev
from ..geometry.transforms import check_pose
from ..structures import FrameDetections, TrackSource
from .association import (
    DistanceGates,
    affinity,
    associate,
    associate_cascade,
    associate_sparse,
    distance_round,
    suppress_births,
)
from .motion_model import BatchedCVFilter, MotionModelConfig
from .options import AssociationOptions, FillingOptions
from .track_filling import extend_states


class FrameUpdate(NamedTuple):
    """What one frame's update did with its detections.

    Attributes:
        track_ids: ``(D,)`` track id given to each input detection (``-1`` when dropped by
            the score threshold or NMS).
        new_tracks: number of tracks born in this frame.
    """

    track_ids: np.ndarray
    new_tracks: int


def concat_chunks(chunks: List[tuple]) -> tuple:
    """``(rows, frames, boxes (·, 7), scores)`` of per-frame chunks, concatenated."""
    if not chunks:
        return (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 7)), np.zeros(0))
    return tuple(np.concatenate([c[i] for c in chunks]) for i in range(4))


class ForwardTracker:
    """The state of forward immortal tracking (tracks are never deleted) and its update.

    Args:
        num_classes: labels ``0 … num_classes − 1``, each class associated separately.
        association: :class:`~.options.AssociationOptions` (checked).
        filling: :class:`~.options.FillingOptions`; only ``fill_mode='predict'`` acts here
            (boxes predicted from the last observation when a track is re-matched).
        motion: the Kalman filter's :class:`~.motion_model.MotionModelConfig`.
        sequence_name: named in errors.

    State (one row per track): ``labels``, ``num_obs``, ``last_frame`` (−1 before the first
    observation), ``last_score``, ``last_state`` (the filter state after the last
    observation, ``(T, 10)``), ``first_score``; ``observations`` and ``fills`` are lists of
    per-frame ``(rows, frames, boxes, scores)`` chunks.
    """

    def __init__(self, num_classes: int, association: AssociationOptions,
                 filling: FillingOptions, motion: MotionModelConfig,
                 sequence_name: str = 'sequence') -> None:
        self.num_classes = num_classes
        self.assoc = association
        self.filling = filling
        self.motion = motion
        self.sequence_name = sequence_name
        self.distance_gates = DistanceGates(
            np.asarray(association.distance_gates, np.float64),
            np.asarray(association.max_speeds, np.float64), float(association.gate_growth),
            None if association.along_speeds is None else np.asarray(association.along_speeds,
                                                                     np.float64))
        self.kf = BatchedCVFilter(motion)
        self.timestamps: List[float] = []
        self.labels = np.zeros(0, np.int64)
        self.last_frame = np.zeros(0, np.int64)
        self.last_score = np.zeros(0)
        self.last_state = np.zeros((0, 10))
        self.first_score = np.zeros(0)
        self.num_obs = np.zeros(0, np.int64)
        self.observations: List[tuple] = []
        self.fills: List[tuple] = []

    def update(self, frame_detections: FrameDetections, timestamp: float,
               ego2world: np.ndarray) -> FrameUpdate:
        """Track one frame (see the tracker's module doc); ``ValueError`` with the state
        unchanged on a timestamp not after the previous one or a pose that is not a finite
        rigid transform."""
        a = self.assoc
        frame = len(self.timestamps)
        timestamp = float(timestamp)
        if not np.isfinite(timestamp):
            raise ValueError(f'{self.sequence_name}: frame {frame}: timestamp is not finite')
        if self.timestamps and timestamp <= self.timestamps[-1]:
            raise ValueError(f'{self.sequence_name}: frame {frame}: timestamp {timestamp} is '
                             f'not after the previous one ({self.timestamps[-1]}); frames '
                             'must be given in time order')
        ego2world = check_pose(ego2world, f'{self.sequence_name}: frame {frame}: ego2world')
        boxes = frame_detections.bboxes_3d
        if len(boxes) and not np.isfinite(boxes).all():
            raise ValueError(f'{self.sequence_name}: frame {frame}: detection boxes contain '
                             'NaN or inf')
        dt = timestamp - self.timestamps[-1] if self.timestamps else 0.0
        self.timestamps.append(timestamp)
        if len(self.kf):
            self.kf.predict(dt)
        world = ego_to_world_boxes(boxes, ego2world) if len(boxes) else np.zeros((0, 7))
        scores, labels = frame_detections.scores, frame_detections.labels
        assigned = np.full(len(boxes), -1, np.int64)
        predicted = self.kf.boxes()
        keep = scores >= a.score_threshold
        if a.nms_iou is not None and len(boxes):
            nms_keep = np.zeros(len(boxes), bool)
            for c in range(self.num_classes):
                det = np.flatnonzero((labels == c) & keep)
                nms_keep[det[nms_bev(world[det], scores[det], a.nms_iou)]] = True
            keep &= nms_keep
        pairs = self._candidates(predicted, world, labels, keep)
        matched_rows, matched_dets, new_dets = [], [], []
        for c in range(self.num_classes):
            det = np.flatnonzero((labels == c) & keep)
            rows = np.flatnonzero(self.labels == c)
            result = self._associate_class(c, rows, det, pairs, predicted, world)
            matched_rows.append(rows[result.track_idx])
            matched_dets.append(det[result.det_idx])
            new_dets.append(det[result.unmatched_dets])
        rows = np.concatenate(matched_rows).astype(np.int64)
        dets = np.concatenate(matched_dets).astype(np.int64)
        new_dets = np.concatenate(new_dets).astype(np.int64)
        if a.distance_round and len(new_dets):
            r2, d2 = self._distance_round(rows, new_dets, predicted, world, labels, timestamp)
            rows, dets = np.concatenate([rows, r2]), np.concatenate([dets, d2])
            new_dets = np.setdiff1d(new_dets, d2)
        if a.birth_iou is not None and len(new_dets):
            allowed = suppress_births(world[new_dets], scores[new_dets], labels[new_dets],
                                      world[dets], labels[dets], a.birth_iou)
            new_dets = new_dets[allowed]
        self.kf.update(rows, world[dets])
        young = self.num_obs[rows] == 1  # seen once before this frame
        if a.init_velocity and young.any():  # velocity from the first two observations
            r, d = rows[young], dets[young]
            dt = timestamp - np.asarray(self.timestamps)[self.last_frame[r]]
            self.kf.x[r, 7:10] = (world[d, :3] - self.last_state[r, :3]) / \
                np.maximum(dt, 1e-6)[:, None]
        self._predict_gaps(rows, frame)
        new = new_dets
        new_rows = self.kf.add(world[new]) if len(new) else np.zeros(0, np.int64)
        if len(new):
            self.labels = np.concatenate([self.labels, labels[new].astype(np.int64)])
            self.num_obs = np.concatenate([self.num_obs, np.zeros(len(new), np.int64)])
            self.last_frame = np.concatenate([self.last_frame, np.full(len(new), -1)])
            self.last_score = np.concatenate([self.last_score, np.zeros(len(new))])
            self.last_state = np.concatenate([self.last_state, np.zeros((len(new), 10))])
            self.first_score = np.concatenate([self.first_score, scores[new]])
        all_rows = np.concatenate([rows, new_rows])
        all_dets = np.concatenate([dets, new])
        self.observations.append((all_rows, np.full(len(all_rows), frame), world[all_dets],
                                  scores[all_dets].astype(np.float64)))
        self.last_frame[all_rows] = frame
        self.num_obs[all_rows] += 1
        self.last_score[all_rows] = scores[all_dets]
        self.last_state[all_rows] = self.kf.x[all_rows]
        assigned[all_dets] = all_rows
        return FrameUpdate(assigned, int(len(new)))

    # ------------------------------------------------------------------ internals
    def _candidates(self, predicted: np.ndarray, world: np.ndarray, labels: np.ndarray,
                    keep: np.ndarray):
        """Same-class (track, detection) pairs that can overlap, with their 3D IoU; for GIoU
        the dense matrix."""
        if self.assoc.match_metric == 'giou':  # dense (T, D), also when either side is empty
            if not len(predicted) or not len(world):
                return np.zeros((len(predicted), len(world)))
            return affinity(predicted, world, 'giou')
        if not len(predicted) or not keep.any():
            return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
        det_label = np.where(keep, labels, -1)  # dropped detections match no class
        ia, jb = near_pairs(predicted[:, :2], 0.5 * np.hypot(predicted[:, 3], predicted[:, 4]),
                            world[:, :2], 0.5 * np.hypot(world[:, 3], world[:, 4]),
                            self.labels, det_label)
        aff = iou_3d(predicted[ia], world[jb], aligned=True).astype(np.float64) if len(
            ia) else np.zeros(0)
        return ia, jb, aff

    def _associate_class(self, c, rows, det, pairs, predicted, world):
        """Hungarian matching of class ``c``'s tracks ``rows`` with detections ``det``."""
        threshold = self.assoc.match_threshold
        if self.assoc.match_metric == 'giou':
            return associate(predicted[rows], world[det], threshold, 'giou',
                             pairs[np.ix_(rows, det)])
        ia, jb, aff = pairs
        sel = self.labels[ia] == c
        # global indices → positions within rows / det
        row_pos = np.full(len(self.labels), -1)
        row_pos[rows] = np.arange(len(rows))
        det_pos = np.full(len(world), -1)
        det_pos[det] = np.arange(len(det))
        ti, dj = row_pos[ia[sel]], det_pos[jb[sel]]
        ok = (ti >= 0) & (dj >= 0)
        ti, dj, af = ti[ok], dj[ok], aff[sel][ok]
        if not self.assoc.recent_first:
            return associate_sparse(len(rows), len(det), ti, dj, af, threshold)
        recent = self.last_frame[rows] >= len(self.timestamps) - 2  # seen in the last frame
        return associate_cascade(len(rows), len(det), ti, dj, af, recent, threshold)

    def _distance_round(self, matched_rows: np.ndarray, free_dets: np.ndarray,
                        predicted: np.ndarray, world: np.ndarray, labels: np.ndarray,
                        timestamp: float) -> tuple:
        """Second round: unmatched tracks (lost ≤ ``distance_max_lost_s``) × unmatched
        detections of the same class, Hungarian on BEV centre distance within each track's
        gate; returns ``(rows, dets)`` of the new matches."""
        empty = (np.zeros(0, np.int64), np.zeros(0, np.int64))
        n = len(self.labels)
        if n == 0:
            return empty
        free = np.ones(n, bool)
        free[matched_rows] = False
        stamps = np.asarray(self.timestamps)
        lost_s = timestamp - stamps[np.maximum(self.last_frame, 0)]
        rows = np.flatnonzero(free & (self.last_frame >= 0)
                              & (lost_s <= self.assoc.distance_max_lost_s))
        if not len(rows):
            return empty
        ti, dj = distance_round(
            predicted[rows, :2], predicted[rows, 6], world[free_dets, :2], self.labels[rows],
            labels[free_dets], self.num_obs[rows], lost_s[rows],
            self.last_frame[rows] == len(self.timestamps) - 2, self.distance_gates)
        return rows[ti], free_dets[dj]

    def _predict_gaps(self, rows: np.ndarray, frame: int) -> None:
        """``fill_mode='predict'``: boxes for the frames re-matched tracks missed, predicted
        from each track's last observation's state, all rows at once."""
        f = self.filling
        if not f.fill_gaps or f.fill_mode != 'predict':
            return
        last = self.last_frame[rows]
        longest = np.inf if f.max_fill_gap is None else f.max_fill_gap
        gap_rows = rows[(last >= 0) & (frame - last > 1) & (frame - last - 1 <= longest)]
        if not len(gap_rows):
            return
        anchor = self.last_frame[gap_rows]
        count = frame - 1 - anchor
        fills = extend_states(self.last_state[gap_rows], anchor, count, +1,
                              np.asarray(self.timestamps), self.last_score[gap_rows],
                              TrackSource.FILLED, f.fill_score_decay)
        self.fills.append((gap_rows[fills[0]], fills[1], fills[2], fills[3]))


__all__ = ['ForwardTracker', 'FrameUpdate', 'concat_chunks']
