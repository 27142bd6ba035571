"""RandomHalfTurn through the registry: goldens of a turned sample, prob 0 is the identity
without a random draw, handedness kept (a mirror flip inverts it), bad prob."""
import math

import numpy as np
import pytest
import torch
from mmdet3d.registry import TRANSFORMS
from mmdet3d.structures import LiDARInstance3DBoxes
from mmdet3d.structures.points import LiDARPoints

import ctrl_plugin  # noqa: F401  (registers the transform)

from ..conftest import load_tool


def _sample():
    points = LiDARPoints(torch.tensor([[1.0, 2.0, 0.5, 0.3], [-4.0, 0.5, -1.0, 0.9]]),
                         points_dim=4)
    boxes = LiDARInstance3DBoxes(torch.tensor([[10.0, -3.0, -1.5, 4.5, 1.9, 1.6, 0.2],
                                               [-5.0, 6.0, -1.0, 0.8, 0.7, 1.8, -2.5]]))
    return dict(points=points, gt_bboxes_3d=boxes)


def test_turned_sample_golden():
    t = TRANSFORMS.build(dict(type='RandomHalfTurn', prob=1.0))
    out = t(_sample())
    assert out['pcd_half_turn'] is True
    np.testing.assert_allclose(out['points'].tensor.numpy(),
                               [[-1.0, -2.0, 0.5, 0.3], [4.0, -0.5, -1.0, 0.9]], atol=1e-6)
    b = out['gt_bboxes_3d'].tensor.numpy()
    np.testing.assert_allclose(b[:, :6], [[-10.0, 3.0, -1.5, 4.5, 1.9, 1.6],
                                          [5.0, -6.0, -1.0, 0.8, 0.7, 1.8]], atol=1e-5)
    want_yaw = (np.array([0.2, -2.5]) + math.pi + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(np.cos(b[:, 6] - want_yaw), 1.0, atol=1e-6)


def test_handedness_kept_mirror_inverts():
    ego_on_left = load_tool('heading_cues', 'tools').ego_on_left
    before = _sample()['gt_bboxes_3d'].tensor.numpy()
    turned = TRANSFORMS.build(dict(type='RandomHalfTurn', prob=1.0))(_sample())
    after = turned['gt_bboxes_3d'].tensor.numpy()
    np.testing.assert_array_equal(ego_on_left(after), ego_on_left(before))
    mirrored = before.copy()
    mirrored[:, 1] *= -1
    mirrored[:, 6] *= -1
    np.testing.assert_array_equal(ego_on_left(mirrored), ~ego_on_left(before))


def test_prob_zero_is_identity_and_draws_nothing():
    t = TRANSFORMS.build(dict(type='RandomHalfTurn', prob=0.0))
    np.random.seed(3)
    out = t(_sample())
    nxt = np.random.rand()
    np.random.seed(3)
    assert nxt == np.random.rand()
    assert out['pcd_half_turn'] is False
    np.testing.assert_array_equal(out['points'].tensor.numpy(),
                                  _sample()['points'].tensor.numpy())
    np.testing.assert_array_equal(out['gt_bboxes_3d'].tensor.numpy(),
                                  _sample()['gt_bboxes_3d'].tensor.numpy())


def test_half_of_the_samples_turned_without_boxes():
    t = TRANSFORMS.build(dict(type='RandomHalfTurn', prob=0.5))
    np.random.seed(0)
    turned = [t(dict(points=_sample()['points']))['pcd_half_turn'] for _ in range(400)]
    assert 0.4 < np.mean(turned) < 0.6


@pytest.mark.parametrize('prob', [-0.1, 1.5])
def test_bad_prob(prob):
    with pytest.raises(ValueError, match='prob'):
        TRANSFORMS.build(dict(type='RandomHalfTurn', prob=prob))
