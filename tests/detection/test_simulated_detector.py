import numpy as np
import pytest
import torch

from ctrl_plugin.data import FrameData, write_sequence
from ctrl_plugin.detection import (
    ClassErrorModel,
    SimulatedDetector,
    SimulatedDetectorConfig,
    detections_from_results,
)
from ctrl_plugin.geometry import iou_3d, yaw_pose
from ctrl_plugin.structures import GTInstances, SequenceDetections


def car_sequence(tmp_path, n_frames=40, points=200, name='cars'):
    rng = np.random.default_rng(0)
    frames = []
    for i in range(n_frames):
        boxes = np.array([[10.0 + 0.5 * i, 4.0 * k - 8, 0.0, 4.5, 1.9, 1.6, 0.1] for k in range(5)])
        pts = np.c_[rng.uniform(-30, 30, (500, 2)), rng.uniform(0.5, 2.0, 500),
                    rng.uniform(0, 1, (500, 2))].astype(np.float32)
        gt = GTInstances(boxes, [0] * 5, [f'c{k}' for k in range(5)], [points] * 5)
        frames.append(FrameData(0.1 * i, yaw_pose(), pts, gt, i))
    return write_sequence(tmp_path, name, frames, {})


def test_deterministic_and_in_format(tmp_path):
    seq = car_sequence(tmp_path)
    a = SimulatedDetector(seed=3).detect_sequence(seq)
    b = SimulatedDetector(seed=3).detect_sequence(seq)
    assert len(a) == 40
    np.testing.assert_array_equal(a.frames[7].bboxes_3d, b.frames[7].bboxes_3d)
    c = SimulatedDetector(seed=4).detect_sequence(seq)
    assert not np.array_equal(a.frames[7].bboxes_3d, c.frames[7].bboxes_3d)
    a.save(tmp_path / 'd.npz')
    back = SequenceDetections.load(tmp_path / 'd.npz')
    np.testing.assert_allclose(back.frames[7].bboxes_3d, a.frames[7].bboxes_3d)
    assert back.frames[7].scores.tolist() == a.frames[7].scores.tolist()


def test_points_drive_detection_and_quality(tmp_path):
    dense = SimulatedDetector().detect_sequence(car_sequence(tmp_path, points=300, name='d'))
    sparse = SimulatedDetector().detect_sequence(car_sequence(tmp_path, points=2, name='s'))
    cfg_fp = SimulatedDetectorConfig(fp_per_frame=0.0, duplicate_prob=0.0)
    n_dense = sum(len(f) for f in SimulatedDetector(config=cfg_fp).detect_sequence(
        car_sequence(tmp_path, points=300, name='d2')).frames)
    n_sparse = sum(len(f) for f in SimulatedDetector(config=cfg_fp).detect_sequence(
        car_sequence(tmp_path, points=2, name='s2')).frames)
    assert n_dense > 0.85 * 200 and n_sparse < 0.15 * 200  # ≤ 5 points: mostly missed
    assert np.mean([f.scores.max() for f in dense.frames if len(f)]) > np.mean(
        [f.scores.max() for f in sparse.frames if len(f)] or [0.0])


def test_persistent_bias_survives_temporal_averaging(tmp_path):
    # no per-frame noise: what remains after averaging over the track is the per-track bias
    model = ClassErrorModel(sigma_centre=0.0, centre_floor=0.0, sigma_size=0.0, sigma_yaw=0.0,
                            flip_prob=0.0, drift_sigma=0.0, bias_size=0.05, bias_z=0.1,
                            blackout_prob=0.0, p_max=1.0)
    cfg = SimulatedDetectorConfig(classes={0: model, 1: model, 2: model}, fp_per_frame=0.0,
                                  duplicate_prob=0.0)
    seq = car_sequence(tmp_path, points=300)
    det = SimulatedDetector(config=cfg, seed=1).detect_sequence(seq)
    sizes = np.stack([f.bboxes_3d[np.argsort(f.bboxes_3d[:, 1])][:, 3] for f in det.frames])
    # constant over time per track, different from the GT length 4.5
    assert sizes.std(axis=0).max() < 1e-9 and np.abs(sizes.mean(axis=0) - 4.5).max() > 0.01


def test_scores_correlate_with_true_iou(tmp_path):
    seq = car_sequence(tmp_path, points=80)
    det = SimulatedDetector(config=SimulatedDetectorConfig(fp_per_frame=0.0,
                                                           duplicate_prob=0.0)).detect_sequence(seq)
    q, s = [], []
    for f, fr in zip(det.frames, seq.frames):
        if len(f):
            q.append(iou_3d(f.bboxes_3d, fr.gt.bboxes_3d).max(axis=1))
            s.append(f.scores)
    assert np.corrcoef(np.concatenate(q), np.concatenate(s))[0, 1] > 0.3


def test_false_positives_on_clutter(tmp_path):
    seq = car_sequence(tmp_path, points=300)
    det = SimulatedDetector(config=SimulatedDetectorConfig(fp_per_frame=5.0)).detect_sequence(seq)
    fps = 0
    for f, fr in zip(det.frames, seq.frames):
        if len(f):
            fps += int((iou_3d(f.bboxes_3d, fr.gt.bboxes_3d).max(axis=1) == 0).sum())
    assert fps > 40 * 2


def test_unlabelled_sequence_is_an_error(tmp_path):
    frames = [FrameData(0.1 * i, yaw_pose(), np.zeros((4, 5), np.float32), None) for i in range(2)]
    seq = write_sequence(tmp_path, 'nolabel', frames, {})
    with pytest.raises(ValueError, match='no GT'):
        SimulatedDetector().detect_sequence(seq)


def test_results_reader_matches_by_name_path_and_sample(tmp_path):
    from mmdet3d.structures import LiDARInstance3DBoxes
    seq = car_sequence(tmp_path, n_frames=3)
    box = torch.tensor([[1.0, 2.0, 0.0, 4.0, 2.0, 1.5, 0.2]])
    pred = dict(bboxes_3d=LiDARInstance3DBoxes(box), scores_3d=torch.tensor([0.7]),
                labels_3d=torch.tensor([0]))
    results = [dict(sequence_name='cars', frame_idx=0, pred_instances_3d=pred),
               dict(lidar_path=seq.point_path(1), pred_instances_3d=pred),
               dict(sample_idx=2, pred_instances_3d=dict(bboxes_3d=np.zeros((0, 7)),
                                                         scores_3d=[], labels_3d=[]))]
    import mmengine
    mmengine.dump(results, tmp_path / 'results.pkl')
    (det,) = detections_from_results(str(tmp_path / 'results.pkl'), [seq])
    assert [len(f) for f in det.frames] == [1, 1, 0]
    np.testing.assert_allclose(det.frames[1].bboxes_3d, box.numpy(), rtol=1e-6)
    with pytest.raises(ValueError, match=r'results\[0\]: matches no frame'):
        detections_from_results([dict(sequence_name='x', frame_idx=9, pred_instances_3d=pred)],
                                [seq])
