"""Base-detector output of one sequence: per frame, boxes in that frame's **ego** frame.

Shape shorthand: F = frames of the sequence, M = detections in a frame, K = all detections.
On disk: one ``.npz`` per sequence (``frame_idx (K,)``, ``bbox_3d (K, 7)``, ``score (K,)``,
``label (K,)``, ``num_frames``, ``sequence_name``, ``timestamps (F,)`` seconds when known
(empty otherwise), ``metainfo`` JSON), written atomically. The timestamps let a reader check
that a detection file belongs to the sequence it is used with
(:func:`check_detections_match`).
"""
import json
import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Union

import numpy as np

from ..utils.io import atomic_write, read_npz, write_npz
from ._checks import as_array, as_labels, check_boxes, check_finite, check_length
from .sequence import DEFAULT_CLASSES


@dataclass
class FrameDetections:
    """Detections of one frame.

    Attributes:
        bboxes_3d: ``(M, 7)`` float64 LiDAR boxes ``(x, y, z_bottom, l, w, h, yaw)``, ego frame.
        scores: ``(M,)`` float64 confidence.
        labels: ``(M,)`` int64 class index.
    """

    bboxes_3d: np.ndarray
    scores: np.ndarray
    labels: np.ndarray
    field: str = 'detections'

    def __post_init__(self) -> None:
        self.bboxes_3d = check_boxes(self.bboxes_3d, f'{self.field}.bbox_3d')
        n = self.bboxes_3d.shape[0]
        self.scores = check_finite(check_length(
            as_array(self.scores, np.float64, f'{self.field}.score', 1) if n else np.zeros(0),
            n, f'{self.field}.score'), f'{self.field}.score')
        if (self.scores < 0).any():
            raise ValueError(f'{self.field}.score: negative score '
                             f'{float(self.scores[self.scores < 0][0])} (confidences are >= 0)')
        self.labels = check_length(
            as_labels(self.labels, f'{self.field}.label') if n else np.zeros(0, np.int64), n,
            f'{self.field}.label')

    def __len__(self) -> int:
        return int(self.bboxes_3d.shape[0])

    @classmethod
    def empty(cls) -> 'FrameDetections':
        """A frame without detections."""
        return cls(np.zeros((0, 7)), np.zeros(0), np.zeros(0, np.int64))


@dataclass
class SequenceDetections:
    """Detections of every frame of one sequence (``frames[i]`` is frame_idx ``i``).

    Labels index ``metainfo['classes']`` (default ``Car, Pedestrian, Cyclist``); a label
    outside it raises ``ValueError`` naming the frame. ``timestamps`` (``(F,)`` seconds, the
    sequence's frame times) is optional; when given it must have one entry per frame."""

    sequence_name: str
    frames: List[FrameDetections]
    metainfo: Dict = field(default_factory=dict)
    timestamps: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        if self.timestamps is not None:
            where = f'detections {self.sequence_name!r}: timestamps'
            self.timestamps = check_finite(check_length(
                as_array(self.timestamps, np.float64, where, 1), len(self.frames), where), where)
        classes = self.metainfo.get('classes', DEFAULT_CLASSES)
        for i, f in enumerate(self.frames):
            if len(f) and f.labels.max() >= len(classes):
                raise ValueError(f'detections {self.sequence_name!r}: frame {i}: label '
                                 f'{int(f.labels.max())} outside the {len(classes)} classes '
                                 f'{list(classes)}')

    def __len__(self) -> int:
        return len(self.frames)

    def save(self, path: Union[str, os.PathLike]) -> None:
        """Write one ``.npz`` atomically."""
        counts = [len(f) for f in self.frames]

        def cat(name, shape):
            parts = [getattr(f, name) for f in self.frames]
            return np.concatenate(parts) if parts else np.zeros(shape)

        with atomic_write(path, 'wb') as fh:
            write_npz(fh, sequence_name=np.array(self.sequence_name),
                      num_frames=np.array(len(self.frames)),
                      frame_idx=np.repeat(np.arange(len(self.frames)), counts).astype(np.int64),
                      bbox_3d=cat('bboxes_3d', (0, 7)), score=cat('scores', (0,)),
                      label=cat('labels', (0,)).astype(np.int64),
                      timestamps=np.zeros(0) if self.timestamps is None else self.timestamps,
                      metainfo=np.array(json.dumps(self.metainfo, default=str)))

    @classmethod
    def load(cls, path: Union[str, os.PathLike]) -> 'SequenceDetections':
        """Read a file written by :meth:`save`; errors name the file and field."""
        path = os.fspath(path)
        data = read_npz(path, ('sequence_name', 'num_frames', 'frame_idx', 'bbox_3d', 'score',
                               'label', 'metainfo'), 'detections file', optional=('timestamps',))
        try:
            n = int(data['num_frames'])
            frame_idx, boxes, score, label = (data[k] for k in ('frame_idx', 'bbox_3d',
                                                                  'score', 'label'))
            for key, arr in (('bbox_3d', boxes), ('score', score), ('label', label)):
                if len(arr) != len(frame_idx):
                    raise ValueError(f'{key}: {len(arr)} rows, frame_idx has {len(frame_idx)}')
            if frame_idx.size and (frame_idx.min() < 0 or frame_idx.max() >= n):
                raise ValueError(f'frame_idx outside [0, {n})')
            order = np.argsort(frame_idx, kind='stable')
            bounds = np.searchsorted(frame_idx[order], np.arange(n + 1))
            frames = []
            for f in range(n):
                sel = order[bounds[f]:bounds[f + 1]]
                frames.append(FrameDetections(boxes[sel], score[sel], label[sel],
                                              field=f'frame {f}'))
            stamps = data.get('timestamps', np.zeros(0))
            return cls(str(data['sequence_name']), frames, json.loads(str(data['metainfo'])),
                       stamps if len(stamps) else None)
        except (ValueError, IndexError) as err:
            raise ValueError(f'detections file {path}: {err}') from err


def check_detections_match(det: SequenceDetections, name: str, timestamps: np.ndarray,
                           where: str, tolerance_s: float = 1e-3) -> None:
    """Raise ``ValueError`` (prefixed ``where``, e.g. the file) unless ``det`` belongs to the
    sequence ``name`` with frame times ``timestamps`` (``(F,)`` seconds): same name, same
    frame count and — when the file records them — the same timestamps within
    ``tolerance_s``. A detection file copied under another sequence's name, or one of a
    re-converted sequence with other frames, would otherwise be used with the wrong poses."""
    if det.sequence_name != name:
        raise ValueError(f'{where}: detections of sequence {det.sequence_name!r}, not of '
                         f"{name!r}: a copied or renamed file would be used with another "
                         "sequence's poses")
    if len(det) != len(timestamps):
        raise ValueError(f'{where}: {len(det)} frames, sequence {name!r} has {len(timestamps)}')
    if det.timestamps is not None:
        off = np.abs(det.timestamps - np.asarray(timestamps, np.float64)) > tolerance_s
        if off.any():
            i = int(np.flatnonzero(off)[0])
            raise ValueError(f'{where}: timestamps: frame {i} is at {det.timestamps[i]:.6f} s, '
                             f'sequence {name!r} frame {i} at {float(timestamps[i]):.6f} s '
                             '(detections of another version of the sequence?)')
