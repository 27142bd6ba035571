"""From the forward tracking state to the sequence's tracks: gap filling, forward extension
and backtracing (pure numpy; no registry).

World frame, LiDAR boxes ``(x, y, z_bottom, l, w, h, yaw)``; ``num_frames`` frames, the
tracked ones first. Predicted boxes after a track's last observation that were never confirmed
are not output (the forward extension replaces them); extensions never leave
``[0, num_frames)``.
"""
import numpy as np

from ..structures import TrackSet, TrackSource
from ..structures.track import tracks_from_columns
from .forward_tracking import ForwardTracker, concat_chunks
from .options import ExtensionOptions, FillingOptions
from .track_filling import backtrace_states, extend_states, interpolate_gaps


def finalize_tracks(state: ForwardTracker, filling: FillingOptions,
                    extension: ExtensionOptions, min_hits: int, num_frames: int,
                    metainfo: dict) -> TrackSet:
    """All tracks of ``state`` as a :class:`TrackSet` named ``state.sequence_name``.

    Args:
        state: the forward tracking of the sequence, after its last update.
        filling, extension: what to add between and beyond the observations.
        min_hits: tracks with fewer observations are not output.
        num_frames: frames of the sequence (≥ the tracked ones).
        metainfo: the TrackSet's metainfo (the tracker's settings).
    """
    n = int(num_frames)
    if n < len(state.timestamps):
        raise ValueError(f'num_frames {n} < frames tracked {len(state.timestamps)}')
    stamps = np.asarray(state.timestamps, np.float64)
    rows, frames, boxes, scores = concat_chunks(state.observations)
    order = np.lexsort((frames, rows))
    rows, frames, boxes, scores = rows[order], frames[order], boxes[order], scores[order]
    num_tracks = len(state.labels)
    starts = np.searchsorted(rows, np.arange(num_tracks))
    ends = np.searchsorted(rows, np.arange(num_tracks), side='right')
    first, last = frames[starts], frames[ends - 1]
    parts = [(rows, frames, boxes, scores, np.full(len(rows), TrackSource.OBSERVED, np.int8))]
    if filling.fill_gaps and filling.fill_mode == 'interpolate':
        parts.append(interpolate_gaps(rows, frames, boxes, scores, stamps,
                                      filling.max_fill_gap, filling.fill_score_decay))
    elif filling.fill_gaps and state.fills:
        f_rows, f_frames, f_boxes, f_scores = concat_chunks(state.fills)
        parts.append((f_rows, f_frames, f_boxes, f_scores,
                      np.full(len(f_rows), TrackSource.FILLED, np.int8)))
    e = extension
    span = last - first + 1
    long = span > e.long_track_frames
    extendable = (ends - starts) >= e.min_extend_observations
    if e.extend_forward:
        count = np.where(long, n - 1 - last, np.minimum(e.extend_frames, n - 1 - last))
        count = np.minimum(count, len(stamps) - 1 - last) * extendable
        parts.append(extend_states(state.last_state, last, count, +1, stamps,
                                   state.last_score, TrackSource.EXTENDED_FORWARD,
                                   e.extend_score_decay))
    if e.backtrace and num_tracks:
        first_state = backtrace_states(frames, boxes, starts, ends, stamps, state.motion)
        count = np.where(long, first, np.minimum(e.extend_frames, first)) * extendable
        parts.append(extend_states(first_state, first, count, -1, stamps, state.first_score,
                                   TrackSource.EXTENDED_BACKWARD, e.extend_score_decay))
    cols = [np.concatenate([p[i] for p in parts]) for i in range(5)]
    order = np.lexsort((cols[1], cols[0]))
    cols = [c[order] for c in cols]
    bounds = np.searchsorted(cols[0], np.arange(num_tracks + 1))
    tracks = tracks_from_columns(np.arange(num_tracks), state.labels, bounds, *cols[1:],
                                 where=f'{state.sequence_name}: tracks')
    if min_hits > 1:
        tracks = [t for t, k in zip(tracks, ends - starts) if k >= min_hits]
    return TrackSet(state.sequence_name, tracks, n, metainfo)
