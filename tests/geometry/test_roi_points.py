"""RoI point gathering (FSD's second stage): against a per-pair loop for several yaws,
batch-correct, deterministic caps, the 13 geometry columns."""
import math

import numpy as np
import pytest
import torch

from ctrl_plugin.geometry.roi_points import gather_roi_points


def brute_force(xyz, pb, rois, rb, extra):
    pairs = []
    for k, r in enumerate(rois):
        for i, p in enumerate(xyz):
            if pb[i] != rb[k]:
                continue
            d = p - np.array([r[0], r[1], r[2] + r[5] / 2])
            c, s = math.cos(r[6]), math.sin(r[6])
            loc = np.array([d[0] * c + d[1] * s, -d[0] * s + d[1] * c, d[2]])
            if np.all(np.abs(loc) < (r[3:6] + extra) / 2):
                margin = not np.all(np.abs(loc) < r[3:6] / 2)
                pairs.append((k, i, np.r_[p, loc, loc + r[3:6] / 2, r[3:6] / 2 - loc, margin]))
    return pairs


@pytest.mark.parametrize('yaw', [0.0, 0.5, math.pi / 2, -2.5, math.pi])
def test_matches_a_loop_for_several_yaws(yaw):
    rng = np.random.default_rng(7)
    xyz = rng.uniform([-6, -6, -1], [6, 6, 3], (600, 3))
    pb = rng.integers(0, 2, 600)
    rois = np.array([[0, 0, 0, 4.5, 1.9, 1.6, yaw], [2, 1, -0.5, 1.0, 0.8, 1.8, yaw + 0.3],
                     [0, 0, 0, 4.5, 1.9, 1.6, -yaw]])
    rb = np.array([0, 0, 1])
    res = gather_roi_points(torch.as_tensor(xyz), torch.as_tensor(pb), torch.as_tensor(rois),
                            torch.as_tensor(rb))
    ref = brute_force(xyz, pb, rois, rb, np.array([0.5, 0.5, 0.5]))
    assert list(zip(res.roi_idx.tolist(), res.point_idx.tolist())) == [(k, i) for k, i, _ in ref]
    np.testing.assert_allclose(res.geometry.numpy(), np.array([g for _, _, g in ref]),
                               atol=1e-9)
    assert set(pb[res.point_idx.numpy()][res.roi_idx.numpy() == 2]) <= {1}


def test_caps_keep_the_lowest_point_indices():
    xyz = torch.zeros((10, 3)) + torch.tensor([0.0, 0.0, 0.5])
    rois = torch.tensor([[0, 0, 0, 2, 2, 2, 0.0], [0, 0, 0, 2, 2, 2, 1.0]])
    res = gather_roi_points(xyz, torch.zeros(10, dtype=torch.int64), rois,
                            torch.zeros(2, dtype=torch.int64), max_per_roi=3)
    assert res.roi_idx.tolist() == [0, 0, 0, 1, 1, 1]
    assert res.point_idx.tolist() == [0, 1, 2, 0, 1, 2]
    res = gather_roi_points(xyz, torch.zeros(10, dtype=torch.int64), rois,
                            torch.zeros(2, dtype=torch.int64), max_per_roi=3, max_pairs=4)
    assert res.roi_idx.tolist() == [0, 0, 0, 1]  # per-sample cap, in RoI order
    assert res.geometry[:, 12].tolist() == [0.0] * 4  # inside the box: no margin flag


def test_no_rois_or_no_points():
    res = gather_roi_points(torch.zeros((0, 3)), torch.zeros(0, dtype=torch.int64),
                            torch.zeros((1, 7)) + 1, torch.zeros(1, dtype=torch.int64))
    assert res.point_idx.numel() == 0 and res.geometry.shape == (0, 13)


@pytest.mark.skipif(not torch.cuda.is_available(), reason='needs a CUDA device')
def test_cuda_matches_cpu():
    rng = np.random.default_rng(3)
    xyz = torch.as_tensor(rng.uniform(-6, 6, (2000, 3)), dtype=torch.float32)
    pb = torch.as_tensor(rng.integers(0, 2, 2000))
    rois = torch.tensor([[0, 0, 0, 4.5, 1.9, 1.6, 0.4], [1, 2, 0, 4.0, 2.0, 1.5, -1.2]])
    rb = torch.tensor([0, 1])
    cpu = gather_roi_points(xyz, pb, rois, rb)
    gpu = gather_roi_points(xyz.cuda(), pb.cuda(), rois.cuda(), rb.cuda())
    assert torch.equal(gpu.point_idx.cpu(), cpu.point_idx)
    torch.testing.assert_close(gpu.geometry.cpu(), cpu.geometry)
