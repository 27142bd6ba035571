import numpy as np
import pytest
from mmdet3d.registry import DATASETS
from mmdet3d.structures import LiDARInstance3DBoxes

PIPELINE = [
    dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=5, use_dim=4),
    dict(type='LoadAnnotations3D', with_bbox_3d=True, with_label_3d=True),
    dict(type='Pack3DDetInputs', keys=['points', 'gt_bboxes_3d', 'gt_labels_3d'],
         meta_keys=('sequence_name', 'frame_idx', 'timestamp', 'ego2global', 'lidar_path')),
]


def build(root, **kwargs):
    return DATASETS.build(dict(type='SequenceFrameDataset', data_root=str(root),
                               pipeline=PIPELINE, **kwargs))


def test_samples_through_registry(tiny_sequence):
    root, seq = tiny_sequence
    ds = build(root)
    assert len(ds) == 5
    sample = ds[3]
    pts = sample['inputs']['points']
    np.testing.assert_allclose(pts.numpy(), seq.load_points(3)[:, :4])
    gt = sample['data_samples'].gt_instances_3d
    assert isinstance(gt.bboxes_3d, LiDARInstance3DBoxes)
    np.testing.assert_allclose(gt.bboxes_3d.tensor.numpy(), seq.frames[3].gt.bboxes_3d,
                               rtol=1e-5, atol=1e-5)
    assert gt.labels_3d.tolist() == [0]
    meta = sample['data_samples'].metainfo
    assert meta['sequence_name'] == 'tiny' and meta['frame_idx'] == 3
    assert meta['timestamp'] == pytest.approx(0.3)


def test_class_selection_drops_other_classes(tiny_sequence):
    root, _ = tiny_sequence
    ds = build(root, metainfo=dict(classes=['Pedestrian']), filter_empty_gt=False)
    gt = ds[0]['data_samples'].gt_instances_3d
    assert len(gt.bboxes_3d) == 0 and gt.labels_3d.numel() == 0


def test_test_mode_without_gt(tmp_path):
    from ctrl_plugin.sequences import FrameData, write_sequence
    from tests.conftest import make_frames
    frames = [FrameData(f.timestamp, f.ego2world, f.points, None) for f in make_frames(3)]
    write_sequence(tmp_path, 'unlabelled', frames, {})
    ds = DATASETS.build(dict(type='SequenceFrameDataset', data_root=str(tmp_path),
                             test_mode=True, pipeline=[
                                 dict(type='LoadPointsFromFile', coord_type='LIDAR',
                                      load_dim=5, use_dim=4),
                                 dict(type='Pack3DDetInputs', keys=['points'],
                                      meta_keys=('sequence_name', 'frame_idx'))]))
    assert len(ds) == 3 and ds[2]['data_samples'].metainfo['frame_idx'] == 2


def test_missing_root_is_clear(tmp_path):
    with pytest.raises(FileNotFoundError, match='does not exist'):
        build(tmp_path / 'nope')
