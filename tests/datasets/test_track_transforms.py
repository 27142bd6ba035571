import numpy as np
import pytest
from mmdet3d.registry import TRANSFORMS

from ctrl_plugin.datasets.transforms import flip, invert_rot_scale_trans
from ctrl_plugin.geometry import points_in_boxes_index


def sample(seed=0):
    rng = np.random.default_rng(seed)
    n = 6
    boxes = np.c_[rng.uniform(-20, 20, (n, 2)), rng.uniform(-0.5, 0.5, n), np.full(n, 4.5),
                  np.full(n, 1.9), np.full(n, 1.6), rng.uniform(-3, 3, n)]
    pts = []
    for b in boxes:  # points strictly inside each box
        local = rng.uniform(-0.45, 0.45, (40, 3)) * b[3:6]
        c, s = np.cos(b[6]), np.sin(b[6])
        pts.append(np.c_[b[0] + c * local[:, 0] - s * local[:, 1],
                         b[1] + s * local[:, 0] + c * local[:, 1],
                         b[2] + b[5] / 2 + local[:, 2], rng.uniform(0, 1, 40), np.zeros(40)])
    return dict(points=np.concatenate(pts).astype(np.float32), proposals=boxes.copy(),
                gt_boxes=boxes.copy(), label=0)


def inside_own_box(res):
    idx = points_in_boxes_index(res['points'], res['proposals'])
    return np.array_equal(idx, np.repeat(np.arange(len(res['proposals'])), 40))


@pytest.mark.parametrize('cfg', [dict(type='TrackGlobalRotScaleTrans'),
                                 dict(type='TrackRandomFlip', flip_x=1.0, flip_y=1.0),
                                 dict(type='TrackRandomFlip', flip_x=1.0, flip_y=0.0)])
def test_points_stay_inside_their_boxes(cfg):
    np.random.seed(0)
    t = TRANSFORMS.build(cfg)
    res = sample()
    assert inside_own_box(res)
    for _ in range(5):
        res = t(res)
        assert inside_own_box(res)
        np.testing.assert_allclose(res['proposals'], res['gt_boxes'])


def test_flip_twice_is_identity():
    res = sample()
    ref = {k: np.array(v, copy=True) for k, v in res.items() if k != 'label'}
    for axis in ('x', 'y'):
        flip(flip(res, axis), axis)
        np.testing.assert_allclose(res['points'], ref['points'], atol=1e-6)
        np.testing.assert_allclose(np.cos(res['proposals'][:, 6] - ref['proposals'][:, 6]), 1.0)
        np.testing.assert_allclose(res['proposals'][:, :6], ref['proposals'][:, :6], atol=1e-9)


def test_global_transform_then_inverse():
    np.random.seed(3)
    res = sample()
    ref = {k: np.array(v, copy=True) for k, v in res.items() if k != 'label'}
    res = TRANSFORMS.build(dict(type='TrackGlobalRotScaleTrans'))(res)
    assert not np.allclose(res['points'], ref['points'])
    invert_rot_scale_trans(res, *res['global_aug'])
    np.testing.assert_allclose(res['points'][:, :3], ref['points'][:, :3], atol=1e-4)
    np.testing.assert_allclose(res['proposals'][:, :6], ref['proposals'][:, :6], atol=1e-9)


def test_jitter_bounds_and_gt_untouched():
    np.random.seed(1)
    res = sample()
    base = np.repeat(res['proposals'][:1], 4000, axis=0)
    res['proposals'] = base.copy()
    out = TRANSFORMS.build(dict(type='TrackProposalJitter'))(res)
    b = out['proposals']
    ratio = b[:, 3:6] / base[:, 3:6]
    assert ratio[:, :2].min() >= 0.8 and ratio[:, :2].max() <= 1.2
    assert ratio[:, 2].min() >= 0.9 and ratio[:, 2].max() <= 1.1
    c, s = np.cos(base[:, 6]), np.sin(base[:, 6])
    d = b[:, :2] - base[:, :2]
    along, across = d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c
    assert np.abs(along).max() <= 0.2 * 4.5 + 1e-9 and np.abs(across).max() <= 0.2 * 1.9 + 1e-9
    dyaw = np.angle(np.exp(1j * (b[:, 6] - base[:, 6])))
    assert np.abs(dyaw).max() <= 0.2 + 1e-9 and np.abs(dyaw).std() > 0.05
    np.testing.assert_allclose(out['gt_boxes'], sample()['gt_boxes'])


def test_proposal_jitter_probability():
    """prob = 0 leaves every proposal, prob = 0.5 about half; bad prob is a clear error."""
    boxes = np.tile([[1.0, 2.0, 0.0, 4.0, 2.0, 1.5, 0.3]], (400, 1))
    np.random.seed(0)
    same = TRANSFORMS.build(dict(type='TrackProposalJitter', prob=0.0))(
        dict(proposals=boxes.copy()))['proposals']
    np.testing.assert_array_equal(same, boxes)
    half = TRANSFORMS.build(dict(type='TrackProposalJitter', prob=0.5))(
        dict(proposals=boxes.copy()))['proposals']
    moved = np.any(half != boxes, axis=1).mean()
    assert 0.4 < moved < 0.6
    with pytest.raises(ValueError, match='prob'):
        TRANSFORMS.build(dict(type='TrackProposalJitter', prob=2.0))
