"""Convert real mmdet3d predictions into the detections format (per-sequence files).

Input: the per-sample results of an mmdet3d test run — a list of dicts (or ``Det3DDataSample``
objects), e.g. the pickle written by mmengine's ``DumpResults`` metric
(``test_evaluator = dict(type='DumpResults', out_file_path='results.pkl')``) — each with
``pred_instances_3d`` holding ``bboxes_3d`` (``LiDARInstance3DBoxes`` or an ``(M, ≥7)``
tensor/array, bottom-z, ego frame), ``scores_3d`` and ``labels_3d``.

Each result is assigned to a frame of the given sequences by, in order: its metainfo
``sequence_name`` + ``frame_idx`` (what :class:`~ctrl_plugin.datasets.SequenceFrameDataset`
provides), its ``lidar_path`` (matched against the sequences' point files), or its
``sample_idx`` (matched against the frames' source ``sample_idx``, e.g. Waymo's). Frames
without a result get no detections; a result that matches no frame raises ``ValueError``.
"""
import os
from typing import Dict, List, Tuple, Union
from typing import Sequence as Seq

import mmengine
import numpy as np

from ..structures import FrameDetections, Sequence, SequenceDetections
from ..utils.arrays import to_numpy


def _get(obj, key, default=None):
    if isinstance(obj, dict):
        return obj.get(key, default)
    if hasattr(obj, 'metainfo') and key in obj.metainfo:
        return obj.metainfo[key]
    return getattr(obj, key, default)




def detections_from_results(results: Union[str, List], sequences: Seq[Sequence]
                            ) -> List[SequenceDetections]:
    """Group mmdet3d results into one :class:`SequenceDetections` per sequence."""
    if isinstance(results, (str, os.PathLike)):
        path = os.fspath(results)
        if not os.path.isfile(path):
            raise FileNotFoundError(f'results file {path} does not exist')
        results = mmengine.load(path)
    by_name: Dict[Tuple[str, int], Tuple[int, int]] = {}
    by_path: Dict[str, Tuple[int, int]] = {}
    by_sample: Dict[str, Tuple[int, int]] = {}
    for s, seq in enumerate(sequences):
        for f, frame in enumerate(seq.frames):
            by_name[(seq.name, f)] = (s, f)
            by_path[os.path.abspath(seq.point_path(f))] = (s, f)
            if frame.sample_idx is not None:
                by_sample[str(frame.sample_idx)] = (s, f)
    per_frame: Dict[Tuple[int, int], FrameDetections] = {}
    for i, res in enumerate(results):
        key = None
        name, fidx = _get(res, 'sequence_name'), _get(res, 'frame_idx')
        if name is not None and fidx is not None:
            key = by_name.get((str(name), int(fidx)))
        if key is None and _get(res, 'lidar_path'):
            key = by_path.get(os.path.abspath(_get(res, 'lidar_path')))
        if key is None and _get(res, 'sample_idx') is not None:
            key = by_sample.get(str(_get(res, 'sample_idx')))
        if key is None:
            raise ValueError(f'results[{i}]: matches no frame of the given sequences '
                             '(needs sequence_name + frame_idx, lidar_path or sample_idx)')
        pred = _get(res, 'pred_instances_3d')
        if pred is None:
            raise ValueError(f'results[{i}]: no pred_instances_3d')
        boxes = to_numpy(_get(pred, 'bboxes_3d'))
        boxes = boxes.reshape(len(boxes), -1)[:, :7] if len(boxes) else np.zeros((0, 7))
        per_frame[key] = FrameDetections(boxes, to_numpy(_get(pred, 'scores_3d')),
                                         to_numpy(_get(pred, 'labels_3d')),
                                         field=f'results[{i}].pred_instances_3d')
    out = []
    for s, seq in enumerate(sequences):
        frames = [per_frame.get((s, f), FrameDetections.empty()) for f in range(len(seq))]
        out.append(SequenceDetections(seq.name, frames, dict(detector='mmdet3d results'),
                                      timestamps=seq.timestamps))
    return out
