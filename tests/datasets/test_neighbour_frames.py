"""Past + future frames for the offline detector: SequenceFrameDataset(neighbour_offsets=…) and
LoadNeighbourFrames, through the registry (pose round-trip, time signs, dropout, sequence ends)."""
import numpy as np
import pytest
from mmdet3d.registry import DATASETS, TRANSFORMS

from ctrl_plugin.geometry import yaw_pose
from ctrl_plugin.geometry.transforms import invert_pose
from ctrl_plugin.sequences import write_sequence
from ctrl_plugin.sequences.neighbour_frames import frame_dropout, neighbour_indices
from ctrl_plugin.sequences.sequence_format import FrameData

WORLD = np.random.default_rng(0).uniform(-20, 20, (30, 3))  # static world points


@pytest.fixture
def static_world(tmp_path):
    """20 frames at 10 Hz of a turning, moving ego seeing the same static world points; the
    5th column holds the frame index."""
    frames = []
    for i in range(20):
        pose = yaw_pose(1.5 * i, 0.3 * i, 0.02 * i, 0.07 * i)
        ego = (invert_pose(pose) @ np.c_[WORLD, np.ones(len(WORLD))].T).T[:, :3]
        pts = np.c_[ego, np.full(len(ego), 0.5), np.full(len(ego), float(i))].astype(np.float32)
        frames.append(FrameData(100.0 + 0.1 * i, pose, pts, None, i))
    write_sequence(tmp_path / 'seqs', 'static', frames,
                   dict(point_columns=['x', 'y', 'z', 'intensity', 'frame']))
    return tmp_path / 'seqs'


def pipeline(**kw):
    return [dict(type='LoadPointsFromFile', coord_type='LIDAR', load_dim=5, use_dim=5),
            dict(type='LoadNeighbourFrames', load_dim=5, use_dim=5, **kw)]


def build(root, **kw):
    kw.setdefault('neighbour_offsets', [-8, -6, -4, -2, 2, 4, 6, 8])
    return DATASETS.build(dict(type='SequenceFrameDataset', data_root=str(root),
                               test_mode=True, pipeline=[], **kw))


def run(ds, i, **kw):
    info = ds.get_data_info(i)
    for t in pipeline(**kw):
        info = TRANSFORMS.build(t)(info)
    return info


def test_neighbours_land_on_the_key_frame_and_carry_signed_time(static_world):
    ds = build(static_world)
    out = run(ds, 10, dropout_prob=0.0)
    pts = out['points'].tensor.numpy()
    assert pts.shape == (9 * len(WORLD), 6) and out['num_neighbour_frames'] == 8
    assert out['points'].attribute_dims['time'] == 5
    key = pts[pts[:, 4] == 10]
    for f in (2, 4, 6, 8, 12, 14, 16, 18):
        part = pts[pts[:, 4] == f]
        np.testing.assert_allclose(part[:, :3], key[:, :3], atol=2e-4)  # pose round trip
        np.testing.assert_allclose(part[:, 5], (f - 10) * 0.1, atol=1e-5)  # seconds, signed
    assert np.all(key[:, 5] == 0) and np.all(pts[pts[:, 4] < 10, 5] < 0)
    assert np.all(pts[pts[:, 4] > 10, 5] > 0)


def test_sequence_ends_skip_missing_neighbours(static_world):
    ds = build(static_world)
    assert [n['offset'] for n in ds.get_data_info(0)['neighbour_frames']] == [2, 4, 6, 8]
    assert [n['offset'] for n in ds.get_data_info(19)['neighbour_frames']] == [-8, -6, -4, -2]
    out = run(ds, 19, dropout_prob=0.0)
    assert sorted(set(out['points'].tensor.numpy()[:, 4].astype(int))) == [11, 13, 15, 17, 19]
    assert neighbour_indices(1, 3, (-2, 2)) == []
    assert 'neighbour_frames' not in DATASETS.build(dict(
        type='SequenceFrameDataset', data_root=str(static_world), test_mode=True,
        pipeline=[])).get_data_info(0)


def test_frame_dropout_keeps_the_key_frame(static_world):
    ds = build(static_world)
    out = run(ds, 10, dropout_prob=1.0, seed=3)  # always drop: half of the 8 neighbours
    frames = set(out['points'].tensor.numpy()[:, 4].astype(int))
    assert 10 in frames and len(frames) == 5 and out['num_neighbour_frames'] == 4
    rng = np.random.default_rng(0)
    draws = [frame_dropout(8, rng, 0.2, 0.5).sum() for _ in range(2000)]
    assert set(draws) == {4, 8} and abs(np.mean(np.array(draws) == 4) - 0.2) < 0.03
    assert frame_dropout(8, rng, 0.0).all()  # test pipelines: no dropout


def test_bad_settings_and_inputs_are_named(static_world):
    with pytest.raises(ValueError, match='use_dim'):
        TRANSFORMS.build(dict(type='LoadNeighbourFrames', load_dim=4, use_dim=5))
    with pytest.raises(ValueError, match='dropout_prob'):
        TRANSFORMS.build(dict(type='LoadNeighbourFrames', dropout_prob=1.5))
    ds = DATASETS.build(dict(type='SequenceFrameDataset', data_root=str(static_world),
                             test_mode=True, pipeline=[]))
    info = TRANSFORMS.build(pipeline()[0])(ds.get_data_info(0))
    with pytest.raises(KeyError, match='neighbour_frames'):
        TRANSFORMS.build(pipeline()[1])(info)


def test_frame_interval_samples_key_frames_but_keeps_every_neighbour(static_world):
    ds = build(static_world, frame_interval=4)
    frames = [ds.get_data_info(i)['frame_idx'] for i in range(len(ds))]
    assert frames == list(range(0, len(build(static_world)), 4))
    out = run(ds, 1, dropout_prob=0.0)  # key frame 4: neighbours 2 (skipped: -6, -8) … 12
    assert sorted(set(out['points'].tensor.numpy()[:, 4].tolist())) == [0, 2, 4, 6, 8, 10, 12]
    alone = run(build(static_world, neighbour_offsets=[]), 4, dropout_prob=0.0)
    assert out['num_neighbour_frames'] == 6 and alone['num_neighbour_frames'] == 0
    assert np.all(alone['points'].tensor.numpy()[:, 5] == 0)  # 1 frame: time channel 0
    with pytest.raises(ValueError, match='frame_interval'):
        build(static_world, frame_interval=0)
