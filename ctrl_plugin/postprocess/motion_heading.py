"""Headings pointed the way a track moves (ours; no points used), pure numpy.

A detector that sees one frame cannot tell a pedestrian's front from its back, and often not
a cyclist's: its box axis is right and its direction a coin toss. A track knows more: where
the object went. Per box of a track (world frame, LiDAR boxes ``(x, y, z_bottom, l, w, h,
yaw)``, yaw in rad):

1. the travel over a centred time window: from the track's first box at or after
   ``t - window / 2`` to its last box at or before ``t + window / 2`` (``t`` the box's frame
   time, seconds); the window shrinks at the track's ends and must still span at least half
   of ``window`` to count;
2. a box is *decided* when it moves (travel speed ≥ ``min_speed`` m/s) and its axis is within
   ``max_angle`` rad of the travel direction (either way): its yaw becomes the one of
   ``yaw`` / ``yaw + π`` that points along the travel (the axis is kept, only the way is set);
   with ``turn_axis``, a moving box whose axis is instead within ``max_angle`` of the
   *normal* to the travel is turned by ±π/2 with its length and width swapped (the same
   footprint, so every IoU is unchanged) and is decided too: for near-square boxes
   (pedestrians) whose axis the detector could not tell;
3. every other box of a track with a decided box (standing, or moving across its axis) takes
   the way of its nearest decided box in time: ``yaw + π`` where its yaw points against that
   box's (set) yaw; with ``turn_axis``, the one of its four equal-footprint forms (quarter
   turns, length and width swapped at odd ones) nearest that box's yaw;
4. a track with no decided box (parked, standing) takes, with ``majority`` on, the way most
   of its boxes point (weighted by score; ways compared box to box along the track, so a slow
   turn is followed), and is left as it is otherwise.

Centres, scores, frames and sources are unchanged, and sizes too unless ``turn_axis``.
Objects that reverse are pointed backwards while they do (rare for the classes this is meant
for: pedestrians, cyclists).
"""
import math
from typing import NamedTuple, Optional, Set

import numpy as np

from ..geometry import wrap_yaw
from ..structures import Track, TrackSet


class MotionHeading(NamedTuple):
    """Result of :func:`orient_by_motion` for one track (F boxes)."""

    boxes: np.ndarray     #: ``(F, 7)`` float64, the boxes with the set yaw in ``[-π, π)``
    flipped: np.ndarray   #: ``(F,)`` bool, yaw turned by π
    decided: np.ndarray   #: ``(F,)`` bool, way set by the box's own travel (step 2)
    turned: np.ndarray    #: ``(F,)`` bool, yaw turned by ±π/2, length and width swapped


class WindowTravel(NamedTuple):
    """Result of :func:`window_travel` for one track (F positions)."""

    travel: np.ndarray   #: ``(F, 2)`` float64 metres, last minus first position of the window
    span: np.ndarray     #: ``(F,)`` float64 seconds between those two positions
    speed: np.ndarray    #: ``(F,)`` float64 m/s, ``|travel| / span`` (0 where span is 0)


def window_travel(times: np.ndarray, xy: np.ndarray, window: float) -> WindowTravel:
    """The travel of one track over a centred time window, per position (step 1 of the
    module docstring).

    Args:
        times: ``(F,)`` seconds, finite and strictly increasing (not checked here).
        xy: ``(F, 2)`` positions in one fixed frame (metres; world, not ego).
        window: seconds; the window shrinks at the track's ends (``span`` says by how much).
    """
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    lo = np.searchsorted(t, t - window / 2, side='left')
    hi = np.searchsorted(t, t + window / 2, side='right') - 1
    span = t[hi] - t[lo]
    travel = p[hi] - p[lo]
    speed = np.where(span > 0, np.hypot(travel[:, 0], travel[:, 1]) / np.maximum(span, 1e-9),
                     0.0)
    return WindowTravel(travel, span, speed)


def check_motion_settings(window: float, min_speed: float, max_angle: float) -> None:
    """ValueError naming the setting unless ``window`` > 0 s, ``min_speed`` >= 0 m/s and
    ``max_angle`` in (0, π/2] rad."""
    if not (np.isfinite(window) and window > 0):
        raise ValueError(f'heading from motion: window must be > 0 s, got {window}')
    if not (np.isfinite(min_speed) and min_speed >= 0):
        raise ValueError(f'heading from motion: min_speed must be >= 0 m/s, got {min_speed}')
    if not (0 < max_angle <= math.pi / 2):
        raise ValueError(f'heading from motion: max_angle must be in (0, π/2] rad, got '
                         f'{max_angle}')


def _majority_way(boxes: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``(F,)`` bool: the boxes to turn by π so that all point the way of the (weighted)
    majority; each box's way is taken relative to the previous box's."""
    same = np.cos(np.diff(boxes[:, 6])) >= 0
    way = np.concatenate([[True], np.cumsum(~same) % 2 == 0])   # the way of box 0, or not
    return way if weights[way].sum() < weights[~way].sum() else ~way


def orient_by_motion(times: np.ndarray, boxes: np.ndarray, *, window: float = 1.0,
                     min_speed: float = 0.5, max_angle: float = math.pi / 4,
                     majority: bool = True, turn_axis: bool = False,
                     scores: Optional[np.ndarray] = None) -> MotionHeading:
    """Point the boxes of one track the way it travels (module docstring).

    Args:
        times: ``(F,)`` seconds of the boxes' frames, finite and strictly increasing.
        boxes: ``(F, 7)`` world-frame LiDAR boxes of the track, in the order of ``times``.
        window: seconds of the centred window the travel is measured over.
        min_speed: m/s of travel from which a box counts as moving.
        max_angle: rad between the box axis and the travel direction up to which the travel
            sets the box's way.
        majority: tracks with no decided box take the way most of their boxes point.
        turn_axis: a moving box across the travel is turned by a quarter and its length and
            width swapped (module docstring, steps 2 and 3); off: the axis is kept.
        scores: ``(F,)`` weights of that vote (default: one per box).
    """
    check_motion_settings(window, min_speed, max_angle)
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    b = np.array(boxes, dtype=np.float64).reshape(-1, 7)
    if len(t) != len(b):
        raise ValueError(f'heading from motion: {len(t)} times for {len(b)} boxes')
    if not (np.isfinite(t).all() and np.isfinite(b).all()):
        raise ValueError('heading from motion: times and boxes must be finite (NaN or inf '
                         'found)')
    if np.any(np.diff(t) <= 0):
        raise ValueError('heading from motion: times must be strictly increasing')
    n = len(b)
    flipped = np.zeros(n, bool)
    w = np.ones(n) if scores is None else np.asarray(scores, dtype=np.float64).reshape(-1)
    if len(w) != n or not np.isfinite(w).all():
        raise ValueError(f'heading from motion: scores must be {n} finite weights')
    if n < 2:
        return MotionHeading(b, flipped, np.zeros(n, bool), np.zeros(n, bool))
    travel, span, speed = window_travel(t, b[:, :2], window)
    moving = (span >= window / 2 - 1e-9) & (speed >= min_speed)
    rel = b[:, 6] - np.arctan2(travel[:, 1], travel[:, 0])   # box yaw − travel direction
    along, across = np.cos(rel), np.sin(rel)
    near = math.cos(max_angle) - 1e-12
    turn = np.zeros(n, np.int64)       # quarter turns: 0, 1 (+π/2), 2 (π), 3 (−π/2)
    decided = moving & (np.abs(along) >= near)
    turn[decided] = np.where(along[decided] < 0, 2, 0)
    if turn_axis:
        side = moving & ~decided & (np.abs(across) >= near)
        turn[side] = np.where(across[side] < 0, 1, 3)    # yaw + π/2 is along where sin < 0
        decided |= side
    yaw = b[:, 6] + turn * (math.pi / 2)
    if decided.any() and not decided.all():
        ref = np.flatnonzero(decided)
        pos = np.searchsorted(ref, np.arange(n))
        before = ref[np.clip(pos - 1, 0, len(ref) - 1)]
        after = ref[np.clip(pos, 0, len(ref) - 1)]
        nearest = np.where(np.abs(t[before] - t) <= np.abs(t[after] - t), before, after)
        d = b[:, 6] - yaw[nearest]                     # own yaw − the decided box's set yaw
        follow = (np.round(-wrap_yaw(d) / (math.pi / 2)).astype(np.int64) % 4 if turn_axis
                  else np.where(np.cos(d) < 0, 2, 0))
        turn = np.where(decided, turn, follow)
    elif majority and not decided.any():
        turn = np.where(_majority_way(b, w), 2, 0)
    flipped = turn == 2
    turned = turn % 2 == 1
    b[:, 6] = wrap_yaw(b[:, 6] + turn * (math.pi / 2))
    b[turned, 3:5] = b[turned, 4:2:-1]
    return MotionHeading(b, flipped, decided, turned)


def orient_trackset_by_motion(trackset: TrackSet, timestamps: np.ndarray,
                              labels: Optional[Set[int]] = None, *, window: float = 1.0,
                              min_speed: float = 0.5, max_angle: float = math.pi / 4,
                              majority: bool = True, turn_axis: bool = False) -> TrackSet:
    """Every track of ``trackset`` whose label is in ``labels`` (all when None) pointed by
    :func:`orient_by_motion`; ``timestamps`` ``(num_frames,)`` seconds of the sequence's
    frames, indexed by the tracks' ``frame_idx``. The settings are appended to the list
    ``metainfo['heading_from_motion']``, one record per call in order, so that a chain with
    one step per class keeps every step's settings."""
    check_motion_settings(window, min_speed, max_angle)
    ts = np.asarray(timestamps, dtype=np.float64).reshape(-1)
    out = []
    for track in trackset:
        if (labels is not None and track.label not in labels) or len(track) < 2:
            out.append(track)
            continue
        if track.frame_idx[-1] >= len(ts):
            raise ValueError(f'heading from motion: trackset {trackset.sequence_name!r} track '
                             f'{track.track_id!r} has frame {int(track.frame_idx[-1])}, the '
                             f'sequence has {len(ts)} timestamps')
        res = orient_by_motion(ts[track.frame_idx], track.boxes_world, window=window,
                               min_speed=min_speed, max_angle=max_angle, majority=majority,
                               turn_axis=turn_axis, scores=track.scores)
        out.append(Track(track.track_id, track.label, track.frame_idx, res.boxes, track.scores,
                         track.source))
    record = dict(window=window, min_speed=min_speed, max_angle=max_angle, majority=majority,
                  turn_axis=turn_axis, labels=None if labels is None else sorted(labels))
    earlier = trackset.metainfo.get('heading_from_motion', [])
    earlier = [earlier] if isinstance(earlier, dict) else list(earlier)   # files before lists
    return TrackSet(trackset.sequence_name, out, trackset.num_frames,
                    dict(trackset.metainfo, heading_from_motion=earlier + [record]))
