import numpy as np
import pytest

from ctrl_plugin.geometry import yaw_pose
from ctrl_plugin.structures import FrameRecord, GTInstances, Sequence


def frames(n=3, stamps=None, pose=None):
    stamps = stamps if stamps is not None else [0.1 * i for i in range(n)]
    return [FrameRecord(i, stamps[i], yaw_pose(i, 0, 0, 0) if pose is None else pose,
                        f'points/{i:06d}.bin') for i in range(n)]


def test_valid_sequence_properties():
    seq = Sequence('s', frames())
    assert len(seq) == 3 and seq.poses.shape == (3, 4, 4)
    np.testing.assert_allclose(seq.timestamps, [0.0, 0.1, 0.2])
    assert seq.classes == ('Car', 'Pedestrian', 'Cyclist')


def test_unsorted_timestamps_raise():
    with pytest.raises(ValueError, match=r'timestamp.*strictly increasing'):
        Sequence('s', frames(stamps=[0.0, 0.2, 0.1]))


def test_non_invertible_pose_names_frame():
    with pytest.raises(ValueError, match=r'frames\[0\]\.ego2world'):
        Sequence('s', frames(pose=np.zeros((4, 4))))


def test_frame_index_must_be_position():
    fr = frames()
    fr[1].frame_idx = 5
    with pytest.raises(ValueError, match=r'frames\[1\]\.frame_idx'):
        Sequence('s', fr)


def test_gt_instances_validation_and_difficulty():
    gt = GTInstances([[0, 0, 0, 4, 2, 1.5, 0], [5, 5, 0, 1, 1, 1, 0]], [0, 1], [3, 'x'],
                     [100, 3])
    assert gt.track_ids.tolist() == ['3', 'x']
    assert gt.difficulty.tolist() == [1, 2]
    # an annotated LEVEL_2 stays LEVEL_2 even with many points; unknown counts stay LEVEL_1
    gt2 = GTInstances([[0, 0, 0, 4, 2, 1.5, 0]] * 2, [0, 0], ['a', 'b'], [100, -1], [2, 1])
    assert gt2.difficulty.tolist() == [2, 1]
    with pytest.raises(ValueError, match=r'instances\.bbox_3d: row 0 has NaN'):
        GTInstances([[np.nan, 0, 0, 4, 2, 1.5, 0]], [0], ['a'])
    with pytest.raises(ValueError, match='bbox_label_3d'):
        GTInstances([[0, 0, 0, 4, 2, 1.5, 0]], [0, 1], ['a'])
    assert len(GTInstances.empty()) == 0
