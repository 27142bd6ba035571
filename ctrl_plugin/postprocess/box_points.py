"""LiDAR points inside the boxes of a TrackSet, streamed frame by frame; empty-box removal.

Pure numpy/torch. Shape shorthand: F = frames of one track, N = points of one box.

Track boxes are **world** frame ``(x, y, z_bottom, l, w, h, yaw)``; each frame's points are
read once (ego frame, :meth:`~ctrl_plugin.structures.Sequence.load_points`) and tested against
that frame's boxes moved to the ego frame, with the half-open rule of
:mod:`ctrl_plugin.geometry.points_in_boxes` (mmcv's ``points_in_boxes_cpu``). Crops are
returned in **canonical box coordinates**: origin at the box centre (centre z, not bottom),
x along the heading, metres.

:func:`remove_empty_boxes` is the paper's "remove empty predictions" (§3.4): annotators do not
label a box without points, so after refinement every box holding fewer than ``min_points``
points of its own frame is removed; other boxes, ids, scores and sources are untouched, and
a track left without boxes is dropped.
"""
from collections import defaultdict
from typing import Callable, Dict, List, NamedTuple, Optional

import numpy as np

from ..geometry import point_box_pairs, world_to_ego_boxes
from ..structures import Sequence, Track, TrackSet, check_trackset_match


class TrackCrops(NamedTuple):
    """Points inside each box of one track."""

    counts: np.ndarray         #: ``(F,)`` int64 points inside each (possibly expanded) box
    points: List[np.ndarray]   #: F arrays ``(N, 3)`` float64, canonical box coordinates


def _check_frames(trackset: TrackSet, sequence: Sequence) -> None:
    check_trackset_match(trackset, sequence.name, len(sequence),
                         f'trackset {trackset.sequence_name!r}')


def to_box_frame(points: np.ndarray, box: np.ndarray) -> np.ndarray:
    """``(N, 3)`` points (same frame as ``box``) in the box's canonical coordinates."""
    c, s = np.cos(box[6]), np.sin(box[6])
    d = np.asarray(points, np.float64)[:, :3] - [box[0], box[1], box[2] + box[5] / 2]
    return np.c_[c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]]


def crop_track_points(trackset: TrackSet, sequence: Sequence, height_margin: float = 0.0,
                      keep_points: bool = True,
                      on_frame: Optional[Callable[[int], None]] = None
                      ) -> Dict[str, TrackCrops]:
    """Points inside every box of every track, one frame read at a time.

    Args:
        trackset: tracks of ``sequence`` (world-frame boxes).
        sequence: the sequence whose point files are read.
        height_margin: metres added to each box's height, split equally below and above (its
            centre stays); TCO crops with 1 m (paper appendix). 0 for plain counts.
        keep_points: also return the crops (False: counts only, less memory).
        on_frame: called after each frame read (progress bars).

    Returns:
        ``{track_id: TrackCrops}`` for every track (``points`` empty lists when not kept).

    Raises:
        ValueError: when the TrackSet names another sequence or a frame beyond its end.
    """
    if height_margin < 0 or not np.isfinite(height_margin):
        raise ValueError(f'height_margin must be a finite value >= 0, got {height_margin}')
    _check_frames(trackset, sequence)
    by_frame = defaultdict(list)           # frame -> [(track position, row)]
    for k, t in enumerate(trackset.tracks):
        for row, f in enumerate(t.frame_idx):
            by_frame[int(f)].append((k, row))
    counts = [np.zeros(len(t), np.int64) for t in trackset.tracks]
    crops = [[np.zeros((0, 3))] * len(t) if keep_points else [] for t in trackset.tracks]
    for f in sorted(by_frame):
        rows = by_frame[f]
        world = np.stack([trackset.tracks[k].boxes_world[r] for k, r in rows])
        boxes = world_to_ego_boxes(world, sequence.frames[f].ego2world)
        boxes[:, 2] -= height_margin / 2
        boxes[:, 5] += height_margin
        points = sequence.load_points(f)
        if len(points):
            pairs = point_box_pairs(points, boxes)
            pidx, bidx = pairs.point_idx.numpy(), pairs.box_idx.numpy()
        else:
            pidx = bidx = np.zeros(0, np.int64)
        per_box = np.bincount(bidx, minlength=len(rows))
        starts = np.concatenate([[0], np.cumsum(per_box)])
        for j, (k, r) in enumerate(rows):
            counts[k][r] = per_box[j]
            if keep_points and per_box[j]:
                crops[k][r] = to_box_frame(points[pidx[starts[j]:starts[j + 1]]], boxes[j])
        if on_frame is not None:
            on_frame(f)
    return {t.track_id: TrackCrops(counts[k], crops[k])
            for k, t in enumerate(trackset.tracks)}


class EmptyRemoval(NamedTuple):
    """Result of :func:`remove_empty_boxes`."""

    trackset: TrackSet            #: the kept boxes
    removed: Dict[int, int]       #: label → boxes removed
    kept: Dict[int, int]          #: label → boxes kept
    dropped_tracks: int           #: tracks left without any box


def remove_empty_boxes(trackset: TrackSet, counts: Dict[str, np.ndarray],
                       min_points: int = 1) -> EmptyRemoval:
    """Remove every box with fewer than ``min_points`` points (``counts[track_id]``, ``(F,)``,
    e.g. from :func:`crop_track_points`); see the module doc.

    Raises:
        ValueError: when ``min_points`` < 0 or a track's counts are missing or of the wrong
            length.
    """
    if min_points < 0:
        raise ValueError(f'min_points must be >= 0, got {min_points}')
    removed, kept = defaultdict(int), defaultdict(int)
    tracks, dropped = [], 0
    for t in trackset:
        if t.track_id not in counts:
            raise ValueError(f'trackset {trackset.sequence_name!r}: no point counts for track '
                             f'{t.track_id!r}')
        c = np.asarray(counts[t.track_id])
        if c.shape != (len(t),):
            raise ValueError(f'trackset {trackset.sequence_name!r}: track {t.track_id!r}: '
                             f'{c.shape} point counts for {len(t)} boxes')
        keep = c >= min_points
        removed[t.label] += int((~keep).sum())
        kept[t.label] += int(keep.sum())
        if not keep.any():
            dropped += 1
            continue
        tracks.append(t if keep.all() else Track(
            t.track_id, t.label, t.frame_idx[keep], t.boxes_world[keep], t.scores[keep],
            t.source[keep], validate=False))
    out = TrackSet(trackset.sequence_name, tracks, trackset.num_frames,
                   dict(trackset.metainfo, empty_removal_min_points=int(min_points)))
    return EmptyRemoval(out, dict(removed), dict(kept), dropped)
