"""Boxes a tracker adds between and beyond observations (pure, batched over tracks).

World frame, LiDAR boxes ``(x, y, z_bottom, l, w, h, yaw)``; ``stamps`` are the sequence's
frame times in seconds; every function returns ``(row, frame, box (·, 7), score, source)``
arrays, ``row`` indexing the caller's tracks.
"""
from typing import Optional

import numpy as np

from ..structures import TrackSource
from .motion_model import BatchedCVFilter, MotionModelConfig, state_to_box


def interpolate_gaps(rows: np.ndarray, frames: np.ndarray, boxes: np.ndarray,
                     scores: np.ndarray, stamps: np.ndarray, max_gap: Optional[int],
                     decay: float) -> tuple:
    """Boxes for every gap between consecutive observations of a track.

    Args:
        rows, frames: ``(K,)`` track and frame of each observation, sorted by track then
            frame; boxes ``(K, 7)``, scores ``(K,)``.
        stamps: ``(F,)`` seconds.
        max_gap: longest gap filled, frames (None: any).
        decay: score factor per frame after the observation before the gap.

    The centre and size move linearly in time from the observation before the gap to the one
    after it, the heading along the shorter arc (the offline counterpart of the online
    prediction from the last observation only).
    """
    same = rows[1:] == rows[:-1]
    gap = frames[1:] - frames[:-1] - 1
    longest = np.iinfo(np.int64).max if max_gap is None else max_gap
    at = np.flatnonzero(same & (gap > 0) & (gap <= longest))
    count = gap[at]
    total = int(count.sum())
    k = np.arange(total) - np.repeat(np.cumsum(count) - count, count) + 1
    a = np.repeat(at, count)
    f = frames[a] + k
    t = (stamps[f] - stamps[frames[a]]) / (stamps[frames[a + 1]] - stamps[frames[a]])
    delta = boxes[a + 1] - boxes[a]
    delta[:, 6] = (delta[:, 6] + np.pi) % (2 * np.pi) - np.pi
    box = boxes[a] + t[:, None] * delta
    box[:, 6] = (box[:, 6] + np.pi) % (2 * np.pi) - np.pi
    return (rows[a], f, box, scores[a] * decay ** k, np.full(total, TrackSource.FILLED, np.int8))


def extend_states(states: np.ndarray, anchor: np.ndarray, count: np.ndarray, direction: int,
                  stamps: np.ndarray, base_score: np.ndarray, source: TrackSource,
                  decay: float) -> tuple:
    """Boxes of every track ``k`` predicted ``1 … count[k]`` frames from frame ``anchor[k]``
    (``direction`` +1 forward, −1 backward) at constant velocity from ``states`` (``(T, 10)``
    Kalman states), score ``base_score[k] · decay^step``."""
    count = np.maximum(count, 0).astype(np.int64)
    total = int(count.sum())
    rows = np.repeat(np.arange(len(count)), count)
    step = np.arange(total) - np.repeat(np.cumsum(count) - count, count) + 1
    frames = anchor[rows] + direction * step
    dts = stamps[frames] - stamps[anchor[rows]]
    st = states[rows].copy()
    st[:, :3] += dts[:, None] * st[:, 7:10]
    return (rows, frames, state_to_box(st), base_score[rows] * decay ** step,
            np.full(total, source, np.int8))


def backtrace_states(frames: np.ndarray, boxes: np.ndarray, starts: np.ndarray,
                     ends: np.ndarray, stamps: np.ndarray, motion: MotionModelConfig
                     ) -> np.ndarray:
    """``(T, 10)`` Kalman state of every track at its first observation, from a backward pass
    over its observations (last to first). Observations are sorted by track then frame;
    track ``k`` owns ``starts[k]:ends[k]`` (at least one each). Batched: step j handles every
    track's j-th-from-last observation."""
    lengths = ends - starts
    kf = BatchedCVFilter(motion)
    kf.add(boxes[ends - 1])
    for j in range(1, int(lengths.max())):
        live = np.flatnonzero(lengths > j)
        cur, prev = ends[live] - 1 - j, ends[live] - j
        kf.predict(stamps[frames[cur]] - stamps[frames[prev]], live)
        kf.update(live, boxes[cur])
    return kf.x.copy()
