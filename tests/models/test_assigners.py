import numpy as np
import pytest
from mmdet3d.registry import TASK_UTILS

from ctrl_plugin.models.task_modules import assign_track, soft_target, track_iou


def box(x, y=0.0, length=4.0, w=2.0):
    return [x, y, 0.0, length, w, 1.5, 0.0]


def test_tiou_closed_forms():
    frames = np.arange(10)
    boxes = np.array([box(0.0)] * 10)
    assert track_iou(frames, boxes, frames, boxes) == pytest.approx(1.0)
    assert track_iou(frames, boxes, frames + 10, boxes) == 0.0
    # half-overlapping frame sets, identical boxes where shared: 5 / 15
    assert track_iou(frames, boxes, frames + 5, boxes) == pytest.approx(5 / 15)
    # shared frames with IoU 0.6: boxes shifted 1 m along a 4 m length → 3/5
    shifted = np.array([box(1.0)] * 10)
    assert track_iou(frames, boxes, frames, shifted) == pytest.approx(3 / 5, abs=1e-5)


def test_paper_figure_case_second_round_follows_the_track():
    # predicted track over frames 0-4 follows GT track 2 with IoU 0.6 in every frame; at
    # frame 2 GT track 1 overlaps the proposal more (IoU ~0.82) but exists only there
    frames = np.arange(5)
    proposals = np.array([box(0.0)] * 5)
    gt_frames = np.array([0, 1, 2, 3, 4, 2])
    gt_boxes = np.array([box(1.0)] * 5 + [box(0.4)])
    gt_tracks = np.array(['gt2'] * 5 + ['gt1'])
    res = assign_track(frames, proposals, gt_frames, gt_boxes, gt_tracks, threshold=0.1)
    assert res.gt_index[2] == 2  # GT track 2's box, not GT track 1's (index 5)
    ious = res.iou
    assert ious[2] == pytest.approx(0.6, abs=1e-5)
    np.testing.assert_allclose(res.cls_target, soft_target(ious))
    np.testing.assert_allclose(res.reg_target, gt_boxes[:5])
    # with GT track 2 absent at frame 2, that frame falls back to candidate GT track 1
    res2 = assign_track(frames, proposals, gt_frames[[0, 1, 3, 4, 5]],
                        gt_boxes[[0, 1, 3, 4, 5]], gt_tracks[[0, 1, 3, 4, 5]], threshold=0.1)
    assert res2.gt_index.tolist() == [0, 1, 4, 2, 3]


def test_no_candidate_empty_gt_and_one_frame_track():
    frames = np.arange(3)
    proposals = np.array([box(0.0)] * 3)
    far = assign_track(frames, proposals, np.arange(3), np.array([box(50.0)] * 3),
                       np.array(['a'] * 3), threshold=0.1)
    assert (far.gt_index == -1).all() and (far.cls_target == 0).all()
    empty = assign_track(frames, proposals, np.zeros(0), np.zeros((0, 7)), np.zeros(0),
                         threshold=0.1)
    assert (empty.gt_index == -1).all()
    np.testing.assert_allclose(empty.reg_target, proposals)
    one = assign_track(np.array([7]), np.array([box(0.0)]), np.array([7]),
                       np.array([box(0.0)]), np.array(['a']), threshold=0.1)
    assert one.gt_index.tolist() == [0] and one.cls_target[0] == pytest.approx(1.0)


def test_soft_target_golden():
    np.testing.assert_allclose(soft_target(np.array([0.0, 0.25, 0.5, 0.7, 0.75, 1.0])),
                               [0.0, 0.0, 0.5, 0.9, 1.0, 1.0])


def test_registered_assigners_and_class_filter():
    tca = TASK_UTILS.build(dict(type='TrackCentricAssigner', tiou_thresholds={0: 0.5}))
    frames = np.arange(4)
    proposals = np.array([box(0.0)] * 4)
    kwargs = dict(proposal_frame=frames, proposals=proposals, gt_frame=frames,
                  gt_boxes=np.array([box(0.2)] * 4), gt_track=np.array(['a'] * 4))
    assert (tca.assign(label=0, gt_labels=np.zeros(4, int), **kwargs).gt_index >= 0).all()
    # a GT track of another class is not a candidate
    assert (tca.assign(label=0, gt_labels=np.ones(4, int), **kwargs).gt_index == -1).all()
    oca = TASK_UTILS.build(dict(type='ObjectCentricAssigner'))
    res = oca.assign(label=0, gt_labels=np.zeros(4, int), **kwargs)
    assert (res.gt_index >= 0).all() and res.iou.min() > 0.45
