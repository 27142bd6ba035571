"""Issue-15 behaviour of the tracker: the distance round keeps fast crossers, offline gap
interpolation, the extension policy, GIoU, empty input (built through the registry)."""
import numpy as np
from mmdet3d.registry import TASK_UTILS

from ctrl_plugin.structures import FrameDetections, TrackSource
from ctrl_plugin.tracking import track_sequence
from ctrl_plugin.tracking.bidirectional_immortal_tracker import OFFLINE_SETTINGS


def tracker(**kw):
    """The offline settings unless overridden."""
    return TASK_UTILS.build(dict(type='BidirectionalImmortalTracker',
                                 **dict(OFFLINE_SETTINGS, **kw)))


def test_fast_crossing_cyclist_keeps_one_id():
    # 1.1 m per frame sideways, a 0.6 m wide box: consecutive boxes never overlap
    frames = [FrameDetections(np.array([[-10 + 1.1 * f, 5.0, 0, 1.8, 0.6, 1.7, np.pi / 2]]),
                              [0.8], [2]) for f in range(20)]
    n = len(frames)
    ts = track_sequence(frames, np.arange(n) * 0.1, [np.eye(4)] * n, tracker())
    assert len(ts) == 1 and len(ts.tracks[0]) == n
    paper = track_sequence(frames, np.arange(n) * 0.1, [np.eye(4)] * n,
                           tracker(distance_round=False, min_extend_observations=1))
    assert len(paper) == n  # IoU only: a new track every frame


def test_ten_frame_gap_is_interpolated_on_a_straight_path():
    n = 30
    boxes = [np.array([[2.0 + 1.0 * f, -1.0 + 0.5 * f, 0, 4.5, 1.9, 1.6, 0.4636]])
             for f in range(n)]
    frames = [FrameDetections(b, [0.9], [0]) if not 10 <= f < 20 else FrameDetections.empty()
              for f, b in enumerate(boxes)]
    ts = track_sequence(frames, np.arange(n) * 0.1, [np.eye(4)] * n, tracker())
    (t,) = ts.tracks
    filled = t.source == TrackSource.FILLED
    assert t.frame_idx[filled].tolist() == list(range(10, 20))
    truth = np.concatenate([boxes[f] for f in range(10, 20)])
    assert np.abs(t.boxes_world[filled] - truth).max() <= 0.01
    short = track_sequence(frames, np.arange(n) * 0.1, [np.eye(4)] * n,
                           tracker(max_fill_gap=5))
    assert not (short.tracks[0].source == TrackSource.FILLED).any()


def test_giou_metric_runs():
    frames = [FrameDetections(np.array([[f * 0.5, 0, 0, 4, 2, 1.5, 0]]), [0.9], [0])
              for f in range(6)]
    ts = track_sequence(frames, np.arange(6) * 0.1, [np.eye(4)] * 6,
                        tracker(match_metric='giou', match_threshold=-0.5))
    assert len(ts) == 1 and len(ts.tracks[0]) == 6


def test_no_detections_in_any_frame():
    frames = [FrameDetections.empty() for _ in range(8)]
    assert len(track_sequence(frames, np.arange(8) * 0.1, [np.eye(4)] * 8, tracker())) == 0
    assert len(track_sequence(frames, np.arange(8) * 0.1, [np.eye(4)] * 8,
                              tracker(match_metric='giou'))) == 0


def _car(x, y=0.0):
    return [x, y, 0, 4.5, 1.9, 1.6, 0.0]


def test_duplicate_detection_starts_no_track():
    # a car at 1 m/frame; in frames 3 and 6 the detector adds a shifted copy (0.5 m, lower score)
    frames = []
    for f in range(10):
        boxes, scores = [_car(f * 1.0)], [0.9]
        if f in (3, 6):
            boxes.append(_car(f * 1.0 + 0.5, 0.3))
            scores.append(0.4)
        frames.append(FrameDetections(np.array(boxes), scores, [0] * len(boxes)))
    stamps, poses = np.arange(10) * 0.1, [np.eye(4)] * 10
    ts = track_sequence(frames, stamps, poses, tracker())
    assert len(ts) == 1 and (ts.tracks[0].source == TrackSource.OBSERVED).sum() == 10
    # without the rule the copies start a second track (the distance round gives it the
    # second copy as well)
    assert len(track_sequence(frames, stamps, poses, tracker(birth_iou=None))) == 2
    # None for cars: their duplicates are kept
    assert len(track_sequence(frames, stamps, poses, tracker(birth_iou=(None, 0.0, 0.0)))) == 2


def test_suppress_births_keeps_separate_objects_and_ranks_by_score():
    from ctrl_plugin.tracking.association import suppress_births
    births = np.array([_car(0.0), _car(0.4), _car(10.0), _car(10.3)])
    scores = np.array([0.5, 0.9, 0.3, 0.2])
    kept = np.array([_car(10.1)])
    allowed = suppress_births(births, scores, np.zeros(4, np.int64), kept, np.zeros(1, np.int64),
                              0.4)
    # 1 outranks 0 (same object, higher score); 2 and 3 overlap the tracked car at x = 10.1
    assert allowed.tolist() == [False, True, False, False]
    # another class is not compared; a class set to None is never suppressed
    assert suppress_births(births, scores, np.ones(4, np.int64), kept, np.zeros(1, np.int64),
                           0.4).tolist() == [False, True, True, False]
    assert suppress_births(births, scores, np.zeros(4, np.int64), kept, np.zeros(1, np.int64),
                           (None, 0.0, 0.0)).all()


def test_recent_track_has_priority_over_a_lost_one():
    # track A is lost (parked at x = 0 since frame 0); track B follows the object that passes A
    from ctrl_plugin.tracking.association import associate_cascade
    # A overlaps the detection better (0.6) than B (0.5), but only B was seen last frame
    res = associate_cascade(2, 1, np.array([0, 1]), np.array([0, 0]), np.array([0.6, 0.5]),
                            np.array([False, True]))
    assert res.track_idx.tolist() == [1] and res.det_idx.tolist() == [0]
    assert res.unmatched_tracks.tolist() == [0] and res.unmatched_dets.size == 0
    # when the recent track has no overlap, the lost one still takes the detection
    res = associate_cascade(2, 1, np.array([0]), np.array([0]), np.array([0.6]),
                            np.array([False, True]))
    assert res.track_idx.tolist() == [0]


def test_extension_policy_by_evidence():
    # one detection only, in frame 5 of 12
    frames = [FrameDetections(np.array([_car(0.0)]), [0.8], [0]) if f == 5 else
              FrameDetections.empty() for f in range(12)]
    stamps, poses = np.arange(12) * 0.1, [np.eye(4)] * 12
    (t,) = track_sequence(frames, stamps, poses, tracker()).tracks
    assert len(t) == 12  # extended both ways, the score halving each frame away
    step = np.abs(t.frame_idx - 5)
    assert np.allclose(t.scores, 0.8 * 0.5 ** step)
    (t,) = track_sequence(frames, stamps, poses, tracker(min_extend_observations=2)).tracks
    assert t.frame_idx.tolist() == [5]  # seen once: not extended
