"""The per-sequence track database: points of every track in its reference pose.

Shape shorthand: T tracks of the sequence, P proposals (all tracks), N points (all tracks),
C point columns (the sequence's columns + the time encoding), G GT boxes of the sequence.

For each track of a :class:`~ctrl_plugin.structures.TrackSet`, the **reference pose** is the
ego frame of the track's first frame. Stored per sequence in one ``.npz`` (written
atomically), tracks packed with offsets:

* ``track_ids (T,)`` str, ``labels (T,)``, ``ref_pose (T, 4, 4)`` (reference ego → world);
* ``prop_offsets (T + 1,)``; ``prop_frame (P,)`` frame index, ``prop_boxes (P, 7)`` LiDAR
  boxes in the reference pose, ``prop_scores (P,)``, ``prop_source (P,)``;
* ``pts_offsets (T + 1,)``; ``points (N, C)`` float32 in the reference pose, the last column
  ``0.01 × frame_idx`` (absolute frame index), ``point_frame (N,)`` int32;
* GT of the sequence in the **world** frame (training splits): ``gt_frame (G,)``,
  ``gt_boxes_world (G, 7)``, ``gt_labels (G,)``, ``gt_track (G,)`` str, ``gt_num_points (G,)``;
* ``meta`` JSON: sequence name, point columns, crop settings.
"""
import json
import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from ..geometry import transform_boxes
from ..geometry.transforms import invert_pose
from ..utils.io import atomic_write, read_npz, write_npz

TIME_ENCODING_SCALE = 0.01


@dataclass
class TrackRecord:
    """One track of the database, everything in its reference pose (see module doc)."""

    sequence_name: str
    track_id: str
    label: int
    ref_pose: np.ndarray
    proposals: np.ndarray
    proposal_frame: np.ndarray
    proposal_scores: np.ndarray
    proposal_source: np.ndarray
    points: np.ndarray
    point_frame: np.ndarray
    gt_boxes: Optional[np.ndarray] = None
    gt_frame: Optional[np.ndarray] = None
    gt_labels: Optional[np.ndarray] = None
    gt_track: Optional[np.ndarray] = None
    meta: Dict = field(default_factory=dict)


class TrackDatabase:
    """Read access to one sequence's database file (loaded once, tracks sliced on demand)."""

    def __init__(self, path: str) -> None:
        self.path = os.fspath(path)
        self.data = read_npz(self.path, None, 'track database')
        missing = [k for k in ('meta', 'track_ids', 'labels', 'ref_pose', 'prop_offsets',
                               'prop_boxes', 'pts_offsets', 'points', 'point_frame')
                   if k not in self.data]
        if missing:
            raise ValueError(f'track database {self.path}: missing field(s) {missing}; rebuild '
                             'it with tools/dataset_converters/create_track_data.py --overwrite')
        self.meta = json.loads(str(self.data['meta']))
        for key, rows in (('prop_offsets', len(self.data['prop_boxes'])),
                          ('pts_offsets', len(self.data['points']))):
            off = self.data[key]
            if (len(off) != len(self.data['track_ids']) + 1 or (off[:1] != 0).any()
                    or (np.diff(off) < 0).any() or off[-1] != rows):
                raise ValueError(f'track database {self.path}: {key}: inconsistent with the '
                                 f'{len(self.data["track_ids"])} tracks and {rows} rows')
        self.has_gt = 'gt_frame' in self.data

    def __len__(self) -> int:
        return len(self.data['track_ids'])

    def record(self, k: int) -> TrackRecord:
        """Track ``k`` with the sequence's GT moved into its reference pose."""
        d = self.data
        ps, pe = d['prop_offsets'][k], d['prop_offsets'][k + 1]
        qs, qe = d['pts_offsets'][k], d['pts_offsets'][k + 1]
        rec = TrackRecord(self.meta['sequence_name'], str(d['track_ids'][k]),
                          int(d['labels'][k]), d['ref_pose'][k], d['prop_boxes'][ps:pe],
                          d['prop_frame'][ps:pe], d['prop_scores'][ps:pe],
                          d['prop_source'][ps:pe], d['points'][qs:qe], d['point_frame'][qs:qe],
                          meta=self.meta)
        if self.has_gt:
            world2ref = invert_pose(rec.ref_pose)
            rec.gt_boxes = transform_boxes(d['gt_boxes_world'], world2ref) if len(
                d['gt_boxes_world']) else np.zeros((0, 7))
            rec.gt_frame = d['gt_frame']
            rec.gt_labels = d['gt_labels']
            rec.gt_track = d['gt_track']
        return rec

    def summary(self) -> Dict[str, np.ndarray]:
        """Per track: ``label``, ``frames`` (proposals), ``observed`` (proposals matched to a
        detection) and ``points`` counts."""
        d = self.data
        observed = np.add.reduceat((d['prop_source'] == 0).astype(np.int64),
                                   d['prop_offsets'][:-1]) if len(d['prop_source']) else \
            np.zeros(len(d['labels']), np.int64)
        empty = np.diff(d['prop_offsets']) == 0
        observed = np.where(empty, 0, observed)
        return dict(label=d['labels'], frames=np.diff(d['prop_offsets']), observed=observed,
                    points=np.diff(d['pts_offsets']))


def write_database(path: str, sequence_name: str, tracks: List[dict], gt: Optional[dict],
                   meta: dict) -> None:
    """Pack ``tracks`` (dicts with the TrackRecord fields) and the GT into one file."""
    def cat(key, shape, dtype):
        parts = [t[key] for t in tracks]
        return np.concatenate(parts).astype(dtype) if parts else np.zeros(shape, dtype)

    arrays = dict(
        track_ids=np.array([t['track_id'] for t in tracks], dtype=str),
        labels=np.array([t['label'] for t in tracks], np.int64),
        ref_pose=np.array([t['ref_pose'] for t in tracks]).reshape(-1, 4, 4),
        prop_offsets=np.concatenate([[0], np.cumsum([len(t['proposals']) for t in tracks])]
                                    ).astype(np.int64),
        prop_frame=cat('proposal_frame', (0,), np.int64),
        prop_boxes=cat('proposals', (0, 7), np.float64),
        prop_scores=cat('proposal_scores', (0,), np.float64),
        prop_source=cat('proposal_source', (0,), np.int8),
        pts_offsets=np.concatenate([[0], np.cumsum([len(t['points']) for t in tracks])]
                                   ).astype(np.int64),
        points=cat('points', (0, meta['num_point_columns']), np.float32),
        point_frame=cat('point_frame', (0,), np.int32),
        meta=np.array(json.dumps(dict(meta, sequence_name=sequence_name), default=str)))
    if gt is not None:
        arrays.update(gt_frame=gt['frame'].astype(np.int64),
                      gt_boxes_world=gt['boxes_world'].reshape(-1, 7),
                      gt_labels=gt['labels'].astype(np.int64),
                      gt_track=np.asarray(gt['track'], dtype=str),
                      gt_num_points=gt['num_points'].astype(np.int64))
    with atomic_write(path, 'wb') as fh:
        write_npz(fh, **arrays)
