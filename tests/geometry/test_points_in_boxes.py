import math

import numpy as np
import pytest
import torch

from ctrl_plugin.geometry import count_points_in_boxes, points_in_boxes_index, points_in_boxes_mask


def brute_force(points, boxes):
    mask = np.zeros((len(points), len(boxes)), dtype=bool)
    for j, (x, y, z, length, w, h, yaw) in enumerate(boxes):
        dx, dy = points[:, 0] - x, points[:, 1] - y
        lx = dx * math.cos(yaw) + dy * math.sin(yaw)
        ly = -dx * math.sin(yaw) + dy * math.cos(yaw)
        mask[:, j] = ((np.abs(lx) < length / 2) & (np.abs(ly) < w / 2)
                      & (points[:, 2] >= z) & (points[:, 2] <= z + h))
    return mask


def test_matches_brute_force():
    rng = np.random.default_rng(0)
    boxes = np.c_[rng.uniform(-10, 10, (25, 2)), rng.uniform(-1, 0, 25),
                  rng.uniform(1, 5, 25), rng.uniform(0.5, 3, 25), rng.uniform(0.5, 2, 25),
                  rng.uniform(-math.pi, math.pi, 25)]
    points = np.c_[rng.uniform(-12, 12, (20000, 2)), rng.uniform(-1.5, 2.5, 20000),
                   rng.uniform(0, 1, 20000)].astype(np.float32)
    ref = brute_force(points.astype(np.float64), boxes)
    got = points_in_boxes_mask(points, boxes)
    # float32 kernels may disagree exactly on a boundary; allow a handful of points
    assert (got != ref).sum() <= 3
    np.testing.assert_allclose(count_points_in_boxes(points, boxes), ref.sum(0), atol=3)
    idx = points_in_boxes_index(points, boxes)
    inside = ref.any(1)
    assert np.mean((idx >= 0) == inside) > 0.9995
    sel = idx >= 0
    assert ref[np.flatnonzero(sel), idx[sel]].mean() > 0.9995


def test_matches_mmcv_kernel():
    from mmcv.ops import points_in_boxes_cpu
    rng = np.random.default_rng(5)
    boxes = np.c_[rng.uniform(-20, 20, (60, 2)), rng.uniform(-1, 0, 60),
                  rng.uniform(1, 6, 60), rng.uniform(0.5, 3, 60), rng.uniform(0.5, 2, 60),
                  rng.uniform(-math.pi, math.pi, 60)]
    points = np.c_[rng.uniform(-25, 25, (50000, 2)), rng.uniform(-1.5, 2.5, 50000)]
    points = points.astype(np.float32)
    ref = points_in_boxes_cpu(torch.tensor(points)[None],
                              torch.tensor(boxes, dtype=torch.float32)[None])[0].bool().numpy()
    got = points_in_boxes_mask(points, boxes)
    assert (got != ref).sum() <= 3
    assert got.sum() > 1000


def test_golden_single_box_and_empty_inputs():
    box = np.array([[0.0, 0.0, 0.0, 4.0, 2.0, 1.0, math.pi / 2]])  # length along y
    pts = np.array([[0.0, 1.9, 0.5], [1.9, 0.0, 0.5], [0.0, 0.0, 1.5]], dtype=np.float32)
    np.testing.assert_array_equal(points_in_boxes_mask(pts, box)[:, 0], [True, False, False])
    assert count_points_in_boxes(pts, np.zeros((0, 7))).shape == (0,)
    np.testing.assert_array_equal(points_in_boxes_index(pts, np.zeros((0, 7))), [-1, -1, -1])
    assert points_in_boxes_mask(np.zeros((0, 3)), box).shape == (0, 1)
    t = points_in_boxes_index(torch.tensor(pts), torch.tensor(box))
    assert isinstance(t, torch.Tensor) and t.tolist() == [0, -1, -1]


def test_bad_points_shape():
    with pytest.raises(ValueError, match='points'):
        points_in_boxes_mask(np.zeros((5, 2)), np.zeros((1, 7)))


@pytest.mark.skipif(not torch.cuda.is_available(), reason='needs a CUDA device')
def test_cuda_matches_cpu():
    rng = np.random.default_rng(1)
    boxes = np.c_[rng.uniform(-5, 5, (8, 2)), np.zeros(8), np.full((8, 3), 2.0),
                  rng.uniform(-3, 3, 8)]
    pts = rng.uniform(-6, 6, (5000, 3)).astype(np.float32)
    gpu = points_in_boxes_mask(torch.tensor(pts).cuda(), torch.tensor(boxes).cuda())
    assert gpu.is_cuda
    assert (gpu.cpu().numpy() != points_in_boxes_mask(pts, boxes)).sum() <= 2
    from mmcv.ops import points_in_boxes_all
    ref = points_in_boxes_all(torch.tensor(pts).cuda()[None],
                              torch.tensor(boxes, dtype=torch.float32).cuda()[None])[0]
    assert (gpu != ref.bool()).sum() <= 2
