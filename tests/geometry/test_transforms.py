import math

import numpy as np
import pytest
import torch

from ctrl_plugin.geometry import (
    check_pose,
    ego_to_world_boxes,
    ego_to_world_points,
    invert_pose,
    pose_yaw,
    relative_pose,
    transform_points,
    world_to_ego_boxes,
    world_to_ego_points,
    yaw_pose,
)


def test_points_round_trip_keeps_extra_columns():
    rng = np.random.default_rng(0)
    pts = np.c_[rng.normal(size=(100, 3)) * 20, rng.uniform(size=(100, 2))]
    pose = yaw_pose(100.0, -50.0, 2.0, 0.7)
    world = ego_to_world_points(pts, pose)
    np.testing.assert_allclose(world[:, 3:], pts[:, 3:])
    np.testing.assert_allclose(world_to_ego_points(world, pose), pts, atol=1e-9)
    t = torch.tensor(pts)
    assert torch.allclose(world_to_ego_points(ego_to_world_points(t, pose), pose), t, atol=1e-6)


def test_box_transform_golden_and_round_trip():
    box = np.array([[1.0, 0.0, -0.5, 4.0, 2.0, 1.0, 0.0]])
    pose = yaw_pose(10.0, 0.0, 0.0, math.pi / 2)
    world = ego_to_world_boxes(box, pose)
    np.testing.assert_allclose(world, [[10.0, 1.0, -0.5, 4.0, 2.0, 1.0, math.pi / 2]],
                               atol=1e-12)
    np.testing.assert_allclose(world_to_ego_boxes(world, pose), box, atol=1e-12)


def test_pose_helpers():
    a, b = yaw_pose(1, 2, 3, 0.3), yaw_pose(-4, 0, 1, -1.0)
    np.testing.assert_allclose(invert_pose(a) @ a, np.eye(4), atol=1e-12)
    assert pose_yaw(a) == pytest.approx(0.3)
    p = np.array([[0.5, 0.25, 0.0]])
    np.testing.assert_allclose(transform_points(p, relative_pose(a, b)),
                               world_to_ego_points(ego_to_world_points(p, a), b), atol=1e-12)


@pytest.mark.parametrize('pose,match', [
    (np.eye(3), 'shape'),
    (np.full((4, 4), np.nan), 'NaN'),
    (np.diag([1.0, 1.0, 0.0, 1.0]), 'invertible'),
    (np.diag([2.0, 1.0, 1.0, 1.0]), 'rotation'),
])
def test_bad_pose_raises(pose, match):
    with pytest.raises(ValueError, match=match):
        check_pose(pose, 'frames[3].ego2world')
