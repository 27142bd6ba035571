"""Reductions over segments of rows (pure torch, CPU and CUDA).

``x (K, C)`` rows, ``index (K,)`` int64 segment of each row in ``[0, size)``; the result has
one row per segment, zeros for empty segments.
"""
from typing import Optional

import torch


def segment_max(x: torch.Tensor, index: torch.Tensor, size: int) -> torch.Tensor:
    """``(size, C)`` element-wise maximum of the rows of each segment."""
    out = x.new_zeros((size, x.shape[1]))
    return out.scatter_reduce(0, index[:, None].expand_as(x), x, reduce='amax',
                              include_self=False)


def segment_mean(x: torch.Tensor, index: torch.Tensor, size: int,
                 weight: Optional[torch.Tensor] = None) -> torch.Tensor:
    """``(size, C)`` mean of the rows of each segment, weighted by ``weight (K, 1)`` when
    given (segments of total weight 0 give 0)."""
    if weight is None:
        weight = x.new_ones((x.shape[0], 1))
    total = x.new_zeros((size, x.shape[1])).index_add(0, index, x * weight)
    count = x.new_zeros((size, 1)).index_add(0, index, weight)
    return total / count.clamp(min=1e-12)
