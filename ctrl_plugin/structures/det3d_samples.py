"""Per-frame ``Det3DDataSample`` views of a :class:`~ctrl_plugin.structures.TrackSet`.

mmdet3d metrics and visualisers read one ``Det3DDataSample`` per frame with
``pred_instances_3d`` = ``bboxes_3d`` (:class:`LiDARInstance3DBoxes`, the frame's **ego**
frame, ``(x, y, z_bottom, l, w, h, yaw)``, metres / radians), ``scores_3d``, ``labels_3d``.
Track boxes are stored in the world frame; each frame's ``ego2world`` pose (from its
:class:`~ctrl_plugin.structures.Sequence`) takes them back to the ego frame. Track ids ride
along as ``pred_instances_3d.track_ids`` (numpy str array) and the source of each box
(:class:`~ctrl_plugin.structures.TrackSource`) as ``pred_instances_3d.source``.
"""
from typing import List

import numpy as np
import torch
from mmdet3d.structures import Det3DDataSample, LiDARInstance3DBoxes
from mmengine.structures import InstanceData

from ..geometry import world_to_ego_boxes
from .track import TrackSet


def trackset_to_det3d_samples(trackset: TrackSet, ego2world: np.ndarray) -> List[Det3DDataSample]:
    """One ``Det3DDataSample`` per frame of the sequence (``N = len(ego2world)``).

    Args:
        trackset: tracks of one sequence, boxes in the world frame.
        ego2world: ``(N, 4, 4)`` ego → world pose of every frame (``Sequence.poses``).

    Returns:
        ``N`` samples; metainfo ``sequence_name``, ``frame_idx``, ``ego2global``. A frame
        without boxes has empty ``pred_instances_3d`` (zero-length tensors).

    Raises:
        ValueError: when a track has a frame index outside ``[0, N)``.
    """
    poses = np.asarray(ego2world, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        raise ValueError(f'trackset_to_det3d_samples: ego2world must be (N, 4, 4), got '
                         f'{poses.shape}')
    frames = trackset.by_frame()
    bad = [f for f in frames if not 0 <= f < len(poses)]
    if bad:
        raise ValueError(f'trackset {trackset.sequence_name!r}: frame index {bad[0]} outside '
                         f'the {len(poses)} poses given')
    samples = []
    for f, pose in enumerate(poses):
        rows = frames.get(f)
        inst = InstanceData()
        if rows is None:
            boxes = np.zeros((0, 7))
            scores, labels = np.zeros(0), np.zeros(0, np.int64)
            ids, source = np.zeros(0, dtype=str), np.zeros(0, np.int8)
        else:
            boxes = world_to_ego_boxes(rows.boxes_world, pose)
            scores, labels, ids, source = rows.scores, rows.labels, rows.track_ids, rows.source
        inst.bboxes_3d = LiDARInstance3DBoxes(torch.as_tensor(boxes, dtype=torch.float32),
                                              box_dim=7, origin=(0.5, 0.5, 0.0))
        inst.scores_3d = torch.as_tensor(scores, dtype=torch.float32)
        inst.labels_3d = torch.as_tensor(labels, dtype=torch.int64)
        inst.track_ids = np.asarray(ids)
        inst.source = np.asarray(source)
        sample = Det3DDataSample(metainfo=dict(sequence_name=trackset.sequence_name,
                                               frame_idx=f, ego2global=pose))
        sample.pred_instances_3d = inst
        samples.append(sample)
    return samples
