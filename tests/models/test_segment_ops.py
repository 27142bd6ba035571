"""Segment reductions: values and gradients against torch's ``scatter_reduce`` (the reference
the custom backward of ``segment_max`` must reproduce), ties, empty segments."""
import pytest
import torch

from ctrl_plugin.models.segment_ops import segment_max, segment_mean


def _reference_max(x, index, size):
    out = x.new_zeros((size, x.shape[1]))
    return out.scatter_reduce(0, index[:, None].expand_as(x), x, reduce='amax',
                              include_self=False)


@pytest.mark.parametrize('dtype', [torch.float32, torch.float64])
def test_segment_max_matches_scatter_reduce_values_and_gradients(dtype):
    g = torch.Generator().manual_seed(0)
    x = torch.randn(500, 7, generator=g, dtype=dtype)
    x[5] = 10.0                          # above every random row
    x[10:20] = x[5]                      # exact ties: 11 equal rows
    index = torch.randint(0, 40, (500,), generator=g)
    index[5:20] = 3                      # ... all in segment 3
    index[index == 39] = 0               # segment 39 empty
    up = torch.randn(40, 7, generator=g, dtype=dtype)
    a, b = x.clone().requires_grad_(), x.clone().requires_grad_()
    out, ref = segment_max(a, index, 40), _reference_max(b, index, 40)
    assert torch.equal(out, ref)
    assert torch.equal(out[39], torch.zeros(7, dtype=dtype))
    (out * up).sum().backward()
    (ref * up).sum().backward()
    torch.testing.assert_close(a.grad, b.grad, rtol=0, atol=1e-12)
    # the 11 tied rows share segment 3's gradient evenly; its other rows get none
    tied = torch.tensor([5, *range(10, 20)])
    torch.testing.assert_close(a.grad[tied], (up[3] / 11).expand(11, 7))
    assert torch.equal(a.grad[6:10], torch.zeros(4, 7, dtype=dtype))


def test_segment_max_gradcheck_and_no_grad_path():
    x = torch.tensor([[1.0, -2.0], [3.0, -1.0], [0.5, 4.0]], dtype=torch.float64,
                     requires_grad=True)
    index = torch.tensor([0, 0, 1])
    torch.autograd.gradcheck(lambda t: segment_max(t, index, 3), (x,))
    with torch.no_grad():
        out = segment_max(x, index, 3)
    assert not out.requires_grad
    assert torch.equal(out, torch.tensor([[3.0, -1.0], [0.5, 4.0], [0.0, 0.0]],
                                         dtype=torch.float64))


def test_segment_mean_weighted_and_empty():
    x = torch.tensor([[2.0], [4.0], [9.0]])
    index = torch.tensor([0, 0, 2])
    w = torch.tensor([[1.0], [3.0], [0.0]])
    torch.testing.assert_close(segment_mean(x, index, 3), torch.tensor([[3.0], [0.0], [9.0]]))
    torch.testing.assert_close(segment_mean(x, index, 3, w),
                               torch.tensor([[3.5], [0.0], [0.0]]))
