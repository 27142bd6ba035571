"""Reductions over segments of rows (pure torch, CPU and CUDA).

``x (K, C)`` rows, ``index (K,)`` int64 segment of each row in ``[0, size)``; the result has
one row per segment, zeros for empty segments.
"""
from typing import Optional

import torch


def _segment_amax(x: torch.Tensor, index: torch.Tensor, size: int) -> torch.Tensor:
    out = x.new_zeros((size, x.shape[1]))
    return out.scatter_reduce(0, index[:, None].expand_as(x), x, reduce='amax',
                              include_self=False)


class _SegmentMax(torch.autograd.Function):
    """:func:`segment_max` with the gradient of ``scatter_reduce(reduce='amax',
    include_self=False)`` — each output's gradient split evenly among the rows equal to it —
    computed by gathers and an ``index_add_`` instead of torch's scatter-based backward
    (about half the time on CPU for the SIR and VFE sizes; the same values)."""

    @staticmethod
    def forward(ctx, x: torch.Tensor, index: torch.Tensor, size: int) -> torch.Tensor:
        out = _segment_amax(x, index, size)
        ctx.save_for_backward(x, index, out)
        return out

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        x, index, out = ctx.saved_tensors
        hit = (x == out.index_select(0, index)).to(grad.dtype)
        ties = torch.zeros_like(grad).index_add_(0, index, hit).clamp_(min=1.0)
        return hit * (grad / ties).index_select(0, index), None, None


def segment_max(x: torch.Tensor, index: torch.Tensor, size: int) -> torch.Tensor:
    """``(size, C)`` element-wise maximum of the rows of each segment (differentiable in
    ``x``: a segment's gradient goes to its maximal rows, split evenly among ties)."""
    if x.requires_grad and torch.is_grad_enabled():
        return _SegmentMax.apply(x, index, size)
    return _segment_amax(x, index, size)


def segment_mean(x: torch.Tensor, index: torch.Tensor, size: int,
                 weight: Optional[torch.Tensor] = None) -> torch.Tensor:
    """``(size, C)`` mean of the rows of each segment, weighted by ``weight (K, 1)`` when
    given (segments of total weight 0 give 0)."""
    if weight is None:
        weight = x.new_ones((x.shape[0], 1))
    total = x.new_zeros((size, x.shape[1])).index_add(0, index, x * weight)
    count = x.new_zeros((size, 1)).index_add(0, index, weight)
    return total / count.clamp(min=1e-12)
