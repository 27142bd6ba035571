"""Base-detector output of one sequence: per frame, boxes in that frame's **ego** frame.

Shape shorthand: F = frames of the sequence, M = detections in a frame, K = all detections.
On disk: one ``.npz`` per sequence (``frame_idx (K,)``, ``bbox_3d (K, 7)``, ``score (K,)``,
``label (K,)``, ``num_frames``, ``sequence_name``, ``metainfo`` JSON), written atomically.
"""
import json
import os
import zipfile
from dataclasses import dataclass, field
from typing import Dict, List, Union

import numpy as np

from ..utils.io import atomic_write
from ._checks import as_array, as_labels, check_boxes, check_finite, check_length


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
    outside it raises ``ValueError`` naming the frame."""

    sequence_name: str
    frames: List[FrameDetections]
    metainfo: Dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        classes = self.metainfo.get('classes', ('Car', 'Pedestrian', 'Cyclist'))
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
            np.savez(fh, sequence_name=np.array(self.sequence_name),
                     num_frames=np.array(len(self.frames)),
                     frame_idx=np.repeat(np.arange(len(self.frames)), counts).astype(np.int64),
                     bbox_3d=cat('bboxes_3d', (0, 7)), score=cat('scores', (0,)),
                     label=cat('labels', (0,)).astype(np.int64),
                     metainfo=np.array(json.dumps(self.metainfo, default=str)))

    @classmethod
    def load(cls, path: Union[str, os.PathLike]) -> 'SequenceDetections':
        """Read a file written by :meth:`save`; errors name the file and field."""
        path = os.fspath(path)
        if not os.path.isfile(path):
            raise FileNotFoundError(f'detections file {path} does not exist')
        try:
            data = np.load(path, allow_pickle=False)
            n = int(data['num_frames'])
            frame_idx = data['frame_idx']
            if frame_idx.size and (frame_idx.min() < 0 or frame_idx.max() >= n):
                raise ValueError(f'frame_idx outside [0, {n})')
            order = np.argsort(frame_idx, kind='stable')
            bounds = np.searchsorted(frame_idx[order], np.arange(n + 1))
            frames = []
            for f in range(n):
                sel = order[bounds[f]:bounds[f + 1]]
                frames.append(FrameDetections(data['bbox_3d'][sel], data['score'][sel],
                                              data['label'][sel], field=f'frame {f}'))
            return cls(str(data['sequence_name']), frames, json.loads(str(data['metainfo'])))
        except KeyError as err:
            raise ValueError(f'detections file {path}: missing field {err}') from None
        except ValueError as err:
            raise ValueError(f'detections file {path}: {err}') from None
        except (zipfile.BadZipFile, EOFError, OSError, IndexError) as err:
            raise ValueError(f'detections file {path}: unreadable or inconsistent (truncated, not '
                             f'an .npz, or offsets beyond the arrays): {err!r}') from err
