"""DynamicScatterVFE (FSD's voxel feature encoder) built through the registry: the parameter
count of FSD's Waymo setting, grouped mean/max against a per-voxel loop (values and
gradients), batch > 1, points outside the range."""
import numpy as np
import pytest
import torch
from mmdet3d.registry import MODELS

CFG = dict(type='DynamicScatterVFE', in_channels=5, feat_channels=(64, 64),
           voxel_size=(0.5, 0.5, 0.5), point_cloud_range=(-4, -4, -2, 4, 4, 2))


def reference(vfe, points, batch):
    """The encoder with Python loops over voxels (float64)."""
    vs = np.array(vfe.voxel_size)
    lo = np.array(vfe.point_cloud_range[:3])
    hi = np.array(vfe.point_cloud_range[3:])
    xyz = points[:, :3].detach().numpy()
    grid = np.floor((xyz - lo) / vs).astype(int)
    inside = np.all((grid >= 0) & (grid < np.round((hi - lo) / vs)), axis=1)
    keys = sorted({(int(b), *map(int, g[::-1])) for b, g, k in zip(batch, grid, inside) if k})
    index = {k: n for n, k in enumerate(keys)}
    pv = [index[(int(b), *map(int, g[::-1]))] for b, g, k in zip(batch, grid, inside) if k]
    pts = points[torch.as_tensor(inside)]
    groups = [[i for i, v in enumerate(pv) if v == n] for n in range(len(keys))]
    mean = torch.stack([pts[g, :3].mean(0) for g in groups])
    centre = torch.tensor([[(k[3] + 0.5) * vs[0] + lo[0], (k[2] + 0.5) * vs[1] + lo[1],
                            (k[1] + 0.5) * vs[2] + lo[2]] for k in keys], dtype=points.dtype)
    pv_t = torch.as_tensor(pv)
    x = torch.cat([pts, pts[:, :3] - mean[pv_t], pts[:, :3] - centre[pv_t]], 1)
    for k, layer in enumerate(vfe.layers):
        x = layer(x)
        pooled = torch.stack([x[g].max(0).values for g in groups])
        if k < len(vfe.layers) - 1:
            x = torch.cat([x, pooled[pv_t]], 1)
    return pooled, keys


def test_parameter_count_of_fsd_waymo_setting():
    vfe = MODELS.build(dict(type='DynamicScatterVFE', in_channels=5, feat_channels=(64, 64)))
    assert sum(p.numel() for p in vfe.parameters()) == 9152  # the released FSD: VFE 9,152


@pytest.mark.parametrize('train', [False, True])
def test_matches_a_per_voxel_loop_with_gradients(train):
    torch.manual_seed(0)
    vfe = MODELS.build(CFG).double().train(train)
    rng = np.random.default_rng(0)
    pts = torch.as_tensor(np.c_[rng.uniform(-4.5, 4.5, (300, 3)) * [1, 1, 0.45],
                                rng.uniform(0, 1, (300, 2))], dtype=torch.float64)
    batch = torch.as_tensor(rng.integers(0, 2, 300))
    a = pts.clone().requires_grad_(True)
    out = vfe(a, batch)
    b = pts.clone().requires_grad_(True)
    ref, keys = reference(vfe, b, batch.numpy())
    assert out.coords.tolist() == [list(k) for k in keys]  # sorted (batch, z, y, x)
    torch.testing.assert_close(out.features, ref)
    w = torch.randn_like(ref)
    (out.features * w).sum().backward()
    (ref * w).sum().backward()
    torch.testing.assert_close(a.grad, b.grad)


def test_batches_stay_apart_and_outside_points_are_dropped():
    vfe = MODELS.build(CFG).eval()
    pts = torch.tensor([[0.1, 0.1, 0.1, 1, 0], [0.1, 0.1, 0.1, 1, 0], [9.0, 0, 0, 1, 0]])
    out = vfe(pts, torch.tensor([0, 1, 0]))
    assert out.coords[:, 0].tolist() == [0, 1] and out.features.shape == (2, 64)
    assert out.point_voxel.tolist() == [0, 1, -1]
    torch.testing.assert_close(out.features[0], out.features[1])


@pytest.mark.skipif(not torch.cuda.is_available(), reason='needs a CUDA device')
def test_cuda_matches_cpu():
    vfe = MODELS.build(CFG).eval()
    rng = np.random.default_rng(1)
    pts = torch.as_tensor(np.c_[rng.uniform(-4, 4, (500, 3)) * [1, 1, 0.45],
                                rng.uniform(0, 1, (500, 2))], dtype=torch.float32)
    batch = torch.as_tensor(rng.integers(0, 2, 500))
    cpu = vfe(pts, batch)
    gpu = vfe.cuda()(pts.cuda(), batch.cuda())
    torch.testing.assert_close(gpu.features.cpu(), cpu.features, rtol=1e-4, atol=1e-5)
