"""Waymo infos in mmdet3d's v2 layout, written here in that exact format."""
import mmengine
import numpy as np
import pytest

from ctrl_plugin.geometry import yaw_pose
from ctrl_plugin.sequences import read_waymo_infos, write_sequence_index


def write_waymo(tmp_path, contexts=('ctx_a', 'ctx_b'), frames=3, shuffle=True):
    velodyne = tmp_path / 'training' / 'velodyne'
    velodyne.mkdir(parents=True)
    data_list = []
    rng = np.random.default_rng(0)
    for file_idx, ctx in enumerate(contexts):
        for frame_idx in range(frames):
            sample_idx = int(f'1{file_idx:03d}{frame_idx:03d}')
            pts = rng.normal(size=(64, 6)).astype(np.float32)
            pts.tofile(velodyne / f'{sample_idx}.bin')
            data_list.append(dict(
                sample_idx=sample_idx, context_name=ctx,
                timestamp=1_550_000_000_000_000 + 100_000 * frame_idx,
                ego2global=yaw_pose(frame_idx, 0, 0, 0).astype(np.float32).tolist(),
                lidar_points=dict(lidar_path=f'{sample_idx}.bin', num_pts_feats=6),
                instances=[dict(bbox_3d=[5.0, 1.0, -1.0, 4.5, 2.0, 1.6, 0.1],
                                bbox_label_3d=0, bbox_label=0, num_lidar_pts=40,
                                group_id=1, camera_id=0, bbox=[0, 0, 0, 0],
                                track_id=f'{ctx}-obj1')]))
    if shuffle:
        data_list = data_list[::-1]
    info = dict(metainfo=dict(dataset='WaymoDataset', version='1.4', info_version='1.1',
                              categories=dict(Car=0, Pedestrian=1, Cyclist=2)),
                data_list=data_list)
    mmengine.dump(info, tmp_path / 'waymo_infos_val.pkl')
    return tmp_path / 'waymo_infos_val.pkl', velodyne


def test_groups_sorts_and_converts(tmp_path):
    info, velodyne = write_waymo(tmp_path)
    seqs = read_waymo_infos(info, velodyne)
    assert [s.name for s in seqs] == ['ctx_a', 'ctx_b']
    seq = seqs[1]
    assert [f.sample_idx for f in seq.frames] == [1001000, 1001001, 1001002]
    np.testing.assert_allclose(np.diff(seq.timestamps), 0.1, atol=1e-6)
    assert seq.classes == ('Car', 'Pedestrian', 'Cyclist')
    assert seq.load_points(0).shape == (64, 6)
    assert seq.frames[2].gt.track_ids.tolist() == ['ctx_b-obj1']
    assert seq.frames[0].gt.num_lidar_pts.tolist() == [40]
    out = write_sequence_index(seq, tmp_path / 'ours')
    np.testing.assert_array_equal(out.load_points(2), seq.load_points(2))


def test_grouping_without_context_name(tmp_path):
    info, velodyne = write_waymo(tmp_path)
    content = mmengine.load(info)
    for item in content['data_list']:
        del item['context_name']
    mmengine.dump(content, info)
    assert [s.name for s in read_waymo_infos(info, velodyne)] == ['seg1000', 'seg1001']


def test_bad_input_named(tmp_path):
    info, velodyne = write_waymo(tmp_path)
    content = mmengine.load(info)
    del content['data_list'][2]['ego2global']
    mmengine.dump(content, info)
    with pytest.raises(ValueError, match=r'waymo_infos_val.pkl: data_list\[2\]: .*ego2global'):
        read_waymo_infos(info, velodyne)
    content['data_list'][2]['ego2global'] = np.eye(4).tolist()
    content['data_list'][2]['instances'][0]['bbox_3d'][3] = float('nan')
    mmengine.dump(content, info)
    with pytest.raises(ValueError, match=r'data_list\[2\]\.instances\.bbox_3d'):
        read_waymo_infos(info, velodyne)
    with pytest.raises(FileNotFoundError, match='nope.pkl'):
        read_waymo_infos(tmp_path / 'nope.pkl', velodyne)
