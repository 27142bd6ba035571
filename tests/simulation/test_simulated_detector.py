import numpy as np
import pytest
import torch

from ctrl_plugin.geometry import iou_3d, yaw_pose
from ctrl_plugin.sequences import FrameData, write_sequence
from ctrl_plugin.sequences.mmdet3d_results import detections_from_results
from ctrl_plugin.simulation import (
    ClassErrorModel,
    SimulatedDetector,
    SimulatedDetectorConfig,
)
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


def clutter_sequence(tmp_path, n_frames=30):
    """Ego driving along x at 1 m/frame past a static pole-like cluster at world (15, 6)."""
    rng = np.random.default_rng(1)
    pole = np.c_[rng.normal(15.0, 0.1, (60, 2)) * [1, 0] + [0, 6.0], rng.uniform(0.6, 2.5, 60)]
    frames = []
    for i in range(n_frames):
        pose = yaw_pose(1.0 * i, 0.0, 0.0, 0.0)
        ground = np.c_[rng.uniform(-30, 30, (400, 2)), np.full(400, 0.0)]
        world = np.vstack([ground + [pose[0, 3], 0, 0], pole])
        ego = world - pose[:3, 3]
        pts = np.c_[ego, rng.uniform(0, 1, (len(ego), 2))].astype(np.float32)
        gt = GTInstances(np.array([[-20.0, -10.0, 0.0, 4.5, 1.9, 1.6, 0.0]]), [0], ['far'], [50])
        frames.append(FrameData(0.1 * i, pose, pts, gt, i))
    return write_sequence(tmp_path, 'clutter', frames, {})


def test_persistent_false_positives_stay_on_their_site(tmp_path):
    from ctrl_plugin.geometry import ego_to_world_boxes
    from ctrl_plugin.simulation import DETECTOR_PRESETS, PersistentClutterConfig
    seq = clutter_sequence(tmp_path)
    pc = PersistentClutterConfig(rate=3.0, stride=10, on_run=1e6, off_run=1.0,
                                 class_probs=(0.0, 1.0, 0.0))
    cfg = SimulatedDetectorConfig(fp_per_frame=0.0, duplicate_prob=0.0, persistent=pc,
                                  fp_quality_beta=(2.0, 4.0))
    dets = SimulatedDetector(config=cfg).detect_sequence(seq)
    world = [ego_to_world_boxes(f.bboxes_3d[f.labels == 1], seq.poses[i])
             for i, f in enumerate(dets.frames)]
    fired = [w for w in world if len(w)]
    assert len(fired) == len(seq)  # always on, the pole always visible: every frame
    centres = np.concatenate(fired)[:, :2]
    assert np.abs(centres - [15.0, 6.0]).max() < 0.8  # fitted to the pole's points
    assert np.concatenate(fired)[:, 2].max() < 0.3  # bottom on the ground estimate
    scores = np.concatenate([f.scores for f in dets.frames])
    assert ((scores > 0) & (scores < 1)).all()
    # v1 is unchanged: fresh FPs only, Beta scores
    assert DETECTOR_PRESETS['waymo_offline'].persistent is None
    assert DETECTOR_PRESETS['waymo_offline'].fp_quality_beta is None
    assert DETECTOR_PRESETS['waymo_offline_v2'].persistent is not None


def test_site_chains_have_the_configured_run_lengths():
    from ctrl_plugin.simulation import PersistentClutterConfig
    from ctrl_plugin.simulation.persistent_clutter import initial_state, step_state
    pc = PersistentClutterConfig(on_run=10.0, off_run=5.0)
    rng = np.random.default_rng(0)
    state = initial_state(2000, pc, rng)
    assert abs(state.mean() - 10 / 15) < 0.05
    history = [state]
    for _ in range(300):
        state = step_state(state, pc, rng)
        history.append(state)
    h = np.array(history)
    switches_off = (h[:-1] & ~h[1:]).sum()
    assert abs(h[:-1].sum() / switches_off - 10.0) < 1.0  # mean on-run ≈ 10 frames
