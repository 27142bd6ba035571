"""Ground-truth instances of one frame.

Shape shorthand: N = number of boxes in the frame.
"""
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ._checks import as_array, check_boxes, check_length

#: Waymo's difficulty rule: a box with at most this many LiDAR points is LEVEL_2.
LEVEL_2_MAX_POINTS = 5


def difficulty_from_points(num_lidar_pts: np.ndarray,
                           annotated: Optional[np.ndarray] = None) -> np.ndarray:
    """Waymo difficulty per box: 2 (LEVEL_2) if ``0 ≤ points ≤ 5`` or annotated 2, else 1.

    Args:
        num_lidar_pts: ``(N,)`` points per box; ``-1`` (unknown) does not raise the level.
        annotated: optional ``(N,)`` annotated levels (1 or 2), kept where higher.

    Boxes with 0 points get level 2 here; the evaluation drops them altogether.
    """
    num = np.asarray(num_lidar_pts, dtype=np.int64)
    level = np.where((num >= 0) & (num <= LEVEL_2_MAX_POINTS), 2, 1).astype(np.int64)
    if annotated is not None:
        level = np.maximum(level, np.asarray(annotated, dtype=np.int64))
    return level


@dataclass
class GTInstances:
    """Annotated boxes of one frame, in that frame's **ego** frame.

    Attributes:
        bboxes_3d: ``(N, 7)`` float64 LiDAR boxes ``(x, y, z_bottom, l, w, h, yaw)``, metres /
            radians; finite, positive sizes.
        labels: ``(N,)`` int64 class index into the sequence's ``metainfo['classes']``.
        track_ids: ``(N,)`` str, the object's identity across frames (ints are stored as str).
        num_lidar_pts: ``(N,)`` int64 LiDAR points inside each box (``-1`` if unknown).
        difficulty: ``(N,)`` int64 Waymo level (1 or 2): 2 where ``num_lidar_pts ≤ 5`` or where
            an annotated level 2 is given (see :func:`difficulty_from_points`).
    """

    bboxes_3d: np.ndarray
    labels: np.ndarray
    track_ids: np.ndarray
    num_lidar_pts: Optional[np.ndarray] = None
    difficulty: Optional[np.ndarray] = None
    field: str = 'instances'

    def __post_init__(self) -> None:
        f = self.field
        self.bboxes_3d = check_boxes(self.bboxes_3d, f'{f}.bbox_3d')
        n = self.bboxes_3d.shape[0]
        self.labels = check_length(as_array(self.labels, np.int64, f'{f}.bbox_label_3d', 1)
                                   if n else np.zeros(0, np.int64), n, f'{f}.bbox_label_3d')
        ids = np.asarray([str(t) for t in np.asarray(self.track_ids).reshape(-1)], dtype=str)
        self.track_ids = check_length(ids if n else np.zeros(0, dtype='<U1'), n,
                                      f'{f}.track_id')
        if self.num_lidar_pts is None:
            self.num_lidar_pts = np.full(n, -1, dtype=np.int64)
        self.num_lidar_pts = check_length(
            as_array(self.num_lidar_pts, np.int64, f'{f}.num_lidar_pts', 1)
            if n else np.zeros(0, np.int64), n, f'{f}.num_lidar_pts')
        annotated = None
        if self.difficulty is not None:
            annotated = check_length(as_array(self.difficulty, np.int64, f'{f}.difficulty', 1)
                                     if n else np.zeros(0, np.int64), n, f'{f}.difficulty')
        self.difficulty = difficulty_from_points(self.num_lidar_pts, annotated)
        if (self.labels < 0).any():
            raise ValueError(f'{f}.bbox_label_3d: negative class index')

    def __len__(self) -> int:
        return int(self.bboxes_3d.shape[0])

    @classmethod
    def empty(cls) -> 'GTInstances':
        """A frame without annotated boxes."""
        return cls(np.zeros((0, 7)), np.zeros(0, np.int64), np.zeros(0, dtype=str))

    def to_info(self) -> list:
        """mmdet3d v2 ``instances`` list (one dict per box, plain Python values)."""
        return [dict(bbox_3d=[float(v) for v in self.bboxes_3d[i]],
                     bbox_label_3d=int(self.labels[i]), track_id=str(self.track_ids[i]),
                     num_lidar_pts=int(self.num_lidar_pts[i]),
                     difficulty=int(self.difficulty[i])) for i in range(len(self))]

    @classmethod
    def from_info(cls, instances: list, field: str = 'instances') -> 'GTInstances':
        """Build from an mmdet3d v2 ``instances`` list; ``track_id`` and ``difficulty`` optional.

        A missing ``track_id`` becomes ``'<field>#<i>'`` (unique within the frame only).
        """
        if not instances:
            return cls.empty()
        for key in ('bbox_3d', 'bbox_label_3d'):
            for i, inst in enumerate(instances):
                if key not in inst:
                    raise ValueError(f'{field}[{i}]: missing key {key!r}')
        boxes = [inst['bbox_3d'] for inst in instances]
        labels = [inst['bbox_label_3d'] for inst in instances]
        ids = [inst.get('track_id', f'{field}#{i}') for i, inst in enumerate(instances)]
        num = [inst.get('num_lidar_pts', -1) for inst in instances]
        diff = None
        if all('difficulty' in inst for inst in instances):
            diff = [inst['difficulty'] for inst in instances]
        return cls(boxes, labels, ids, num, diff, field=field)
