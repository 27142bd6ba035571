"""Headings from motion: the way set by the travel, the rest of a track following its nearest
decided box, classes chosen, edge cases; the registered adapter."""
import math

import numpy as np
import pytest
from mmdet3d.registry import TASK_UTILS

from ctrl_plugin.postprocess import (
    HeadingFromMotion,
    orient_by_motion,
    orient_trackset_by_motion,
    window_travel,
)
from ctrl_plugin.structures import Track, TrackSet


def walker(n=30, speed=1.4, yaw=0.5, dt=0.1):
    """A pedestrian walking along ``yaw`` at ``speed`` m/s, boxes every ``dt`` s."""
    t = np.arange(n) * dt
    d = np.array([math.cos(yaw), math.sin(yaw)])
    boxes = np.zeros((n, 7))
    boxes[:, :2] = (t * speed)[:, None] * d
    boxes[:, 3:6] = (0.8, 0.6, 1.7)
    boxes[:, 6] = yaw
    return t, boxes


def wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def test_turned_boxes_are_pointed_the_way_of_travel():
    t, truth = walker()
    det = truth.copy()
    det[::2, 6] += math.pi                        # half the detections point backwards
    res = orient_by_motion(t, det)
    np.testing.assert_allclose(np.cos(res.boxes[:, 6] - truth[:, 6]), 1.0, atol=1e-12)
    np.testing.assert_array_equal(res.flipped, np.arange(len(t)) % 2 == 0)
    assert res.decided.all()
    np.testing.assert_array_equal(res.boxes[:, :6], det[:, :6])   # only the yaw changes
    assert (res.boxes[:, 6] >= -math.pi).all() and (res.boxes[:, 6] < math.pi).all()
    # boxes already right stay bitwise as they were (up to the wrap)
    same = orient_by_motion(t, truth)
    np.testing.assert_allclose(same.boxes, truth)
    assert not same.flipped.any()


def test_rotation_invariant_and_axis_kept():
    t, truth = walker(yaw=-2.7)
    det = truth.copy()
    det[:, 6] += math.pi + np.random.default_rng(0).normal(0, 0.1, len(t))   # axis noise
    res = orient_by_motion(t, det)
    # the axis of every box is kept exactly, the way is the travel's
    np.testing.assert_allclose(wrap(res.boxes[:, 6] - det[:, 6] - math.pi), 0.0, atol=1e-9)
    assert (np.cos(res.boxes[:, 6] - truth[:, 6]) > 0.9).all()


def test_standing_boxes_follow_the_nearest_moving_box():
    # walks 1 s, stands 2 s (boxes at the same place), walks on
    t, walk = walker(n=10)
    stand = np.repeat(walk[-1:], 20, 0)
    again = walk + (walk[-1] - walk[0]) + [0.14 * math.cos(0.5), 0.14 * math.sin(0.5), 0, 0, 0,
                                           0, 0]
    boxes = np.concatenate([walk, stand, again])
    times = np.arange(len(boxes)) * 0.1
    det = boxes.copy()
    det[10:30, 6] += math.pi                      # the detector turned while standing
    res = orient_by_motion(times, det)
    assert not res.decided[15:25].any()           # standing: not decided by travel
    np.testing.assert_allclose(np.cos(res.boxes[:, 6] - 0.5), 1.0, atol=1e-12)


def test_standing_or_sideways_tracks_take_their_majority_way():
    t, boxes = walker(speed=0.0)
    boxes[::3, 6] += math.pi
    boxes[:, 6] += np.linspace(0, 1.2, len(t))    # a slow turn on the spot
    res = orient_by_motion(t, boxes, majority=False)
    assert not res.decided.any() and not res.flipped.any()
    np.testing.assert_allclose(res.boxes, np.c_[boxes[:, :6], wrap(boxes[:, 6])])
    # majority (the default): two thirds point one way, so all do, the turn is kept
    res = orient_by_motion(t, boxes)
    np.testing.assert_array_equal(res.flipped, np.arange(len(t)) % 3 == 0)
    np.testing.assert_allclose(np.cos(res.boxes[:, 6] - 0.5 - np.linspace(0, 1.2, len(t))), 1.0,
                               atol=1e-12)
    # the vote is weighted by score: the third with ten times the weight wins
    w = np.where(np.arange(len(t)) % 3 == 0, 10.0, 1.0)
    np.testing.assert_array_equal(orient_by_motion(t, boxes, scores=w).flipped,
                                  np.arange(len(t)) % 3 != 0)
    t, side = walker(yaw=0.0)                     # travels along +x
    side[:, 6] = math.pi / 2                      # box axis across the travel
    res = orient_by_motion(t, side)
    assert not res.decided.any() and not res.flipped.any()
    # slower than min_speed: not moving
    t, slow = walker(speed=0.3)
    slow[:, 6] += math.pi
    assert not orient_by_motion(t, slow, min_speed=0.5).flipped.any()
    assert orient_by_motion(t, slow, min_speed=0.2).flipped.all()


def test_edge_cases_and_bad_input():
    one = np.array([[0, 0, 0, 1, 1, 1, 3.0]])
    res = orient_by_motion([0.0], one)
    np.testing.assert_array_equal(res.boxes, one)
    assert not res.flipped.any()
    empty = orient_by_motion(np.zeros(0), np.zeros((0, 7)))
    assert empty.boxes.shape == (0, 7)
    t, boxes = walker()
    nan = boxes.copy()
    nan[3, 0] = np.nan
    with pytest.raises(ValueError, match='finite'):
        orient_by_motion(t, nan)
    with pytest.raises(ValueError, match='strictly increasing'):
        orient_by_motion(t[::-1], boxes)
    with pytest.raises(ValueError, match='times for'):
        orient_by_motion(t[:-1], boxes)
    with pytest.raises(ValueError, match='scores'):
        orient_by_motion(t, boxes, scores=np.ones(3))
    for bad in (dict(window=0), dict(min_speed=-1), dict(max_angle=2.0)):
        with pytest.raises(ValueError, match=next(iter(bad))):
            orient_by_motion(t, boxes, **bad)


def trackset():
    t, boxes = walker()
    back = boxes.copy()
    back[:, 6] += math.pi
    tracks = [Track(str(label), label, np.arange(len(t)) + 5, back, np.full(len(t), 0.8))
              for label in range(3)]
    tracks.append(Track('single', 1, [2], back[:1], [0.5]))
    return TrackSet('walkers', tracks, 40, dict(stage='final')), np.arange(40) * 0.1


def test_registered_adapter_points_only_its_classes(tiny_sequence):
    ts, times = trackset()
    step = TASK_UTILS.build(dict(type='HeadingFromMotion', classes=['Pedestrian', 'Cyclist']))
    assert step.labels == {1, 2}
    out = orient_trackset_by_motion(ts, times, step.labels, **step.kwargs)
    cos = {t.track_id: np.cos(t.boxes_world[:, 6] - 0.5) for t in out}
    np.testing.assert_allclose(cos['1'], 1.0, atol=1e-12)
    np.testing.assert_allclose(cos['2'], 1.0, atol=1e-12)
    np.testing.assert_allclose(cos['0'], -1.0, atol=1e-12)    # Car: not pointed
    np.testing.assert_array_equal(out.tracks[3].boxes_world, ts.tracks[3].boxes_world)
    assert out.metainfo['stage'] == 'final' and [r['labels'] for r in out.metainfo[
        'heading_from_motion']] == [[1, 2]]
    # through the sequence's frame times: the tiny sequence is too short for these tracks,
    # and its 5 frames span less than half of the 1-s window (nothing decided)
    _, seq = tiny_sequence
    with pytest.raises(ValueError, match='frames'):
        step(ts, seq)
    boxes = walker(n=5, dt=float(np.mean(np.diff(seq.timestamps))))[1]
    boxes[:, 6] += math.pi
    small = TrackSet(seq.name, [Track('p', 1, np.arange(5), boxes, np.ones(5))], 5)
    assert (step(small, seq).tracks[0].boxes_world[:, 6] == boxes[:, 6] - 2 * math.pi).all()
    # (all five point one way: the majority keeps it)
    short = HeadingFromMotion(classes=['Pedestrian'], window=float(np.ptp(seq.timestamps)))
    np.testing.assert_allclose(np.cos(short(small, seq).tracks[0].boxes_world[:, 6] - 0.5), 1.0,
                               atol=1e-12)


def test_adapter_bad_settings_are_named():
    with pytest.raises(ValueError, match='Truck'):
        HeadingFromMotion(classes=['Truck'])
    with pytest.raises(ValueError, match='window'):
        HeadingFromMotion(window=-1.0)
    ts, times = trackset()
    with pytest.raises(ValueError, match='timestamps'):
        orient_trackset_by_motion(ts, times[:20])


def test_window_travel_golden_ends_and_single_position():
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    xy = np.c_[2.0 * t, np.zeros(5)]                    # 2 m/s along x
    tr = window_travel(t, xy, 1.0)
    np.testing.assert_allclose(tr.span, [0.5, 1.0, 1.0, 1.0, 0.5])    # shrinks at the ends
    np.testing.assert_allclose(tr.travel[:, 0], [1.0, 2.0, 2.0, 2.0, 1.0])
    np.testing.assert_allclose(tr.speed, 2.0)
    one = window_travel(np.array([3.0]), np.array([[1.0, 2.0]]), 1.0)
    assert one.span.tolist() == [0.0] and one.speed.tolist() == [0.0]


def test_turn_axis_quarter_turns_keep_the_footprint():
    from ctrl_plugin.geometry import bev_corners
    t, truth = walker(yaw=2.2)
    det = truth.copy()
    q = np.arange(len(t)) % 4                       # every equal-footprint form of the truth
    det[:, 6] += q * math.pi / 2
    det[q % 2 == 1, 3:5] = truth[q % 2 == 1, 4:2:-1]
    det[10:20, :2] = det[10, :2]                    # standing for 1 s in the middle
    det[20:, :2] -= det[20, :2] - det[10, :2]
    res = orient_by_motion(t, det, turn_axis=True)
    np.testing.assert_allclose(np.cos(res.boxes[:, 6] - 2.2), 1.0, atol=1e-9)   # all pointed
    np.testing.assert_allclose(res.boxes[:, 3:5], truth[:, 3:5])                  # l, w back
    np.testing.assert_array_equal(res.turned, q % 2 == 1)
    np.testing.assert_array_equal(res.flipped, q == 2)
    # the footprint is kept: the same four corners, in another order
    a, b = bev_corners(res.boxes), bev_corners(det)
    for i in range(len(t)):
        assert np.abs(a[i][:, None] - b[i][None]).sum(-1).min(1).max() < 1e-9
    # without turn_axis the sideways boxes are not used and keep their axis
    off = orient_by_motion(t, det)
    assert not off.turned.any()
    np.testing.assert_allclose(off.boxes[:, 3:5], det[:, 3:5])
    assert not off.decided[q % 2 == 1].any()
    # through the adapter (registry), and recorded in the trackset's metainfo
    step = TASK_UTILS.build(dict(type='HeadingFromMotion', classes=['Pedestrian'],
                                 turn_axis=True))
    ts = TrackSet('s', [Track('p', 1, np.arange(len(t)), det, np.ones(len(t)))], len(t))
    out = orient_trackset_by_motion(ts, t, step.labels, **step.kwargs)
    np.testing.assert_allclose(out.tracks[0].boxes_world, res.boxes)
    assert [r['turn_axis'] for r in out.metainfo['heading_from_motion']] == [True]
    # a second step (another class) keeps the first one's record
    again = orient_trackset_by_motion(out, t, {2})
    assert [(r['labels'], r['turn_axis']) for r in again.metainfo['heading_from_motion']] == [
        ([1], True), ([2], False)]
