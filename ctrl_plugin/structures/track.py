"""Tracks of one sequence (tracker output, refiner output).

Shape shorthand: T = tracks in a set, F = frames of one track, K = all boxes of a set.

A :class:`Track` holds one object over its frames, **world** frame boxes
``(x, y, z_bottom, l, w, h, yaw)``; ``source`` says where each box came from
(:class:`TrackSource`). A :class:`TrackSet` is all tracks of one sequence; flattened per frame it
is a MOT result. On disk a TrackSet is one ``.npz`` per sequence (ragged tracks packed with
offsets), written atomically.
"""
import enum
import json
import os
from dataclasses import dataclass, field
from typing import Dict, Iterator, List, NamedTuple, Optional, Union

import numpy as np

from ..utils.io import atomic_write, read_npz, write_npz
from ._checks import (
    as_array,
    as_labels,
    check_boxes,
    check_finite,
    check_length,
    check_strictly_increasing,
)


class TrackSource(enum.IntEnum):
    """Origin of a track box."""

    OBSERVED = 0           #: matched to a detection
    FILLED = 1             #: motion-model prediction inside a gap between observations
    EXTENDED_FORWARD = 2   #: prediction after the last observation
    EXTENDED_BACKWARD = 3  #: backward prediction before the first observation


@dataclass
class Track:
    """One tracked object.

    Attributes:
        track_id: identity, unique within its :class:`TrackSet` (ints are stored as str).
        label: class index (into the sequence's classes).
        frame_idx: ``(F,)`` int64, strictly increasing frame positions in the sequence.
        boxes_world: ``(F, 7)`` float64 world-frame LiDAR boxes, finite, positive sizes.
        scores: ``(F,)`` float64 confidence per box, finite.
        source: ``(F,)`` int8 :class:`TrackSource` values.
    """

    track_id: str
    label: int
    frame_idx: np.ndarray
    boxes_world: np.ndarray
    scores: np.ndarray
    source: Optional[np.ndarray] = None
    #: set False only by code that has validated the same arrays already (in bulk)
    validate: bool = field(default=True, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.track_id = str(self.track_id)
        if not self.validate:
            self.label = int(self.label)
            return
        where = f'track {self.track_id!r}'
        self.label = int(self.label)
        self.frame_idx = as_array(self.frame_idx, np.int64, f'{where}: frame_idx', 1)
        check_strictly_increasing(self.frame_idx, f'{where}: frame_idx')
        if self.frame_idx.size and self.frame_idx[0] < 0:
            raise ValueError(f'{where}: frame_idx: negative frame index')
        n = self.frame_idx.shape[0]
        self.boxes_world = check_length(check_boxes(self.boxes_world, f'{where}: boxes_world'),
                                        n, f'{where}: boxes_world')
        self.scores = check_finite(check_length(
            as_array(self.scores, np.float64, f'{where}: scores', 1), n, f'{where}: scores'),
            f'{where}: scores')
        if self.source is None:
            self.source = np.zeros(n, dtype=np.int8)
        self.source = check_length(as_array(self.source, np.int8, f'{where}: source', 1), n,
                                   f'{where}: source')
        valid = {int(s) for s in TrackSource}
        if not set(np.unique(self.source).tolist()) <= valid:
            raise ValueError(f'{where}: source: values must be in {sorted(valid)}')

    def __len__(self) -> int:
        return int(self.frame_idx.shape[0])


def tracks_from_columns(track_ids, labels, offsets: np.ndarray, frame_idx: np.ndarray,
                        boxes_world: np.ndarray, scores: np.ndarray, source: np.ndarray,
                        where: str = 'tracks') -> List[Track]:
    """Tracks from packed columns (track ``k`` is rows ``offsets[k]:offsets[k+1]``), checking
    every invariant of :class:`Track` once over all rows (vectorised) instead of per track."""
    frame_idx = as_array(frame_idx, np.int64, f'{where}: frame_idx', 1)
    boxes_world = check_boxes(boxes_world, f'{where}: boxes_world')
    scores = check_finite(as_array(scores, np.float64, f'{where}: scores', 1),
                          f'{where}: scores')
    source = as_array(source, np.int8, f'{where}: source', 1)
    n = len(frame_idx)
    for name, arr in (('boxes_world', boxes_world), ('scores', scores), ('source', source)):
        check_length(arr, n, f'{where}: {name}')
    offsets = np.asarray(offsets, np.int64)
    inner = np.ones(max(n - 1, 0), bool)
    inner[offsets[1:-1][(offsets[1:-1] > 0) & (offsets[1:-1] < n)] - 1] = False
    if n > 1 and (np.diff(frame_idx)[inner] <= 0).any():
        raise ValueError(f'{where}: frame_idx must be strictly increasing within each track')
    if n and frame_idx.min() < 0:
        raise ValueError(f'{where}: frame_idx: negative frame index')
    if not np.isin(source, [int(v) for v in TrackSource]).all():
        raise ValueError(f'{where}: source: values must be in {[int(v) for v in TrackSource]}')
    return [Track(str(track_ids[k]), int(labels[k]), frame_idx[offsets[k]:offsets[k + 1]],
                  boxes_world[offsets[k]:offsets[k + 1]], scores[offsets[k]:offsets[k + 1]],
                  source[offsets[k]:offsets[k + 1]], validate=False)
            for k in range(len(offsets) - 1)]


#: the members of a TrackSet file (:meth:`TrackSet.save`)
TRACKSET_FIELDS = ('sequence_name', 'num_frames', 'track_ids', 'labels', 'offsets', 'frame_idx',
                   'boxes_world', 'scores', 'source', 'metainfo')


class FrameTracks(NamedTuple):
    """Boxes of all tracks in one frame (a MOT result row block); M = boxes in the frame."""

    track_ids: np.ndarray    #: ``(M,)`` str
    labels: np.ndarray       #: ``(M,)`` int64
    boxes_world: np.ndarray  #: ``(M, 7)`` float64, world frame
    scores: np.ndarray       #: ``(M,)`` float64
    source: np.ndarray       #: ``(M,)`` int8


@dataclass
class TrackSet:
    """All tracks of one sequence.

    Attributes:
        sequence_name: the :class:`~ctrl_plugin.structures.Sequence` the tracks belong to.
        tracks: list of :class:`Track` with unique ``track_id``.
        num_frames: frames in the sequence (frame indices must be below it), or None.
        metainfo: provenance (e.g. tracker settings, classes); saved as JSON (tuples → lists).
    """

    sequence_name: str
    tracks: List[Track] = field(default_factory=list)
    num_frames: Optional[int] = None
    metainfo: Dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        ids = [t.track_id for t in self.tracks]
        if len(set(ids)) != len(ids):
            dup = next(i for i in ids if ids.count(i) > 1)
            raise ValueError(f'trackset {self.sequence_name!r}: duplicate track_id {dup!r}')
        if self.num_frames is not None:
            for t in self.tracks:
                if len(t) and t.frame_idx[-1] >= self.num_frames:
                    raise ValueError(f'trackset {self.sequence_name!r}: track {t.track_id!r} '
                                     f'frame_idx {int(t.frame_idx[-1])} >= num_frames '
                                     f'{self.num_frames}')

    def __len__(self) -> int:
        return len(self.tracks)

    def __iter__(self) -> Iterator[Track]:
        return iter(self.tracks)

    def by_frame(self) -> Dict[int, FrameTracks]:
        """Flatten to a MOT result: ``{frame_idx: FrameTracks}`` (frames without boxes absent)."""
        if not self.tracks:
            return {}
        frames = np.concatenate([t.frame_idx for t in self.tracks])
        ids = np.concatenate([np.full(len(t), t.track_id, dtype=object) for t in self.tracks])
        labels = np.concatenate([np.full(len(t), t.label, np.int64) for t in self.tracks])
        boxes = np.concatenate([t.boxes_world for t in self.tracks])
        scores = np.concatenate([t.scores for t in self.tracks])
        source = np.concatenate([t.source for t in self.tracks])
        order = np.argsort(frames, kind='stable')
        out = {}
        uniq, starts = np.unique(frames[order], return_index=True)
        ends = list(starts[1:]) + [len(order)]
        for f, s, e in zip(uniq, starts, ends):
            sel = order[s:e]
            out[int(f)] = FrameTracks(ids[sel].astype(str), labels[sel], boxes[sel],
                                      scores[sel], source[sel])
        return out

    def save(self, path: Union[str, os.PathLike]) -> None:
        """Write one ``.npz`` (atomically: a reader never sees a half-written file)."""
        lengths = np.array([len(t) for t in self.tracks], dtype=np.int64)
        offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)

        def cat(name, width=None):
            parts = [getattr(t, name) for t in self.tracks]
            if parts:
                return np.concatenate(parts)
            return np.zeros((0, width) if width else (0,))

        arrays = dict(
            sequence_name=np.array(self.sequence_name),
            num_frames=np.array(-1 if self.num_frames is None else self.num_frames),
            track_ids=np.array([t.track_id for t in self.tracks], dtype=str),
            labels=np.array([t.label for t in self.tracks], dtype=np.int64),
            offsets=offsets, frame_idx=cat('frame_idx').astype(np.int64),
            boxes_world=cat('boxes_world', 7), scores=cat('scores'),
            source=cat('source').astype(np.int8),
            metainfo=np.array(json.dumps(self.metainfo, default=str)))
        with atomic_write(path, 'wb') as fh:
            write_npz(fh, **arrays)

    @classmethod
    def load(cls, path: Union[str, os.PathLike]) -> 'TrackSet':
        """Read a file written by :meth:`save` (FileNotFoundError/ValueError name the file)."""
        path = os.fspath(path)
        data = read_npz(path, TRACKSET_FIELDS, 'trackset file')
        try:
            offsets, ids, frame_idx = data['offsets'], data['track_ids'], data['frame_idx']
            k, rows = len(ids), len(frame_idx)
            if (len(offsets) != k + 1 or offsets[0] != 0 or (np.diff(offsets) < 0).any()
                    or offsets[-1] != rows):
                raise ValueError(f'offsets: expected {k + 1} non-decreasing values from 0 to '
                                 f'{rows} (the rows of frame_idx), got {offsets[:8].tolist()}')
            labels = check_length(as_labels(data['labels'], 'labels'), k, 'labels')
            tracks = tracks_from_columns(ids, labels, offsets, frame_idx, data['boxes_world'],
                                         data['scores'], data['source'], where='tracks')
            num_frames = int(data['num_frames'])
            return cls(str(data['sequence_name']), tracks,
                       None if num_frames < 0 else num_frames,
                       json.loads(str(data['metainfo'])))
        except (ValueError, IndexError) as err:
            raise ValueError(f'trackset file {path}: {err}') from err


def check_trackset_match(trackset: TrackSet, name: str, num_frames: int, where: str) -> None:
    """Raise ``ValueError`` (prefixed ``where``) unless ``trackset`` belongs to the sequence
    ``name`` of ``num_frames`` frames: same name, a recorded frame count (if any) equal to it,
    and no box on a frame past its end."""
    if trackset.sequence_name != name:
        raise ValueError(f'{where}: trackset of sequence {trackset.sequence_name!r} does not '
                         f'belong to sequence {name!r}')
    if trackset.num_frames is not None and trackset.num_frames != num_frames:
        raise ValueError(f'{where}: trackset made for {trackset.num_frames} frames, sequence '
                         f'{name!r} has {num_frames}')
    for t in trackset:
        if len(t) and t.frame_idx[-1] >= num_frames:
            raise ValueError(f'{where}: track {t.track_id!r} has frame {int(t.frame_idx[-1])}, '
                             f'sequence {name!r} has {num_frames} frames')
