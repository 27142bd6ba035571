"""Flat box sets that every metric reads, and the builders that make them.

Shape shorthand: K = boxes in the set (all frames of all sequences together).

An :class:`EvalSet` is the interchange layout of the evaluation: one row per box, with a
``frame_id`` that is unique across the whole set (sequence × frame). Boxes are LiDAR
``(x, y, z_bottom, l, w, h, yaw)`` in **one frame per frame_id** — GT and predictions of the
same ``frame_id`` must share it (we use each frame's ego frame; IoU does not care which).
"""
import warnings
from dataclasses import dataclass
from typing import Dict, Iterable, List, Optional, Tuple
from typing import Sequence as Seq

import numpy as np

from ...geometry import world_to_ego_boxes
from ...structures import (
    Sequence,
    SequenceDetections,
    TrackSet,
    check_detections_match,
    check_trackset_match,
)


@dataclass
class EvalSet:
    """Boxes of many frames, for GT or predictions.

    Attributes:
        frame_id: ``(K,)`` int64 unique id of the box's frame across the whole set.
        boxes: ``(K, 7)`` float64 LiDAR boxes, in the frame's ego frame.
        labels: ``(K,)`` int64 class index (``Car, Pedestrian, Cyclist``).
        scores: ``(K,)`` float64 confidence (GT: 1).
        track_ids: ``(K,)`` int64 identity (``-1`` if unknown).
        num_points: ``(K,)`` int64 LiDAR points in the box (GT; predictions ``-1``).
        difficulty: ``(K,)`` int64 Waymo level 1/2 (GT; predictions 0).
        sequence_id: ``(K,)`` int64 index of the box's sequence.
        frame_keys: ``frame_id → (sequence name, frame_idx)`` for every frame of the set,
            including frames without boxes.
    """

    frame_id: np.ndarray
    boxes: np.ndarray
    labels: np.ndarray
    scores: np.ndarray
    track_ids: np.ndarray
    num_points: np.ndarray
    difficulty: np.ndarray
    sequence_id: np.ndarray
    frame_keys: Dict[int, Tuple[str, int]]

    def __post_init__(self) -> None:
        k = len(self.frame_id)
        for name in ('boxes', 'labels', 'scores', 'track_ids', 'num_points', 'difficulty',
                     'sequence_id'):
            if len(getattr(self, name)) != k:
                raise ValueError(f'EvalSet.{name}: {len(getattr(self, name))} rows, '
                                 f'frame_id has {k}')
        if k and not np.isfinite(self.boxes).all():
            raise ValueError('EvalSet.boxes: contains NaN or inf values')

    def __len__(self) -> int:
        return len(self.frame_id)

    def select(self, mask: np.ndarray) -> 'EvalSet':
        """Rows where ``mask`` is True (frame_keys kept)."""
        return EvalSet(self.frame_id[mask], self.boxes[mask], self.labels[mask],
                       self.scores[mask], self.track_ids[mask], self.num_points[mask],
                       self.difficulty[mask], self.sequence_id[mask], self.frame_keys)


def _frame_ids(names: Seq[str], lengths: Seq[int]) -> Dict[Tuple[str, int], int]:
    ids, next_id = {}, 0
    for name, n in zip(names, lengths):
        for f in range(n):
            ids[(name, f)] = next_id
            next_id += 1
    return ids


def frame_index(sequences: Iterable[Sequence]) -> Dict[Tuple[str, int], int]:
    """``(sequence name, frame_idx) → frame_id`` for sequences in the given order."""
    seqs = list(sequences)
    return _frame_ids([s.name for s in seqs], [len(s) for s in seqs])


def _build(rows: List[tuple], ids: Dict[Tuple[str, int], int], seq_index: Dict[str, int]
           ) -> EvalSet:
    keys = {v: k for k, v in ids.items()}
    if not rows:
        z = np.zeros(0, np.int64)
        return EvalSet(z, np.zeros((0, 7)), z, np.zeros(0), z, z, z, z, keys)
    cols = list(zip(*rows))
    frame = np.concatenate(cols[0]).astype(np.int64)
    return EvalSet(frame, np.concatenate(cols[1]).reshape(-1, 7).astype(np.float64),
                   np.concatenate(cols[2]).astype(np.int64),
                   np.concatenate(cols[3]).astype(np.float64),
                   np.concatenate(cols[4]).astype(np.int64),
                   np.concatenate(cols[5]).astype(np.int64),
                   np.concatenate(cols[6]).astype(np.int64),
                   np.concatenate(cols[7]).astype(np.int64), keys)


def _int_ids(values: np.ndarray, table: Dict[str, int]) -> np.ndarray:
    out = np.empty(len(values), np.int64)
    for i, v in enumerate(values):
        out[i] = table.setdefault(str(v), len(table))
    return out


def gt_eval_set(sequences: Seq[Sequence]) -> EvalSet:
    """GT of labelled frames (ego frame); labels mapped by class name
    (:meth:`Sequence.gt_labels`); track ids mapped to ints per sequence order.

    Raises:
        ValueError: naming the sequence and frame when a GT label is outside the sequence's
            class list."""
    ids = frame_index(sequences)
    seq_index = {s.name: i for i, s in enumerate(sequences)}
    rows, table = [], {}
    for s in sequences:
        for i, f in enumerate(s.frames):
            gt = f.gt
            if gt is None or len(gt) == 0:
                continue
            n = len(gt)
            rows.append((np.full(n, ids[(s.name, f.frame_idx)]), gt.bboxes_3d, s.gt_labels(i),
                         np.ones(n), _int_ids(np.char.add(s.name + '/', gt.track_ids), table),
                         gt.num_lidar_pts, gt.difficulty, np.full(n, seq_index[s.name])))
    return _build(rows, ids, seq_index)


def prediction_eval_set(sequences: Seq[Sequence],
                        per_frame: Dict[Tuple[str, int], tuple]) -> EvalSet:
    """Predictions given per ``(sequence, frame_idx)`` as ``(boxes_ego (M,7), scores (M,),
    labels (M,), track_ids (M,) or None)``; frames follow ``sequences``.

    Predictions on frames **without GT annotation** (``FrameRecord.gt is None``; a labelled
    frame with zero objects is annotated) are left out with a warning: nothing says whether
    they are right, so they are neither TP nor FP."""
    ids = frame_index(sequences)
    seq_index = {s.name: i for i, s in enumerate(sequences)}
    labelled = {(s.name, f.frame_idx) for s in sequences for f in s.frames if f.gt is not None}
    rows, unlabelled = [], 0
    for key, value in per_frame.items():
        if key not in ids:
            raise ValueError(f'prediction for unknown frame {key} (not in the GT sequences)')
        if key not in labelled:
            unlabelled += int(len(value[1]) > 0)
            continue
        boxes, scores, labels = value[:3]
        track = value[3] if len(value) > 3 and value[3] is not None else None
        n = len(scores)
        if n == 0:
            continue
        rows.append((np.full(n, ids[key]), np.asarray(boxes), np.asarray(labels),
                     np.asarray(scores),
                     np.full(n, -1) if track is None else np.asarray(track, np.int64),
                     np.full(n, -1), np.zeros(n), np.full(n, seq_index[key[0]])))
    if unlabelled:
        warnings.warn(f'{unlabelled} frame(s) with predictions have no GT annotation; their '
                      'predictions are not scored', stacklevel=2)
    return _build(rows, ids, seq_index)


def trackset_eval_set(sequences: Seq[Sequence], tracksets: Seq[TrackSet],
                      min_score: Optional[float] = None) -> EvalSet:
    """Tracks (world frame) → per-frame predictions in each frame's ego frame, with int
    track ids (unique over the set)."""
    by_name = {s.name: s for s in sequences}
    per_frame, table = {}, {}
    for ts in tracksets:
        seq = by_name.get(ts.sequence_name)
        if seq is None:
            raise ValueError(f'trackset {ts.sequence_name!r}: no such GT sequence')
        check_trackset_match(ts, seq.name, len(seq), f'trackset {ts.sequence_name!r}')
        for f, ft in ts.by_frame().items():
            keep = ft.scores >= min_score if min_score is not None else slice(None)
            boxes = world_to_ego_boxes(ft.boxes_world[keep], seq.frames[f].ego2world)
            tid = _int_ids(np.char.add(ts.sequence_name + '/', ft.track_ids[keep]), table)
            per_frame[(seq.name, f)] = (boxes, ft.scores[keep], ft.labels[keep], tid)
    return prediction_eval_set(sequences, per_frame)


def detections_eval_set(sequences: Seq[Sequence],
                        detections: Seq[SequenceDetections]) -> EvalSet:
    """Base detections (ego frame, no track ids) as predictions for the GT ``sequences``."""
    by_name = {s.name: s for s in sequences}
    per_frame = {}
    for det in detections:
        seq = by_name.get(det.sequence_name)
        if seq is None:
            raise ValueError(f'detections {det.sequence_name!r}: no such GT sequence')
        check_detections_match(det, seq.name, seq.timestamps,
                               f'detections {det.sequence_name!r}')
        for f, fd in enumerate(det.frames):
            per_frame[(seq.name, f)] = (fd.bboxes_3d, fd.scores, fd.labels, None)
    return prediction_eval_set(sequences, per_frame)
