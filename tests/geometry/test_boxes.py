import math

import numpy as np
import pytest
import torch

from ctrl_plugin.geometry import (
    bev_corners,
    bottom_to_center,
    center_to_bottom,
    expand_boxes,
    lidar_to_pandaset,
    lidar_to_waymo,
    pandaset_to_lidar,
    waymo_to_lidar,
    wrap_yaw,
)


def test_wrap_yaw_range_and_values():
    yaw = np.array([0.0, math.pi, -math.pi, 3 * math.pi / 2, 7.0, -7.0])
    out = wrap_yaw(yaw)
    assert np.all(out >= -math.pi) and np.all(out < math.pi)
    np.testing.assert_allclose(np.cos(out), np.cos(yaw), atol=1e-12)
    np.testing.assert_allclose(out[3], -math.pi / 2)
    np.testing.assert_allclose(wrap_yaw(np.array([0.75 * math.pi]), math.pi), [-0.25 * math.pi])


def test_bottom_center_round_trip_numpy_and_torch():
    boxes = np.array([[1.0, 2.0, -1.0, 4.0, 2.0, 1.5, 0.3]])
    centre = bottom_to_center(boxes)
    assert centre[0, 2] == pytest.approx(-0.25)
    np.testing.assert_allclose(center_to_bottom(centre), boxes)
    assert boxes[0, 2] == -1.0  # input untouched
    t = torch.tensor(boxes)
    assert torch.allclose(waymo_to_lidar(lidar_to_waymo(t)), t)


def test_pandaset_conversion_golden_and_round_trip():
    # PandaSet: dims.x = width 2, dims.y = length 4, dims.z = height 1.5, yaw 0 → heading π/2
    lidar = pandaset_to_lidar([[10.0, 5.0, 1.0]], [[2.0, 4.0, 1.5]], [0.0])
    np.testing.assert_allclose(lidar, [[10.0, 5.0, 0.25, 4.0, 2.0, 1.5, math.pi / 2]])
    back = lidar_to_pandaset(lidar)
    np.testing.assert_allclose(back, [[10.0, 5.0, 1.0, 2.0, 4.0, 1.5, 0.0]], atol=1e-12)


def test_expand_boxes_keeps_centre():
    boxes = np.array([[0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.2]])
    out = expand_boxes(boxes, 2.0)
    np.testing.assert_allclose(out[0, 3:6], [6.0, 4.0, 3.5])
    np.testing.assert_allclose(bottom_to_center(out)[0, 2], bottom_to_center(boxes)[0, 2])
    out2 = expand_boxes(boxes, (1.0, 0.0, 0.0))
    np.testing.assert_allclose(out2[0, 3:6], [5.0, 2.0, 1.5])


def test_bev_corners_axis_aligned_and_rotated():
    boxes = np.array([[1.0, 2.0, 0.0, 4.0, 2.0, 1.0, 0.0], [0.0, 0.0, 0.0, 4.0, 2.0, 1.0,
                                                             math.pi / 2]])
    c = bev_corners(boxes)
    assert c.shape == (2, 4, 2)
    np.testing.assert_allclose(c[0], [[3, 3], [-1, 3], [-1, 1], [3, 1]])
    # rotated by 90°: front-left corner (2, 1) → (-1, 2)
    np.testing.assert_allclose(c[1, 0], [-1.0, 2.0], atol=1e-12)


def test_bad_shape_raises():
    with pytest.raises(ValueError, match='boxes'):
        bottom_to_center(np.zeros((3, 5)))
