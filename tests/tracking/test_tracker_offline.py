"""Issue-15 behaviour of the tracker: the distance round keeps fast crossers, offline gap
interpolation, the extension policy, GIoU, empty input (built through the registry)."""
import numpy as np
from mmdet3d.registry import TASK_UTILS

from ctrl_plugin.structures import FrameDetections, TrackSource
from ctrl_plugin.tracking import track_sequence
from ctrl_plugin.tracking.bidirectional_immortal_tracker import OFFLINE_SETTINGS


def tracker(**kw):
    """The offline settings (issue 15) unless overridden."""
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
