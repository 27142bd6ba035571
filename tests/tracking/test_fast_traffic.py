"""The fast pass of the distance round: fast and oncoming vehicles keep one id (built through
the registry), and the gate is long along the heading only."""
import numpy as np
import pytest
from mmdet3d.registry import TASK_UTILS

from ctrl_plugin.structures import FrameDetections
from ctrl_plugin.tracking import track_sequence
from ctrl_plugin.tracking.association import (
    DistanceGates,
    associate_by_displacement,
    distance_round,
)
from ctrl_plugin.tracking.settings import OFFLINE_SETTINGS, PAPER_SETTINGS, URBAN_SETTINGS


def build(**kw):
    return TASK_UTILS.build(dict(type='BidirectionalImmortalTracker', **kw))


def oncoming(speed=38.0, n=20, yaw=np.pi, lateral=0.0):
    """A car closing in at ``speed`` m/s along its heading (sensor frame, no poses)."""
    d = np.array([np.cos(yaw), np.sin(yaw)])
    return [FrameDetections(np.array([[60.0 + speed * 0.1 * f * d[0] + lateral * f,
                                       3.5 + speed * 0.1 * f * d[1], 0.0, 4.5, 1.9, 1.6,
                                       yaw]]), [0.8], [0]) for f in range(n)]


def track(frames, tracker):
    n = len(frames)
    return track_sequence(frames, np.arange(n) * 0.1, [np.eye(4)] * n, tracker)


def test_oncoming_car_at_38_mps_keeps_one_id():
    # 3.8 m per frame: consecutive 4.5 m boxes overlap at 3D IoU 0.08 < 0.1 (no IoU match)
    frames = oncoming()
    ts = track(frames, build())
    assert len(ts) == 1 and len(ts.tracks[0]) == len(frames)
    assert ts.metainfo['along_speeds'] == [40.0, 15.0, 12.0]
    # the urban default (no fast pass): a new track in every frame
    assert len(track(frames, build(**URBAN_SETTINGS))) == len(frames)
    assert PAPER_SETTINGS['along_speeds'] is None
    assert OFFLINE_SETTINGS['along_speeds'] == (40.0, 15.0, 12.0)


def test_fast_pass_is_long_along_the_heading_only():
    # 3.5 m per frame sideways (a car sliding across its own heading): not taken
    sideways = [FrameDetections(np.array([[10.0, 3.5 * f, 0.0, 4.5, 1.9, 1.6, 0.0]]), [0.8],
                                [0]) for f in range(10)]
    assert len(track(sideways, build())) == 10
    assert len(track(oncoming(yaw=np.pi / 2, n=10), build())) == 1  # along: taken
    # 60 m/s along the heading: 6 m per frame, beyond 1.5 m + 40 m/s · 0.1 s
    assert len(track(oncoming(speed=60.0, n=10), build())) == 10


def test_associate_by_displacement_gates():
    track_xy, yaw = np.array([[0.0, 0.0]]), np.array([np.pi / 2])  # heading +y
    dets = np.array([[0.5, 5.0], [4.0, 0.2], [0.0, -5.5]])
    res = associate_by_displacement(track_xy, yaw, dets, np.array([0]), np.zeros(3, int),
                                    np.array([5.5]), np.array([2.5]))
    assert res.track_idx.tolist() == [0] and res.det_idx.tolist() == [0]  # closest along
    res = associate_by_displacement(track_xy, yaw, dets[1:2], np.array([0]), np.zeros(1, int),
                                    np.array([5.5]), np.array([2.5]))
    assert len(res.track_idx) == 0  # 4 m across > 2.5


def test_distance_round_fast_pass_needs_a_fresh_young_track():
    gates = DistanceGates(np.array([1.5, 0.8, 1.0]), np.array([10.0, 3.0, 12.0]), 2.0,
                          np.array([40.0, 15.0, 12.0]))
    xy, yaw, det = np.array([[0.0, 0.0]]), np.array([0.0]), np.array([[3.5, 0.1]])
    args = (np.array([0]), np.array([0]))
    ti, dj = distance_round(xy, yaw, det, *args, np.array([1]), np.array([0.1]),
                            np.array([True]), gates)
    assert ti.tolist() == [0] and dj.tolist() == [0]
    for num_obs, fresh in ((2, True), (1, False)):  # with a velocity, or lost a frame: no
        ti, _ = distance_round(xy, yaw, det, *args, np.array([num_obs]), np.array([0.1]),
                               np.array([fresh]), gates)
        assert len(ti) == 0
    ti, _ = distance_round(xy, yaw, det, *args, np.array([1]), np.array([0.1]),
                           np.array([True]), gates._replace(along_speeds=None))
    assert len(ti) == 0


def test_along_speeds_are_checked():
    with pytest.raises(ValueError, match='along_speeds'):
        build(along_speeds=[40.0, 3.0])
