import math

import numpy as np
import pytest
from mmdet3d.registry import TASK_UTILS

from ctrl_plugin.geometry import yaw_pose
from ctrl_plugin.structures import FrameDetections, TrackSource
from ctrl_plugin.tracking import BidirectionalImmortalTracker, track_sequence
from ctrl_plugin.tracking.motion_model import BatchedCVFilter, make_filter, transition

CAR = (4.5, 1.9, 1.6)


def path_box(f, x0=0.0, y0=0.0, vx=10.0, vy=0.0, dt=0.1):
    x, y = x0 + vx * dt * f, y0 + vy * dt * f
    return [x, y, 0.0, *CAR, math.atan2(vy, vx) if (vx or vy) else 0.0]


def frames_with(visible, n, **path):
    out = []
    for f in range(n):
        if f in visible:
            out.append(FrameDetections(np.array([path_box(f, **path)]), [0.9], [0]))
        else:
            out.append(FrameDetections.empty())
    return out


def run(frames, ego_moves=False, **kw):
    n = len(frames)
    stamps = np.arange(n) * 0.1
    poses = [yaw_pose(3.0 * f, 0.5 * f, 0.0, 0.01 * f) if ego_moves else np.eye(4)
             for f in range(n)]
    if ego_moves:  # detections are given in each frame's ego frame
        from ctrl_plugin.geometry import world_to_ego_boxes
        frames = [FrameDetections(world_to_ego_boxes(d.bboxes_3d, poses[f]), d.scores, d.labels)
                  if len(d) else d for f, d in enumerate(frames)]
    return track_sequence(frames, stamps, poses, BidirectionalImmortalTracker(**kw))


def test_gap_is_filled_with_one_id_on_the_linear_path():
    visible = set(range(0, 10)) | set(range(15, 31))
    ts = run(frames_with(visible, 31), ego_moves=True, extend_forward=False, backtrace=False)
    assert len(ts) == 1
    (t,) = ts.tracks
    assert t.frame_idx.tolist() == list(range(31))
    filled = t.source == TrackSource.FILLED
    assert t.frame_idx[filled].tolist() == [10, 11, 12, 13, 14]
    truth = np.array([path_box(f) for f in range(10, 15)])
    np.testing.assert_allclose(t.boxes_world[filled][:, :2], truth[:, :2], atol=0.5)
    assert np.all(t.scores[filled] < 0.9) and np.all(np.diff(t.scores[filled]) < 0)


def test_long_track_extended_to_both_ends_short_by_twenty():
    n = 200
    long_frames = frames_with(set(range(30, 180)), n)          # 150-frame span
    ts = run(long_frames)
    (t,) = ts.tracks
    assert t.frame_idx[0] == 0 and t.frame_idx[-1] == n - 1 and len(t) == n
    assert (t.source == TrackSource.EXTENDED_BACKWARD).sum() == 30
    assert (t.source == TrackSource.EXTENDED_FORWARD).sum() == 20
    # backward extension continues the motion: x at frame 0 is 30 frames before frame 30
    np.testing.assert_allclose(t.boxes_world[0, 0], path_box(0)[0], atol=0.5)
    short = run(frames_with(set(range(100, 130)), n))            # 30-frame span
    (s,) = short.tracks
    assert s.frame_idx[0] == 80 and s.frame_idx[-1] == 149
    assert (s.source == TrackSource.EXTENDED_FORWARD).sum() == 20
    assert (s.source == TrackSource.EXTENDED_BACKWARD).sum() == 20
    clipped = run(frames_with(set(range(5, 35)), 45))            # clipped at both bounds
    (c,) = clipped.tracks
    assert c.frame_idx[0] == 0 and c.frame_idx[-1] == 44


def test_crossing_objects_keep_their_ids():
    n = 40
    frames = []
    for f in range(n):
        a = path_box(f, x0=-20.0, y0=-2.0, vx=10.0, vy=1.0)   # crossing paths at f ≈ 20
        b = path_box(f, x0=20.0, y0=2.0, vx=-10.0, vy=-1.0)
        frames.append(FrameDetections(np.array([a, b]), [0.9, 0.8], [0, 0]))
    tracker = BidirectionalImmortalTracker(extend_forward=False, backtrace=False)
    tracker.reset('cross')
    ids = []
    for f, det in enumerate(frames):
        ids.append(tracker.update(det, 0.1 * f, np.eye(4)).track_ids.tolist())
    assert all(i == ids[0] for i in ids)
    assert len(tracker.finalize()) == 2


def test_edge_cases():
    empty = run([FrameDetections.empty() for _ in range(5)])
    assert len(empty) == 0 and empty.num_frames == 5
    single = [FrameDetections.empty()] * 3 + frames_with({3}, 4)[3:] + [FrameDetections.empty()]
    (t,) = run(single, min_extend_observations=2).tracks
    assert t.frame_idx.tolist() == [3]  # one observation: not extended (offline settings)
    (t,) = run(single).tracks  # the paper (default): extended anyway
    assert t.frame_idx.tolist() == [0, 1, 2, 3, 4]  # ±20 clipped to the 5-frame sequence
    assert len(run(single, min_hits=2)) == 0  # never confirmed: not output
    tracker = BidirectionalImmortalTracker()
    tracker.update(FrameDetections.empty(), 0.0, np.eye(4))
    with pytest.raises(ValueError, match='not after the previous'):
        tracker.update(FrameDetections.empty(), 0.0, np.eye(4))
    with pytest.raises(ValueError, match='NaN'):
        FrameDetections([[np.nan, 0, 0, 4, 2, 1.5, 0]], [0.5], [0])
    tracker.reset()
    det = FrameDetections(np.array([path_box(0)]), [0.9], [0])
    det.bboxes_3d[0, 0] = np.nan  # corrupted after validation
    with pytest.raises(ValueError, match='NaN or inf'):
        tracker.update(det, 0.0, np.eye(4))
    with pytest.raises(ValueError, match='equally many'):
        track_sequence([FrameDetections.empty()], [0.0, 0.1], [np.eye(4)])


def test_inputs_not_mutated_and_classes_separate():
    boxes = np.array([path_box(0), path_box(0)])
    det = FrameDetections(boxes.copy(), [0.9, 0.8], [0, 1])  # same place, two classes
    tracker = BidirectionalImmortalTracker()
    tracker.update(det, 0.0, yaw_pose(5, 5, 0, 1.0))
    np.testing.assert_array_equal(det.bboxes_3d, boxes)
    ts = tracker.finalize()
    assert sorted(t.label for t in ts) == [0, 1]


def test_built_from_config_dict():
    tracker = TASK_UTILS.build(dict(type='BidirectionalImmortalTracker', match_threshold=0.2,
                                    extend_frames=5, motion=dict(q=0.5)))
    assert isinstance(tracker, BidirectionalImmortalTracker)
    assert tracker.match_threshold == 0.2 and tracker.motion.q == 0.5
    ts = track_sequence(frames_with(set(range(10, 20)), 40), np.arange(40) * 0.1,
                        [np.eye(4)] * 40, tracker)
    assert ts.tracks[0].frame_idx[0] == 5 and ts.tracks[0].frame_idx[-1] == 24


def test_batched_filter_matches_filterpy():
    rng = np.random.default_rng(0)
    box = np.array([1.0, 2.0, 0.0, 4.5, 1.9, 1.6, 0.3])
    kf = make_filter(box)
    bf = BatchedCVFilter()
    bf.add(box[None])
    for step in range(15):
        dt = 0.1 + 0.05 * (step % 3)
        kf.F = transition(dt)
        kf.predict()
        bf.predict(dt)
        np.testing.assert_allclose(bf.x[0], kf.x[:, 0], atol=1e-9)
        np.testing.assert_allclose(bf.P[0], kf.P, rtol=1e-9, atol=1e-9)
        z = box + np.r_[0.8 * (step + 1) + rng.normal(0, 0.1, 3), rng.normal(0, 0.02, 3),
                        rng.normal(0, 0.05)]
        z_state = np.r_[z[:3], z[6], z[3:6]]
        kf.update(z_state)
        bf.update(np.array([0]), z[None])
        np.testing.assert_allclose(bf.x[0], kf.x[:, 0], atol=1e-8)
        np.testing.assert_allclose(bf.P[0], kf.P, rtol=1e-6, atol=1e-8)


def test_heading_flip_is_absorbed():
    frames = frames_with(set(range(20)), 20)
    for f in (6, 12):  # the detector flips the heading by π in two frames
        frames[f].bboxes_3d[0, 6] += math.pi
    ts = run(frames, extend_forward=False, backtrace=False)
    assert len(ts) == 1
    yaw = ts.tracks[0].boxes_world[:, 6]
    assert np.all(np.abs(np.sin(yaw)) < 0.2)  # box orientation stays along x
