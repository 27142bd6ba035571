"""Bidirectional immortal tracking (CTRL §3.2 and appendix "Details of Bidirectional Tracking").

Per sequence, frame by frame (world frame, boxes ``(x, y, z_bottom, l, w, h, yaw)``):

1. **Forward immortal tracking**: every track's Kalman state is predicted to the frame (real
   time gap); per class, predicted boxes and detections (``score ≥ score_threshold``, optional
   BEV NMS) are matched by the Hungarian algorithm on 3D IoU (or GIoU), pairs below
   ``match_threshold`` rejected; with ``recent_first`` tracks seen in the previous frame are
   matched first and tracks lost longer take only what those leave (a matching cascade).
   A second round (``distance_round``) matches the tracks and detections left over by centre
   distance in BEV (Hungarian, class-specific gates): a track seen once has no velocity yet,
   so an object moving more than its own size per frame would never overlap its prediction;
   its gate grows with ``max_speed · Δt``. Tracks lost for longer than ``distance_max_lost_s``
   take part only in the IoU round. A **fast pass** (``along_speeds``) then lets a track seen
   once, in the previous frame, take a leftover detection far along its box heading (fast
   and oncoming traffic, or any object passing a moving ego in the sensor frame), never far
   to its side. With ``init_velocity`` a track's velocity is set from its first two
   observations. Matched tracks are updated; unmatched detections start tracks
   (birth after one hit) unless ``birth_iou`` marks them as a duplicate of a detection that a
   track took in this frame; unmatched tracks are **never deleted** — they keep being
   predicted.
2. **Gap filling**: the frames a track missed between two observations get boxes (source
   ``FILLED``, score ``last_score · fill_score_decay^k``, k = frames since the last
   observation); the id is kept. ``fill_mode='interpolate'`` (offline) puts them on the line
   between the observations before and after the gap (centre and size linear in time, heading
   along the shorter arc); ``'predict'`` (the paper's) is the motion model's prediction from
   the last observation. Gaps longer than ``max_fill_gap`` frames are left empty (None: any).
3. **Forward extension** (``finalize``): after its last observation a track whose span (first
   to last observation) exceeds ``long_track_frames`` is extended to the sequence end, others by
   ``extend_frames`` (``EXTENDED_FORWARD``, score ``last_score · extend_score_decay^k``).
   Only tracks with at least ``min_extend_observations`` observations are extended.
4. **Backtracing**: a second Kalman filter runs backward in time over the track's observations,
   from the last to the first, to estimate the state at the first observation; the track is
   then extended into the past with the same long/short policy (``EXTENDED_BACKWARD``).

The defaults are our settings (:data:`OFFLINE_SETTINGS`, chosen on the bench val
split; README "Tracker"); :data:`PAPER_SETTINGS` restores the paper's / official
ImmortalTracker behaviour (IoU round only, predicted gaps, every birth, extension scores
``0.9^k``).

Predicted boxes after the last observation that were never confirmed are discarded (the
forward extension replaces them). Extensions never leave ``[0, num_frames)``. Tracks with
fewer than ``min_hits`` observations are not output at all (1: every track, the paper; 2: a
track must be confirmed by a second detection — its birth-frame box is then kept).
"""
from typing import List, NamedTuple, Optional
from typing import Sequence as Seq

import numpy as np
from mmdet3d.registry import TASK_UTILS

from ..geometry import ego_to_world_boxes, iou_3d, near_pairs
from ..geometry.transforms import check_pose
from ..structures import FrameDetections, TrackSet, TrackSource
from ..structures.track import tracks_from_columns
from .association import (
    DistanceGates,
    affinity,
    associate,
    associate_cascade,
    associate_sparse,
    distance_round,
    nms_bev,
    suppress_births,
)
from .motion_model import BatchedCVFilter, MotionModelConfig
from .settings import OFFLINE_SETTINGS, PAPER_SETTINGS, check_tracker_args  # noqa: F401
from .track_filling import backtrace_states, extend_states, interpolate_gaps


class FrameUpdate(NamedTuple):
    """What :meth:`BidirectionalImmortalTracker.update` did with one frame's detections.

    Attributes:
        track_ids: ``(D,)`` track id given to each input detection (``-1`` when dropped by
            the score threshold or NMS).
        new_tracks: number of tracks born in this frame.
    """

    track_ids: np.ndarray
    new_tracks: int


@TASK_UTILS.register_module()
class BidirectionalImmortalTracker:
    """Immortal Kalman tracking with gap filling, forward extension and backtracing.

    Args:
        num_classes: labels ``0 … num_classes − 1`` are tracked, each class separately.
        match_threshold: minimum affinity of a match (3D IoU ≥ 0.1 by default; for GIoU the
            official code uses −0.5).
        match_metric: ``'iou'`` or ``'giou'``.
        score_threshold: detections below it are ignored (paper: 0, keep all).
        nms_iou: BEV NMS of each frame's detections per class, or None (paper: none).
        fill_gaps: fill missed frames inside a track.
        extend_forward, backtrace: forward extension; backward estimation + extension.
        long_track_frames: tracks spanning more frames than this are extended to the sequence
            bounds (paper: 100).
        extend_frames: extension length of the other tracks, frames (paper: 20).
        fill_score_decay, extend_score_decay: score factor per frame away from the nearest
            observation, for filled and extended boxes.
        motion: :class:`~.motion_model.MotionModelConfig` (P0, Q, R).
        distance_round: run the centre-distance round after the IoU round.
        distance_gates: per class index, metres: the largest BEV centre distance between a
            track's prediction and a detection for a distance match.
        max_speeds: per class index, m/s: the largest plausible speed relative to the world;
            a track seen once (unknown velocity) may match within ``gate + max_speed · Δt``.
        gate_growth: m/s: the gate of a track with a velocity grows by this per second lost.
        distance_max_lost_s: tracks lost longer than this (seconds) take no distance matches.
        fill_mode: ``'interpolate'`` (offline) or ``'predict'`` (the paper's).
        max_fill_gap: longest gap filled, frames (None: any).
        min_extend_observations: observations a track needs to be extended.
        min_hits: observations a track needs to be output.
        init_velocity: set a track's velocity from its first two observations (otherwise the
            Kalman update with the large initial velocity variance estimates it).
        birth_iou: duplicate rule of birth (ours): an unmatched detection whose BEV IoU with a
            same-class detection matched in this frame (or a higher-scored birth) exceeds this
            starts no track and is dropped; a float, or one value per class (None: that class
            is never suppressed); None: off (the paper).
        recent_first: age-aware IoU round (ours, a matching cascade): tracks seen in the
            previous frame are matched first; tracks lost longer take only the detections
            those leave, so a coasting old track cannot take over an object that a live track
            follows.
        along_speeds: per class index, m/s, or None (off): the fast pass of the distance
            round (ours). A track seen once, in the previous frame only, that the distance
            round left unmatched may take a detection left over up to ``gate + along_speed ·
            Δt`` **along its box heading** and ``gate + max_speed · Δt`` across it (a
            vehicle moves along its heading; a class whose value is not above its
            ``max_speeds`` has no fast pass). Vehicles 40 m/s (highway traffic, and an
            oncoming car closing in at the sum of two urban speeds in the sensor frame),
            pedestrians 15 m/s (in the sensor frame a pedestrian passes a moving ego at the
            ego's speed), cyclists none.
    """

    def __init__(self, *, num_classes: int = 3, match_threshold: float = 0.1,
                 match_metric: str = 'iou', score_threshold: float = 0.0,
                 nms_iou: Optional[float] = None, fill_gaps: bool = True,
                 extend_forward: bool = True, backtrace: bool = True,
                 long_track_frames: int = 100, extend_frames: int = 20,
                 fill_score_decay: float = 0.9, extend_score_decay: float = 0.5,
                 motion: Optional[dict] = None, distance_round: bool = True,
                 distance_gates: Seq[float] = (1.5, 0.8, 1.0),
                 max_speeds: Seq[float] = (10.0, 3.0, 12.0), gate_growth: float = 2.0,
                 distance_max_lost_s: float = 1.0, fill_mode: str = 'interpolate',
                 max_fill_gap: Optional[int] = None, min_extend_observations: int = 1,
                 min_hits: int = 1, init_velocity: bool = True,
                 birth_iou=(0.4, 0.0, None), recent_first: bool = True,
                 along_speeds: Optional[Seq[float]] = (40.0, 15.0, 12.0)) -> None:
        check_tracker_args(num_classes=num_classes, match_metric=match_metric,
                           fill_mode=fill_mode, distance_gates=distance_gates,
                           max_speeds=max_speeds, max_fill_gap=max_fill_gap, min_hits=min_hits,
                           min_extend_observations=min_extend_observations,
                           birth_iou=birth_iou, along_speeds=along_speeds)
        self.distance_round = distance_round
        self.distance_gates = np.asarray(distance_gates, np.float64)
        self.max_speeds = np.asarray(max_speeds, np.float64)
        self.gate_growth = float(gate_growth)
        self.distance_max_lost_s = float(distance_max_lost_s)
        self.fill_mode = fill_mode
        self.max_fill_gap = max_fill_gap
        self.min_extend_observations = int(min_extend_observations)
        self.min_hits = int(min_hits)
        self.init_velocity = bool(init_velocity)
        self.birth_iou = birth_iou
        self.recent_first = bool(recent_first)
        self.along_speeds = None if along_speeds is None else np.asarray(along_speeds,
                                                                         np.float64)
        self.num_classes = num_classes
        self.match_threshold = match_threshold
        self.match_metric = match_metric
        self.score_threshold = score_threshold
        self.nms_iou = nms_iou
        self.fill_gaps = fill_gaps
        self.extend_forward = extend_forward
        self.backtrace = backtrace
        self.long_track_frames = long_track_frames
        self.extend_frames = extend_frames
        self.fill_score_decay = fill_score_decay
        self.extend_score_decay = extend_score_decay
        self.motion = MotionModelConfig(**(motion or {}))
        self.reset()

    # ------------------------------------------------------------------ public interface
    def reset(self, sequence_name: str = 'sequence') -> None:
        """Forget everything; the next :meth:`update` is frame 0 of ``sequence_name``."""
        self.sequence_name = sequence_name
        self.kf = BatchedCVFilter(self.motion)
        self.timestamps: List[float] = []
        self.labels = np.zeros(0, np.int64)
        self.last_frame = np.zeros(0, np.int64)
        self.last_score = np.zeros(0)
        self.last_state = np.zeros((0, 10))
        self.first_score = np.zeros(0)
        self.num_obs = np.zeros(0, np.int64)
        # observations and fills, appended per frame: (rows, frames, boxes (·, 7), scores)
        self._obs: List[tuple] = []
        self._fills: List[tuple] = []

    def update(self, frame_detections: FrameDetections, timestamp: float,
               ego2world: np.ndarray) -> FrameUpdate:
        """Track one frame. ``frame_detections`` are in the ego frame of ``ego2world``; the
        input is not modified. Raises ``ValueError`` (the tracker's state unchanged) on a
        timestamp not after the previous, or a pose that is not a finite rigid transform."""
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
        keep = scores >= self.score_threshold
        if self.nms_iou is not None and len(boxes):
            nms_keep = np.zeros(len(boxes), bool)
            for c in range(self.num_classes):
                det = np.flatnonzero((labels == c) & keep)
                nms_keep[det[nms_bev(world[det], scores[det], self.nms_iou)]] = True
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
        if self.distance_round and len(new_dets):
            r2, d2 = self._distance_round(rows, new_dets, predicted, world, labels, timestamp)
            rows, dets = np.concatenate([rows, r2]), np.concatenate([dets, d2])
            new_dets = np.setdiff1d(new_dets, d2)
        if self.birth_iou is not None and len(new_dets):
            allowed = suppress_births(world[new_dets], scores[new_dets], labels[new_dets],
                                      world[dets], labels[dets], self.birth_iou)
            new_dets = new_dets[allowed]
        self.kf.update(rows, world[dets])
        young = self.num_obs[rows] == 1  # seen once before this frame
        if self.init_velocity and young.any():  # velocity from the first two observations
            r, d = rows[young], dets[young]
            dt = timestamp - np.asarray(self.timestamps)[self.last_frame[r]]
            self.kf.x[r, 7:10] = (world[d, :3] - self.last_state[r, :3]) / \
                np.maximum(dt, 1e-6)[:, None]
        self._fill_gaps(rows, frame)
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
        self._obs.append((all_rows, np.full(len(all_rows), frame), world[all_dets],
                          scores[all_dets].astype(np.float64)))
        self.last_frame[all_rows] = frame
        self.num_obs[all_rows] += 1
        self.last_score[all_rows] = scores[all_dets]
        self.last_state[all_rows] = self.kf.x[all_rows]
        assigned[all_dets] = all_rows
        return FrameUpdate(assigned, int(len(new)))

    def finalize(self, num_frames: Optional[int] = None) -> TrackSet:
        """All tracks of the sequence as a :class:`TrackSet` (world frame); ``num_frames``
        defaults to the number of updates."""
        n = len(self.timestamps) if num_frames is None else int(num_frames)
        if n < len(self.timestamps):
            raise ValueError(f'num_frames {n} < frames tracked {len(self.timestamps)}')
        stamps = np.asarray(self.timestamps, np.float64)
        rows, frames, boxes, scores = self._concat(self._obs)
        order = np.lexsort((frames, rows))
        rows, frames, boxes, scores = rows[order], frames[order], boxes[order], scores[order]
        num_tracks = len(self.labels)
        starts = np.searchsorted(rows, np.arange(num_tracks))
        ends = np.searchsorted(rows, np.arange(num_tracks), side='right')
        first, last = frames[starts], frames[ends - 1]
        parts = [(rows, frames, boxes, scores,
                  np.full(len(rows), TrackSource.OBSERVED, np.int8))]
        if self.fill_gaps and self.fill_mode == 'interpolate':
            parts.append(interpolate_gaps(rows, frames, boxes, scores, stamps,
                                          self.max_fill_gap, self.fill_score_decay))
        elif self.fill_gaps and self._fills:
            f_rows, f_frames, f_boxes, f_scores = self._concat(self._fills)
            parts.append((f_rows, f_frames, f_boxes, f_scores,
                          np.full(len(f_rows), TrackSource.FILLED, np.int8)))
        span = last - first + 1
        long = span > self.long_track_frames
        extendable = (ends - starts) >= self.min_extend_observations
        if self.extend_forward:
            count = np.where(long, n - 1 - last, np.minimum(self.extend_frames, n - 1 - last))
            count = np.minimum(count, len(stamps) - 1 - last) * extendable
            parts.append(self._extension(self.last_state, last, count, +1, stamps,
                                         self.last_score, TrackSource.EXTENDED_FORWARD))
        if self.backtrace and num_tracks:
            first_state = backtrace_states(frames, boxes, starts, ends, stamps, self.motion)
            count = np.where(long, first, np.minimum(self.extend_frames, first)) * extendable
            parts.append(self._extension(first_state, first, count, -1, stamps,
                                         self.first_score, TrackSource.EXTENDED_BACKWARD))
        cols = [np.concatenate([p[i] for p in parts]) for i in range(5)]
        order = np.lexsort((cols[1], cols[0]))
        cols = [c[order] for c in cols]
        bounds = np.searchsorted(cols[0], np.arange(num_tracks + 1))
        tracks = tracks_from_columns(np.arange(num_tracks), self.labels, bounds, *cols[1:],
                                     where=f'{self.sequence_name}: tracks')
        if self.min_hits > 1:
            tracks = [t for t, k in zip(tracks, ends - starts) if k >= self.min_hits]
        return TrackSet(self.sequence_name, tracks, n, dict(
            tracker='BidirectionalImmortalTracker', fill_gaps=self.fill_gaps,
            extend_forward=self.extend_forward, backtrace=self.backtrace,
            long_track_frames=self.long_track_frames, extend_frames=self.extend_frames,
            fill_mode=self.fill_mode, max_fill_gap=self.max_fill_gap,
            distance_round=self.distance_round, recent_first=self.recent_first,
            along_speeds=None if self.along_speeds is None else self.along_speeds.tolist(),
            init_velocity=self.init_velocity,
            birth_iou=None if self.birth_iou is None else (
                float(self.birth_iou) if np.isscalar(self.birth_iou) else list(self.birth_iou)),
            extend_score_decay=self.extend_score_decay,
            min_extend_observations=self.min_extend_observations, min_hits=self.min_hits))

    # ------------------------------------------------------------------ internals
    def _candidates(self, predicted: np.ndarray, world: np.ndarray, labels: np.ndarray,
                    keep: np.ndarray) -> tuple:
        """Same-class (track, detection) pairs that can overlap, with their 3D IoU; for GIoU
        the dense matrix."""
        if self.match_metric == 'giou':  # dense (T, D), also when either side is empty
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
        if self.match_metric == 'giou':
            return associate(predicted[rows], world[det], self.match_threshold, 'giou',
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
        if not self.recent_first:
            return associate_sparse(len(rows), len(det), ti, dj, af, self.match_threshold)
        recent = self.last_frame[rows] >= len(self.timestamps) - 2  # seen in the last frame
        return associate_cascade(len(rows), len(det), ti, dj, af, recent,
                                 self.match_threshold)

    def _distance_round(self, matched_rows: np.ndarray, free_dets: np.ndarray,
                        predicted: np.ndarray, world: np.ndarray, labels: np.ndarray,
                        timestamp: float) -> tuple:
        """Second round: unmatched tracks (lost ≤ ``distance_max_lost_s``) × unmatched
        detections of the same class, Hungarian on BEV centre distance within each track's
        gate (see module doc); returns ``(rows, dets)`` of the new matches."""
        empty = (np.zeros(0, np.int64), np.zeros(0, np.int64))
        n = len(self.labels)
        if n == 0:
            return empty
        free = np.ones(n, bool)
        free[matched_rows] = False
        stamps = np.asarray(self.timestamps)
        lost_s = timestamp - stamps[np.maximum(self.last_frame, 0)]
        rows = np.flatnonzero(free & (self.last_frame >= 0) & (lost_s <= self.distance_max_lost_s))
        if not len(rows):
            return empty
        ti, dj = distance_round(
            predicted[rows, :2], predicted[rows, 6], world[free_dets, :2], self.labels[rows],
            labels[free_dets], self.num_obs[rows], lost_s[rows],
            self.last_frame[rows] == len(self.timestamps) - 2,
            DistanceGates(self.distance_gates, self.max_speeds, self.gate_growth,
                          self.along_speeds))
        return rows[ti], free_dets[dj]

    @staticmethod
    def _concat(chunks: List[tuple]) -> tuple:
        if not chunks:
            return (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 7)),
                    np.zeros(0))
        return tuple(np.concatenate([c[i] for c in chunks]) for i in range(4))

    def _fill_gaps(self, rows: np.ndarray, frame: int) -> None:
        """Predicted boxes for the frames re-matched tracks missed (from each track's last
        observation's state), all rows at once."""
        if not self.fill_gaps or self.fill_mode != 'predict':
            return
        last = self.last_frame[rows]
        longest = np.inf if self.max_fill_gap is None else self.max_fill_gap
        gap_rows = rows[(last >= 0) & (frame - last > 1) & (frame - last - 1 <= longest)]
        if not len(gap_rows):
            return
        anchor = self.last_frame[gap_rows]
        count = frame - 1 - anchor
        fills = self._extension(self.last_state[gap_rows], anchor, count, +1,
                                np.asarray(self.timestamps), self.last_score[gap_rows],
                                TrackSource.FILLED, self.fill_score_decay)
        self._fills.append((gap_rows[fills[0]], fills[1], fills[2], fills[3]))

    def _extension(self, states: np.ndarray, anchor: np.ndarray, count: np.ndarray,
                   direction: int, stamps: np.ndarray, base_score: np.ndarray,
                   source: TrackSource, decay: Optional[float] = None) -> tuple:
        """Predicted boxes :func:`extend_states` (decay: ``extend_score_decay`` by default)."""
        return extend_states(states, anchor, count, direction, stamps, base_score, source,
                             self.extend_score_decay if decay is None else decay)


def track_sequence(detections, timestamps: Seq[float], poses: Seq[np.ndarray],
                   tracker: Optional[BidirectionalImmortalTracker] = None,
                   sequence_name: Optional[str] = None) -> TrackSet:
    """Track a whole sequence (pure function of its inputs).

    Args:
        detections: :class:`~ctrl_plugin.structures.SequenceDetections` or a list of
            :class:`~ctrl_plugin.structures.FrameDetections`, one per frame (ego frames).
        timestamps: ``(F,)`` seconds; poses: ``(F, 4, 4)`` ego → world.
        tracker: a configured tracker (default settings otherwise); it is reset first.
        sequence_name: name of the TrackSet (default: the detections' name).
    """
    frames = getattr(detections, 'frames', detections)
    name = sequence_name or getattr(detections, 'sequence_name', 'sequence')
    if not (len(frames) == len(timestamps) == len(poses)):
        raise ValueError(f'{name}: {len(frames)} detection frames, {len(timestamps)} '
                         f'timestamps and {len(poses)} poses must be equally many')
    tracker = tracker or BidirectionalImmortalTracker()
    tracker.reset(name)
    for det, stamp, pose in zip(frames, timestamps, poses):
        tracker.update(det, stamp, pose)
    return tracker.finalize(len(frames))
