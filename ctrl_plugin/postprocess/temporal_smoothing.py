"""Temporal-smoothing baseline of a track (no points used), pure numpy.

Per track (world frame): sizes → the median ``(l, w, h)`` over its observed boxes (all boxes
when none is observed); centres ``(x, y, z_centre)`` → a centred moving average over
``window`` consecutive boxes (shrinking symmetrically at the track ends); headings → the
circular mean over the same window (taken modulo π first and re-oriented to the box's own
direction, so a π flip does not cancel a heading). Scores, frames and sources are
unchanged. The refiner must beat this baseline to show what the points contribute (DESIGN
"Keeping the synthetic benchmark honest").
"""
import math

import numpy as np

from ..structures import Track, TrackSet, TrackSource


def _moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Centred average over ``window`` rows; near the ends the window shrinks symmetrically
    (so linear motion is kept exactly)."""
    n = len(x)
    if n < 2 or window <= 1:
        return x.copy()
    i = np.arange(n)
    half = np.minimum(np.minimum(window // 2, i), n - 1 - i)
    csum = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    return (csum[i + half + 1] - csum[i - half]) / (2 * half + 1)[:, None]


def smooth_track(track: Track, window: int = 5) -> Track:
    """The smoothed copy of ``track`` (see module docstring)."""
    boxes = track.boxes_world.copy()
    observed = track.source == TrackSource.OBSERVED
    ref = boxes[observed] if observed.any() else boxes
    size = np.median(ref[:, 3:6], axis=0)
    centre = boxes[:, :3].copy()
    centre[:, 2] += boxes[:, 5] / 2
    centre = _moving_average(centre, window)
    axis = np.mod(boxes[:, 6], math.pi)          # orientation without direction
    vec = _moving_average(np.stack([np.cos(2 * axis), np.sin(2 * axis)], 1), window)
    smooth_axis = 0.5 * np.arctan2(vec[:, 1], vec[:, 0])
    # pick the direction (axis or axis + π) closest to the box's own heading
    flip = np.cos(smooth_axis - boxes[:, 6]) < 0
    yaw = np.where(flip, smooth_axis + math.pi, smooth_axis)
    out = np.c_[centre[:, :2], centre[:, 2] - size[2] / 2, np.repeat(size[None], len(boxes), 0),
                (yaw + math.pi) % (2 * math.pi) - math.pi]
    return Track(track.track_id, track.label, track.frame_idx, out, track.scores, track.source)


def smooth_trackset(trackset: TrackSet, window: int = 5) -> TrackSet:
    """Every track of ``trackset`` smoothed."""
    return TrackSet(trackset.sequence_name, [smooth_track(t, window) for t in trackset],
                    trackset.num_frames, dict(trackset.metainfo, smoothing_window=window))
