import os

import numpy as np
import pytest

from ctrl_plugin.sequences import FrameData, list_sequences, read_sequence, write_sequence
from tests.conftest import make_frames


def test_round_trip(tiny_sequence):
    root, seq = tiny_sequence
    assert list_sequences(root) == ['tiny']
    back = read_sequence(root / 'tiny')
    assert len(back) == 5 and back.metainfo['point_columns'][-1] == 't'
    original = make_frames()
    for i, frame in enumerate(back.frames):
        np.testing.assert_allclose(frame.ego2world, original[i].ego2world)
        np.testing.assert_array_equal(back.load_points(i), original[i].points)
        np.testing.assert_allclose(frame.gt.bboxes_3d, original[i].gt.bboxes_3d)
        assert frame.gt.track_ids.tolist() == ['car_a'] and frame.sample_idx == 1000 + i
    info_keys = set(__import__('mmengine').load(root / 'tiny' / 'sequence.pkl')['data_list'][0])
    assert {'sample_idx', 'timestamp', 'ego2global', 'lidar_points', 'instances'} <= info_keys


def test_bad_input_keeps_existing_sequence(tiny_sequence):
    root, _ = tiny_sequence
    before = sorted(os.listdir(root / 'tiny' / 'points'))
    frames = make_frames()
    bad = frames[3]._replace(points=np.full_like(frames[3].points, np.nan))
    with pytest.raises(ValueError, match=r"'tiny': frames\[3\]\.points: contains NaN"):
        write_sequence(root, 'tiny', frames[:3] + [bad], {})
    frames = make_frames()
    frames[2], frames[3] = frames[3], frames[2]
    with pytest.raises(ValueError, match='timestamp'):
        write_sequence(root, 'tiny', frames, {})
    assert sorted(os.listdir(root / 'tiny' / 'points')) == before
    assert len(read_sequence(root / 'tiny')) == 5
    assert [d for d in os.listdir(root) if d.startswith('.')] == []  # no temp leftovers


def test_missing_point_file_named(tiny_sequence):
    root, _ = tiny_sequence
    os.remove(root / 'tiny' / 'points' / '000002.bin')
    seq = read_sequence(root / 'tiny')
    with pytest.raises(FileNotFoundError, match=r'frames\[2\]\.lidar_path.*000002\.bin'):
        seq.load_points(2)


def test_missing_info_and_bad_fields(tmp_path):
    with pytest.raises(FileNotFoundError, match='sequence.pkl'):
        read_sequence(tmp_path)
    import mmengine
    os.makedirs(tmp_path / 's')
    mmengine.dump(dict(metainfo={}, data_list=[dict(timestamp=0.0, ego2global=np.eye(4))]),
                  tmp_path / 's' / 'sequence.pkl')
    with pytest.raises(ValueError, match=r'data_list\[0\]: missing key .lidar_points'):
        read_sequence(tmp_path / 's')


def test_unlabelled_frames(tmp_path):
    frames = [FrameData(f.timestamp, f.ego2world, f.points, None) for f in make_frames(2)]
    seq = write_sequence(tmp_path, 'nolabel', frames, {})
    assert all(f.gt is None for f in seq.frames)
