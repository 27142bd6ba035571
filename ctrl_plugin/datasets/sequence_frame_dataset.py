"""mmdet3d dataset over sequences stored in the project's format (every frame one sample).

This is how a base detector (any mmdet3d LiDAR model) trains and predicts on our sequences —
synthetic, PandaSet or converted Waymo — with the usual mmdet3d pipelines
(``LoadPointsFromFile(coord_type='LIDAR', load_dim=C, use_dim=…)``, ``Pack3DDetInputs``…).
Each data info is the frame info of :mod:`ctrl_plugin.sequences.sequence_format` with the point path
made absolute, plus ``sequence_name`` and ``frame_idx`` so predictions can be grouped back into
sequences (add them to ``Pack3DDetInputs.meta_keys`` to see them in ``Det3DDataSample``).
"""
import os
from typing import List, Optional
from typing import Sequence as Seq

import numpy as np
from mmdet3d.datasets import Det3DDataset
from mmdet3d.registry import DATASETS
from mmdet3d.structures import LiDARInstance3DBoxes
from mmengine.registry import DefaultScope

from ..sequences.neighbour_frames import NeighbourFrame, neighbour_indices
from ..sequences.sequence_format import list_sequences, read_sequence
from ..structures import DEFAULT_CLASSES


@DATASETS.register_module()
class SequenceFrameDataset(Det3DDataset):
    """Frames of the sequences under ``data_root`` as mmdet3d 3D-detection samples.

    Args:
        data_root: directory of sequence directories (each with ``sequence.pkl``).
        sequences: names to use (default: every sequence under ``data_root``, sorted).
        pipeline: mmdet3d transforms.
        metainfo: ``dict(classes=…)`` to select/reorder classes (default Car, Pedestrian,
            Cyclist); labels of other classes become -1 and are dropped.
        test_mode: no GT is required (unlabelled frames are fine).
        filter_empty_gt: in training, skip frames without GT of the selected classes.
        neighbour_offsets: frame offsets of past/future frames to attach to each sample as
            ``neighbour_frames`` (:class:`~ctrl_plugin.sequences.neighbour_frames.NeighbourFrame`
            dicts, frames outside the sequence skipped) for ``LoadNeighbourFrames``; None:
            none (single-frame input).
        frame_interval: use every ``frame_interval``-th frame of each sequence as a sample
            (mmdet3d Waymo's ``load_interval``; neighbour frames still come from all frames).
        **kwargs: passed to :class:`mmdet3d.datasets.Det3DDataset` (``modality``,
            ``box_type_3d``, ``load_eval_anns``, ``backend_args``…).

    Boxes: ``gt_bboxes_3d`` are :class:`LiDARInstance3DBoxes` (bottom-z, ego frame).
    """

    METAINFO = dict(classes=DEFAULT_CLASSES)

    def __init__(self, *, data_root: str, sequences: Optional[Seq[str]] = None,
                 pipeline: Optional[list] = None, metainfo: Optional[dict] = None,
                 test_mode: bool = False, filter_empty_gt: bool = True,
                 neighbour_offsets: Optional[Seq[int]] = None, frame_interval: int = 1,
                 **kwargs) -> None:
        if int(frame_interval) < 1:
            raise ValueError(f'SequenceFrameDataset: frame_interval must be >= 1, got '
                             f'{frame_interval}')
        self.frame_interval = int(frame_interval)
        self.sequence_names = list(sequences) if sequences is not None else None
        self.neighbour_offsets = None if neighbour_offsets is None else [
            int(o) for o in neighbour_offsets]
        kwargs.setdefault('data_prefix', dict(pts=''))
        kwargs.setdefault('modality', dict(use_lidar=True, use_camera=False))
        if not os.path.isdir(data_root):
            raise FileNotFoundError(f'SequenceFrameDataset: data_root {data_root} does not '
                                    'exist (convert data with '
                                    'tools/dataset_converters/convert_sequences.py)')
        # Outside a Runner there may be no default scope; the pipeline's mmdet3d transforms
        # then resolve in the mmdet3d scope instead of failing in mmengine's root registry.
        scope = None if DefaultScope.get_current_instance() else 'mmdet3d'
        with DefaultScope.overwrite_default_scope(scope):
            super().__init__(data_root=data_root, ann_file='', metainfo=metainfo,
                             pipeline=pipeline or [], test_mode=test_mode,
                             filter_empty_gt=filter_empty_gt, **kwargs)

    def load_data_list(self) -> List[dict]:
        """Read every selected sequence's frame infos (absolute point paths)."""
        names = self.sequence_names
        if names is None:
            names = list_sequences(self.data_root)
        data_list = []
        for name in names:
            seq = read_sequence(os.path.join(self.data_root, name))
            for i, frame in enumerate(seq.frames):
                if i % self.frame_interval:
                    continue
                info = dict(sample_idx=len(data_list), source_sample_idx=frame.sample_idx,
                            sequence_name=seq.name, frame_idx=frame.frame_idx,
                            timestamp=frame.timestamp, ego2global=frame.ego2world,
                            lidar_points=dict(lidar_path=os.path.abspath(seq.point_path(i)),
                                              num_pts_feats=frame.num_pts_feats))
                if self.neighbour_offsets is not None:
                    info['neighbour_frames'] = [dict(NeighbourFrame(
                        j - i, os.path.abspath(seq.point_path(j)), seq.frames[j].num_pts_feats,
                        seq.frames[j].timestamp, seq.frames[j].ego2world)._asdict())
                        for j in neighbour_indices(i, len(seq), self.neighbour_offsets)]
                if frame.gt is not None:
                    instances = frame.gt.to_info()
                    # file class index → this dataset's METAINFO index, by name
                    for inst, label in zip(instances, seq.gt_labels(i)):
                        inst['bbox_label_3d'] = int(label)
                    info['instances'] = instances
                elif not self.test_mode:
                    info['instances'] = []
                data_list.append(self.parse_data_info(info))
        return data_list

    def parse_ann_info(self, info: dict) -> dict:
        """GT of one frame: ``gt_bboxes_3d`` (LiDARInstance3DBoxes), ``gt_labels_3d`` (int64).

        Boxes of classes outside ``metainfo['classes']`` are removed; a frame without boxes
        gives empty arrays.
        """
        ann = super().parse_ann_info(info) if info.get('instances') else None
        if ann is None:
            ann = dict(gt_bboxes_3d=np.zeros((0, 7), dtype=np.float32),
                       gt_labels_3d=np.zeros(0, dtype=np.int64))
        keep = ann['gt_labels_3d'] >= 0
        for key in ('gt_bboxes_3d', 'gt_labels_3d', 'track_id', 'num_lidar_pts',
                    'difficulty'):
            if key in ann:
                ann[key] = ann[key][keep]
        ann['gt_bboxes_3d'] = LiDARInstance3DBoxes(
            np.asarray(ann['gt_bboxes_3d'], dtype=np.float32).reshape(-1, 7), box_dim=7,
            origin=(0.5, 0.5, 0.0))
        ann['gt_labels_3d'] = np.asarray(ann['gt_labels_3d'], dtype=np.int64)
        return ann
