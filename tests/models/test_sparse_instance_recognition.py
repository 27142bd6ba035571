"""SIR (FSD's per-cluster encoder) through the registry: FSD's parameter count, per-cluster
pooling against a loop, clusters independent of each other, gradients."""
import pytest
import torch
from mmdet3d.registry import MODELS


def sir():
    return MODELS.build(dict(type='SparseInstanceRecognition', in_channels=(84, 133, 133)))


def test_parameter_count_of_fsd():
    assert sum(p.numel() for p in sir().parameters()) == 158508  # the released FSD: 158,508


def inputs(n=40, k=5, seed=0):
    g = torch.Generator().manual_seed(seed)
    return (torch.randn(n, 5, generator=g) * 5, torch.randn(n, 79, generator=g),
            torch.randn(n, 3, generator=g), torch.randint(0, k, (n,), generator=g), k)


def test_pooling_matches_a_loop_and_clusters_are_independent():
    torch.manual_seed(0)
    model = sir().eval()
    pts, feats, fc, cl, k = inputs()
    out = model(pts, feats, fc, cl, k)
    assert out.cluster_feats.shape == (k, 768) and out.point_feats.shape == (40, 128)
    # the last block's second pooled half is the per-cluster max of the point features
    for c in range(k):
        torch.testing.assert_close(out.cluster_feats[c, -128:],
                                   out.point_feats[cl == c].max(0).values)
    # changing the points of cluster 0 leaves the other clusters unchanged
    pts2 = pts.clone()
    pts2[cl == 0] += 3.0
    out2 = model(pts2, feats, fc, cl, k)
    torch.testing.assert_close(out2.cluster_feats[1:], out.cluster_feats[1:])
    assert not torch.allclose(out2.cluster_feats[0], out.cluster_feats[0])


def test_gradients_reach_every_input():
    model = sir().train()
    pts, feats, fc, cl, k = inputs()
    for t in (pts, feats, fc):
        t.requires_grad_(True)
    out = model(pts, feats, fc, cl, k)
    (out.cluster_feats.sum() + out.point_feats.sum()).backward()
    assert all(t.grad is not None and t.grad.abs().sum() > 0 for t in (pts, feats, fc))


def test_inconsistent_widths_are_named():
    with pytest.raises(ValueError, match='in_channels\\[1\\]'):
        MODELS.build(dict(type='SparseInstanceRecognition', in_channels=(84, 120, 133)))
