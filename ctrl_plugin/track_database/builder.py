"""Build the track database of one sequence (pure function of a Sequence and a TrackSet).

For every frame (its points are read once): each track box of the frame is moved to the
frame's ego frame, expanded by ``extra_width`` metres in l, w and h (total; 1 m each side for
the default 2 m, per class if a dict), and the points inside are kept — at most
``max_points`` per proposal, chosen at random (seeded by ``seed`` and the sequence name) —
then moved into the track's reference pose (ego frame of its first frame) with the time
encoding ``0.01 × frame_idx`` appended. Proposals go to the same pose. Memory: one frame of
points plus the kept crops.
"""
import zlib
from dataclasses import dataclass
from typing import Dict, Optional, Union

import numpy as np

from ..geometry import point_box_pairs, transform_boxes, world_to_ego_boxes
from ..geometry.transforms import ego_to_world_boxes, invert_pose
from ..structures import DEFAULT_CLASSES, Sequence, TrackSet, check_trackset_match
from .database import TIME_ENCODING_SCALE

CLASS_NAMES = DEFAULT_CLASSES


@dataclass
class BuildStats:
    """Counters of one build (for logs and benchmarks)."""

    tracks: int = 0
    proposals: int = 0
    points: int = 0
    read_seconds: float = 0.0
    build_seconds: float = 0.0


def build_sequence_track_data(sequence: Sequence, trackset: TrackSet, *,
                              extra_width: Union[float, Dict[str, float]] = 2.0,
                              max_points: int = 1024, seed: int = 0, with_gt: bool = True,
                              points=None) -> tuple:
    """Crops, proposals and GT of every track of ``trackset``.

    Args:
        sequence: the sequence the tracks belong to (points, poses, GT).
        trackset: its tracks (world frame).
        extra_width: total expansion of l, w and h, metres (or ``{class name: metres}``).
        max_points: points kept per proposal.
        seed: base seed of the subsampling.
        with_gt: attach the sequence's GT (world frame).
        points: optional callable ``frame → (N, C)`` points (default: read from disk).

    Returns:
        ``(tracks, gt, meta, stats)``: a list of dicts with the TrackRecord fields, the GT dict
        (or None), the metadata and :class:`BuildStats`.
    """
    import time
    check_trackset_match(trackset, sequence.name, len(sequence),
                         f'trackset {trackset.sequence_name!r}')
    _check_options(extra_width, max_points)
    load = points or sequence.load_points
    rng = np.random.default_rng([seed, zlib.crc32(sequence.name.encode())])
    tracks = list(trackset)
    index = {t.track_id: k for k, t in enumerate(tracks)}
    ref = np.stack([sequence.frames[t.frame_idx[0]].ego2world for t in tracks]) if tracks \
        else np.zeros((0, 4, 4))
    world2ref = np.stack([invert_pose(p) for p in ref]) if tracks else np.zeros((0, 4, 4))
    widths = np.array([extra_width.get(CLASS_NAMES[t.label], 2.0) if isinstance(
        extra_width, dict) else float(extra_width) for t in tracks])
    kept_points, kept_rows, kept_frames = [], [], []
    stats = BuildStats(tracks=len(tracks))
    by_frame = trackset.by_frame()
    columns = None
    for f in sorted(by_frame):
        ft = by_frame[f]
        start = time.perf_counter()
        pts = load(f)
        stats.read_seconds += time.perf_counter() - start
        start = time.perf_counter()
        columns = pts.shape[1]
        ego2world = sequence.frames[f].ego2world
        rows = np.array([index[t] for t in ft.track_ids])
        boxes = world_to_ego_boxes(ft.boxes_world, ego2world)
        w = widths[rows]  # expand_boxes with one width per box: l, w, h + w, centre kept
        boxes[:, 3:6] += w[:, None]
        boxes[:, 2] -= w / 2
        pairs = point_box_pairs(pts, boxes, sort=False)
        pidx, bidx = pairs.point_idx.numpy(), pairs.box_idx.numpy()
        if len(pidx):
            order = np.lexsort((rng.random(len(pidx)), bidx))
            pidx, bidx = pidx[order], bidx[order]
            first = np.searchsorted(bidx, bidx)
            keep = (np.arange(len(bidx)) - first) < max_points
            pidx, bidx = pidx[keep], bidx[keep]
            # ego(f) → reference pose of each point's track, one matrix per box run
            to_ref = world2ref[rows] @ ego2world  # (M, 4, 4)
            sel = pts[pidx].astype(np.float64)
            out = np.empty((len(sel), sel.shape[1] + 1))
            out[:, 3:-1] = sel[:, 3:]
            out[:, -1] = TIME_ENCODING_SCALE * f
            bounds = np.searchsorted(bidx, np.arange(len(rows) + 1))
            for j in np.flatnonzero(np.diff(bounds)):
                s0, s1 = bounds[j], bounds[j + 1]
                out[s0:s1, :3] = sel[s0:s1, :3] @ to_ref[j, :3, :3].T + to_ref[j, :3, 3]
            kept_points.append(out.astype(np.float32))
            kept_rows.append(rows[bidx])
            kept_frames.append(np.full(len(out), f, np.int32))
        stats.build_seconds += time.perf_counter() - start
    start = time.perf_counter()
    ncols = (columns if columns is not None else 4) + 1
    # all kept points, grouped by track (stable: frame order inside a track is kept)
    if kept_points:
        all_rows = np.concatenate(kept_rows)
        order = np.argsort(all_rows, kind='stable')
        all_points = np.concatenate(kept_points)[order]
        all_frames = np.concatenate(kept_frames)[order]
        offsets = np.searchsorted(all_rows[order], np.arange(len(tracks) + 1))
    else:
        all_points = np.zeros((0, ncols), np.float32)
        all_frames = np.zeros(0, np.int32)
        offsets = np.zeros(len(tracks) + 1, np.int64)
    records = []
    for k, t in enumerate(tracks):
        records.append(dict(track_id=t.track_id, label=t.label, ref_pose=ref[k],
                            proposals=transform_boxes(t.boxes_world, world2ref[k]),
                            proposal_frame=t.frame_idx, proposal_scores=t.scores,
                            proposal_source=t.source,
                            points=all_points[offsets[k]:offsets[k + 1]],
                            point_frame=all_frames[offsets[k]:offsets[k + 1]]))
        stats.proposals += len(t)
    stats.points = len(all_points)
    gt = _sequence_gt(sequence) if with_gt else None
    stats.build_seconds += time.perf_counter() - start
    cols = list(sequence.metainfo.get('point_columns', [])) or [f'c{i}' for i in range(
        ncols - 1)]
    meta = dict(point_columns=cols[:ncols - 1] + ['time_enc'], num_point_columns=ncols,
                extra_width=extra_width, max_points=max_points, seed=seed,
                num_frames=len(sequence), classes=list(sequence.classes))
    return records, gt, meta, stats


def _check_options(extra_width, max_points: int) -> None:
    """Class names of a per-class ``extra_width`` must be known (a typo would silently fall
    back to the default); widths ``>= 0``; ``max_points >= 1``."""
    widths = extra_width if isinstance(extra_width, dict) else {'all': extra_width}
    unknown = [c for c in widths if c not in CLASS_NAMES] if widths is extra_width else []
    if unknown:
        raise ValueError(f'extra_width: unknown class name(s) {unknown}; the classes are '
                         f'{list(CLASS_NAMES)}')
    bad = {c: w for c, w in widths.items()
           if not isinstance(w, (int, float)) or isinstance(w, bool) or not w >= 0}
    if bad:
        raise ValueError(f'extra_width: widths must be numbers >= 0 (metres), got {bad}')
    if not isinstance(max_points, (int, np.integer)) or max_points < 1:
        raise ValueError(f'max_points: must be an integer >= 1, got {max_points!r}')


def _sequence_gt(sequence: Sequence) -> Optional[dict]:
    frames, boxes, labels, tracks, nums = [], [], [], [], []
    for i, f in enumerate(sequence.frames):
        if f.gt is None or len(f.gt) == 0:
            continue
        frames.append(np.full(len(f.gt), f.frame_idx))
        boxes.append(ego_to_world_boxes(f.gt.bboxes_3d, f.ego2world))
        labels.append(sequence.gt_labels(i))  # by name, project class order (-1: other)
        tracks.append(f.gt.track_ids)
        nums.append(f.gt.num_lidar_pts)
    if not frames:
        return dict(frame=np.zeros(0, np.int64), boxes_world=np.zeros((0, 7)),
                    labels=np.zeros(0, np.int64), track=np.zeros(0, str),
                    num_points=np.zeros(0, np.int64))
    return dict(frame=np.concatenate(frames), boxes_world=np.concatenate(boxes),
                labels=np.concatenate(labels), track=np.concatenate(tracks),
                num_points=np.concatenate(nums))
