"""BEV connected components (FSD's instance grouping): against a dense brute force, both back
ends equal, batch-correct, strict radius, empty input."""
import numpy as np
import pytest
import torch
from scipy.sparse.csgraph import connected_components

from ctrl_plugin.geometry.clustering import connected_components_bev, radius_pairs_bev


def dense_reference(xy, batch, radius):
    d = np.linalg.norm(xy[:, None] - xy[None], axis=-1)
    adj = (d < radius) & (batch[:, None] == batch[None])
    return connected_components(adj, directed=False)[1]


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_matches_dense_reference_and_both_back_ends_agree(seed):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-5, 5, (400, 2))
    batch = rng.integers(0, 3, 400)
    ref = dense_reference(xy, batch, 0.6)
    for method in ('scipy', 'propagate'):
        res = connected_components_bev(torch.as_tensor(xy), torch.as_tensor(batch), 0.6,
                                       method)
        assert res.num == ref.max() + 1
        assert np.array_equal(res.labels.numpy(), ref)  # same partition, same ids


def test_batches_are_never_joined_and_the_radius_is_strict():
    xy = torch.tensor([[0.0, 0.0], [0.0, 0.0], [0.5, 0.0], [0.9, 0.0]])
    batch = torch.tensor([0, 1, 0, 0])
    res = connected_components_bev(xy, batch, 0.5)
    assert res.labels.tolist() == [0, 1, 2, 2] and res.num == 3  # 0-2 at exactly 0.5 m
    i, j = radius_pairs_bev(xy, batch, 0.51)
    assert sorted(zip(i.tolist(), j.tolist())) == [(0, 2), (2, 3)]


def test_empty_single_and_bad_input():
    res = connected_components_bev(torch.zeros((0, 2)), torch.zeros(0, dtype=torch.int64), 1.0)
    assert res.num == 0 and res.labels.numel() == 0
    one = connected_components_bev(torch.zeros((1, 2)), torch.zeros(1, dtype=torch.int64), 1.0)
    assert one.labels.tolist() == [0] and one.num == 1
    with pytest.raises(ValueError, match='radius'):
        radius_pairs_bev(torch.zeros((3, 2)), torch.zeros(3, dtype=torch.int64), 0.0)
    with pytest.raises(ValueError, match='xy must be'):
        connected_components_bev(torch.zeros((3, 3)), torch.zeros(3, dtype=torch.int64), 1.0)


@pytest.mark.skipif(not torch.cuda.is_available(), reason='needs a CUDA device')
def test_cuda_matches_cpu():
    rng = np.random.default_rng(5)
    xy = torch.as_tensor(rng.uniform(-5, 5, (500, 2)))
    batch = torch.as_tensor(rng.integers(0, 2, 500))
    cpu = connected_components_bev(xy, batch, 0.4)
    gpu = connected_components_bev(xy.cuda(), batch.cuda(), 0.4)
    assert gpu.labels.device.type == 'cuda'
    assert torch.equal(gpu.labels.cpu(), cpu.labels) and gpu.num == cpu.num
