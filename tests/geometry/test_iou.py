import math

import numpy as np
import pytest
import torch

from ctrl_plugin.geometry import bev_iou, iou_3d, transform_boxes, yaw_pose


def random_boxes(rng, n, spread=3.0):
    return np.c_[rng.uniform(-spread, spread, (n, 2)), rng.uniform(-0.5, 0.5, n),
                 rng.uniform(1.0, 5.0, n), rng.uniform(0.5, 2.5, n), rng.uniform(0.5, 2.0, n),
                 rng.uniform(-math.pi, math.pi, n)]


def test_axis_aligned_closed_form():
    a = np.array([[0.0, 0.0, 0.0, 4.0, 2.0, 2.0, 0.0]])
    # shifted 1 m in x and 0.5 m in z: BEV overlap 3 × 2 = 6; height overlap 1.5
    b = np.array([[1.0, 0.0, 0.5, 4.0, 2.0, 2.0, 0.0]])
    assert bev_iou(a, b)[0, 0] == pytest.approx(6.0 / (8 + 8 - 6), abs=1e-5)
    inter = 6.0 * 1.5
    assert iou_3d(a, b)[0, 0] == pytest.approx(inter / (16 + 16 - inter), abs=1e-5)


def test_rotated_square_closed_form():
    # unit square vs the same square rotated 45°: intersection is a regular octagon
    a = np.array([[0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0]])
    b = np.array([[0.0, 0.0, 0.0, 1.0, 1.0, 1.0, math.pi / 4]])
    octagon = 2 * (math.sqrt(2) - 1)  # area of the octagon inscribed in both squares
    assert bev_iou(a, b)[0, 0] == pytest.approx(octagon / (2 - octagon), abs=1e-4)


def test_identical_disjoint_symmetric_aligned():
    rng = np.random.default_rng(0)
    a, b = random_boxes(rng, 20), random_boxes(rng, 15)
    np.testing.assert_allclose(np.diag(iou_3d(a, a)), 1.0, atol=1e-4)
    np.testing.assert_allclose(np.diag(bev_iou(a, a)), 1.0, atol=1e-4)
    np.testing.assert_allclose(iou_3d(a, b), iou_3d(b, a).T, atol=1e-5)
    far = a.copy()
    far[:, 0] += 100.0
    assert np.all(iou_3d(a, far) == 0)
    above = a.copy()
    above[:, 2] += 10.0
    assert np.all(np.diag(iou_3d(a, above)) == 0) and np.all(np.diag(bev_iou(a, above)) > 0.99)
    np.testing.assert_allclose(iou_3d(a, b[:1].repeat(20, 0), aligned=True),
                               iou_3d(a, b[:1])[:, 0], atol=1e-6)


def test_invariant_under_shared_rigid_motion():
    rng = np.random.default_rng(1)
    a, b = random_boxes(rng, 12), random_boxes(rng, 12)
    pose = yaw_pose(30.0, -12.0, 1.0, 1.234)
    np.testing.assert_allclose(iou_3d(transform_boxes(a, pose), transform_boxes(b, pose)),
                               iou_3d(a, b), atol=2e-4)
    np.testing.assert_allclose(bev_iou(transform_boxes(a, pose), transform_boxes(b, pose)),
                               bev_iou(a, b), atol=2e-4)


def test_torch_in_torch_out_and_empty():
    rng = np.random.default_rng(2)
    a = torch.tensor(random_boxes(rng, 4))
    out = iou_3d(a, a)
    assert isinstance(out, torch.Tensor) and out.shape == (4, 4)
    assert iou_3d(np.zeros((0, 7)), random_boxes(rng, 3)).shape == (0, 3)
    assert bev_iou(np.zeros((0, 7)), np.zeros((0, 7)), aligned=True).shape == (0,)


@pytest.mark.skipif(not torch.cuda.is_available(), reason='needs a CUDA device')
def test_cuda_matches_cpu():
    rng = np.random.default_rng(3)
    a, b = random_boxes(rng, 30), random_boxes(rng, 20)
    gpu = iou_3d(torch.tensor(a).cuda(), torch.tensor(b).cuda())
    assert gpu.is_cuda
    np.testing.assert_allclose(gpu.cpu().numpy(), iou_3d(a, b), atol=1e-4)


def test_half_turn_and_far_from_origin_are_robust():
    # mmcv's kernel alone returns 0 for ~8 % of identical boxes whose yaw differs by π
    rng = np.random.default_rng(4)
    b = random_boxes(rng, 2000, spread=40.0)
    flipped = b.copy()
    flipped[:, 6] += math.pi
    assert iou_3d(b, flipped, aligned=True).min() > 0.999
    assert np.diag(bev_iou(b[:300], flipped[:300])).min() > 0.999
    far = b.copy()
    far[:, :2] += 5000.0  # world coordinates of a long log
    shifted = far.copy()
    shifted[:, 0] += 0.5
    np.testing.assert_allclose(iou_3d(far, shifted, aligned=True),
                               iou_3d(b, b + [0.5, 0, 0, 0, 0, 0, 0], aligned=True), atol=1e-4)
