"""A driving log: time-ordered LiDAR frames with poses, point files and optional GT.

Shape shorthand: F = frames in the sequence, N = points in a frame, C = point columns.

Frames: ``frame_idx`` is the 0-based position in the sequence (``0 … F-1``), ``timestamp`` in
seconds (float64, strictly increasing), ``ego2world`` a rigid ``(4, 4)`` float64 pose. Points
(float32 ``(N, C)``, ``C ≥ 4``: ``x, y, z, intensity`` then any extra columns listed in
``metainfo['point_columns']``) and GT boxes are in the frame's **ego** frame.
"""
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Union

import numpy as np

from ..geometry.transforms import check_pose
from ._checks import check_strictly_increasing
from .instances import GTInstances

#: Class names (mmdet3d Waymo order); ``labels`` index into ``metainfo['classes']``.
DEFAULT_CLASSES = ('Car', 'Pedestrian', 'Cyclist')


@dataclass
class FrameRecord:
    """One LiDAR frame of a :class:`Sequence`.

    Attributes:
        frame_idx: 0-based position in the sequence.
        timestamp: seconds (float64).
        ego2world: ``(4, 4)`` float64 rigid pose, ego → world. Stored on disk under mmdet3d's
            key ``ego2global``.
        lidar_path: point file (float32 ``.bin``, ``num_pts_feats`` columns), absolute or
            relative to the sequence directory.
        num_pts_feats: number of float32 columns ``C`` of the point file (≥ 4).
        gt: ground truth of the frame, or None for an unlabelled frame.
        sample_idx: the source dataset's id of the frame (int or str), for traceability.
        num_points: points ``N`` the writer stored in the point file (checked when the file
            is read, so a file truncated at a row boundary is caught), or None if unknown.
    """

    frame_idx: int
    timestamp: float
    ego2world: np.ndarray
    lidar_path: str
    num_pts_feats: int = 4
    gt: Optional[GTInstances] = None
    sample_idx: Union[int, str, None] = None
    num_points: Optional[int] = None


@dataclass
class Sequence:
    """A whole log, frames sorted by time; invariants are checked at construction.

    Attributes:
        name: unique sequence name (a directory name on disk).
        frames: list of :class:`FrameRecord`, ``frame_idx == position``.
        root: directory that relative ``lidar_path`` values are resolved against.
        metainfo: ``classes`` (tuple of names), ``point_columns`` (names of the C columns),
            ``source`` (e.g. ``'pandaset'``) and anything the source wants to keep.

    Raises:
        ValueError: naming ``frames[i].<field>`` when a frame index is not its position,
            timestamps are not strictly increasing or not finite, a pose is not a valid rigid
            transform, or a point file has fewer than 4 columns.
    """

    name: str
    frames: List[FrameRecord]
    root: Optional[str] = None
    metainfo: Dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.name or os.sep in self.name:
            raise ValueError(f'sequence name {self.name!r}: must be a non-empty file name')
        self.metainfo = dict(self.metainfo)
        self.metainfo.setdefault('classes', DEFAULT_CLASSES)
        self.metainfo['classes'] = tuple(self.metainfo['classes'])
        where = f'sequence {self.name!r}'
        stamps = np.empty(len(self.frames), dtype=np.float64)
        for i, frame in enumerate(self.frames):
            if frame.frame_idx != i:
                raise ValueError(f'{where}: frames[{i}].frame_idx is {frame.frame_idx}, '
                                 f'expected {i} (0-based position, frames sorted by time)')
            if not np.isfinite(frame.timestamp):
                raise ValueError(f'{where}: frames[{i}].timestamp is not finite')
            frame.ego2world = check_pose(frame.ego2world, f'{where}: frames[{i}].ego2world')
            if frame.num_pts_feats < 4:
                raise ValueError(f'{where}: frames[{i}].num_pts_feats is '
                                 f'{frame.num_pts_feats}; need x, y, z, intensity at least')
            stamps[i] = frame.timestamp
        check_strictly_increasing(stamps, f'{where}: frames[*].timestamp')

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def timestamps(self) -> np.ndarray:
        """``(F,)`` float64 seconds."""
        return np.array([f.timestamp for f in self.frames], dtype=np.float64)

    @property
    def poses(self) -> np.ndarray:
        """``(F, 4, 4)`` float64 ego → world poses."""
        return np.stack([f.ego2world for f in self.frames]) if self.frames else np.zeros(
            (0, 4, 4))

    @property
    def classes(self) -> tuple:
        """Class names that GT ``labels`` index into."""
        return self.metainfo['classes']

    def gt_labels(self, i: int, classes: tuple = DEFAULT_CLASSES) -> np.ndarray:
        """``(G,)`` int64 GT labels of frame ``i`` as indices into ``classes`` (default: the
        project's ``Car, Pedestrian, Cyclist``), mapped **by name** from this sequence's
        ``metainfo['classes']`` — a sequence listing its classes in another order gives the
        same result; ``-1`` for a class not in ``classes``; empty for an unlabelled frame.

        Raises:
            ValueError: a stored label outside this sequence's class list, naming the frame.
        """
        gt = self.frames[i].gt
        if gt is None or len(gt) == 0:
            return np.zeros(0, np.int64)
        own = list(self.classes)
        if gt.labels.max() >= len(own):
            raise ValueError(f'sequence {self.name!r}: frame {self.frames[i].frame_idx}: GT '
                             f'label {int(gt.labels.max())} outside its {len(own)} classes '
                             f'{own}')
        mapping = np.array([list(classes).index(c) if c in classes else -1 for c in own],
                           np.int64)
        return mapping[gt.labels]

    def point_path(self, i: int) -> str:
        """Absolute path of frame ``i``'s point file."""
        path = self.frames[i].lidar_path
        if os.path.isabs(path) or self.root is None:
            return path
        return os.path.join(self.root, path)

    def load_points(self, i: int) -> np.ndarray:
        """Points of frame ``i`` in its ego frame: float32 ``(N, C)``.

        Raises:
            FileNotFoundError: naming the file and ``frames[i].lidar_path``.
            ValueError: when the file size is not a multiple of ``num_pts_feats`` floats, or
                differs from the ``num_points`` recorded at write (truncated or replaced).
        """
        path = self.point_path(i)
        cols = self.frames[i].num_pts_feats
        if not os.path.isfile(path):
            raise FileNotFoundError(f'sequence {self.name!r}: frames[{i}].lidar_path: point '
                                    f'file {path} does not exist')
        raw = np.fromfile(path, dtype=np.float32)
        if raw.size % cols:
            raise ValueError(f'sequence {self.name!r}: frames[{i}].lidar_path: {path} holds '
                             f'{raw.size} floats, not a multiple of num_pts_feats={cols}')
        expected = self.frames[i].num_points
        if expected is not None and raw.size != expected * cols:
            raise ValueError(f'sequence {self.name!r}: frames[{i}].lidar_points.num_points: '
                             f'{path} holds {raw.size // cols} points, {expected} were written '
                             '(truncated or replaced file)')
        return raw.reshape(-1, cols)
