import numpy as np
import pytest
from mmdet3d.structures import Det3DDataSample, LiDARInstance3DBoxes

from ctrl_plugin.geometry.transforms import yaw_pose
from ctrl_plugin.structures import Track, TrackSet, trackset_to_det3d_samples


def test_tracks_become_per_frame_samples_in_the_ego_frame():
    poses = np.stack([yaw_pose(x=10.0 * f, yaw=0.5 * f) for f in range(4)])
    box_ego = np.array([5.0, 1.0, -1.0, 4.5, 1.9, 1.6, 0.2])
    # a box fixed in each frame's ego frame, written in the world frame
    world = []
    for pose in poses:
        c = pose @ np.r_[box_ego[:3], 1.0]
        world.append(np.r_[c[:3], box_ego[3:6], box_ego[6] + np.arctan2(pose[1, 0], pose[0, 0])])
    ts = TrackSet('seq', [Track('a', 0, [0, 1, 3], np.array(world)[[0, 1, 3]], [0.9, 0.8, 0.7]),
                          Track('b', 2, [1], np.array(world)[[1]], [0.4])], num_frames=4)
    samples = trackset_to_det3d_samples(ts, poses)
    assert len(samples) == 4 and all(isinstance(s, Det3DDataSample) for s in samples)
    assert [s.frame_idx for s in samples] == [0, 1, 2, 3]
    inst = samples[1].pred_instances_3d
    assert isinstance(inst.bboxes_3d, LiDARInstance3DBoxes)
    np.testing.assert_allclose(inst.bboxes_3d.tensor.numpy(), np.stack([box_ego] * 2),
                               atol=1e-4)
    assert sorted(inst.track_ids.tolist()) == ['a', 'b']
    assert sorted(inst.labels_3d.tolist()) == [0, 2]
    assert len(samples[2].pred_instances_3d) == 0
    assert samples[2].pred_instances_3d.bboxes_3d.tensor.shape == (0, 7)
    np.testing.assert_allclose(samples[3].pred_instances_3d.scores_3d.numpy(), [0.7])
    assert samples[0].sequence_name == 'seq'


def test_frames_outside_the_poses_are_a_clear_error():
    ts = TrackSet('seq', [Track('a', 0, [5], np.array([[0, 0, 0, 4, 2, 1.5, 0.0]]), [0.5])])
    with pytest.raises(ValueError, match='frame index 5'):
        trackset_to_det3d_samples(ts, np.stack([np.eye(4)] * 3))
    with pytest.raises(ValueError, match=r'\(N, 4, 4\)'):
        trackset_to_det3d_samples(ts, np.eye(4))


def test_samples_feed_an_mmdet3d_metric_with_the_trackset_numbers(tiny_sequence):
    """The per-frame samples through mmengine's Evaluator + WaymoStyleMetric give the same
    AP/APH as scoring the TrackSet directly."""
    from mmengine.evaluator import Evaluator
    from mmengine.registry import DefaultScope

    from ctrl_plugin.evaluation.functional import evaluate_all, gt_eval_set, trackset_eval_set
    from ctrl_plugin.geometry import ego_to_world_boxes
    _, seq = tiny_sequence
    world = np.concatenate([ego_to_world_boxes(f.gt.bboxes_3d, f.ego2world) for f in seq.frames])
    world[:, 0] += np.linspace(0, 1.5, len(world))  # IoU falls below 0.7 in the last frames
    ts = TrackSet(seq.name, [Track('a', 0, np.arange(len(world)), world,
                                   np.linspace(0.9, 0.5, len(world)))], len(seq))
    samples = trackset_to_det3d_samples(ts, seq.poses)
    for sample, frame in zip(samples, seq.frames):
        sample.eval_ann_info = dict(gt_bboxes_3d=frame.gt.bboxes_3d, gt_labels_3d=frame.gt.labels,
                                    num_lidar_pts=frame.gt.num_lidar_pts)
    with DefaultScope.overwrite_default_scope('mmdet3d'):
        evaluator = Evaluator(dict(type="WaymoStyleMetric", with_mot=True))
        evaluator.process(samples)
        via_samples = evaluator.evaluate(len(samples))
    direct = evaluate_all(gt_eval_set([seq]), trackset_eval_set([seq], [ts]),
                          with_mot=True).flat()
    for key in ('Car/L1_3D_AP', 'Car/L2_3D_APH', 'Car/L1_BEV_AP', 'Car/MOTA'):
        assert via_samples[f'ctrl/{key}'] == pytest.approx(direct[key], abs=1e-6)
    assert 0.0 < direct['Car/L1_3D_AP'] < 1.0
