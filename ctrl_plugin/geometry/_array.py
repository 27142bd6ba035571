"""Helpers that let one geometry function accept numpy arrays or torch tensors.

The public geometry functions take ``np.ndarray`` or ``torch.Tensor`` and return the same kind
(numpy in → numpy out, torch in → torch out on the same device). Kernels that only exist in torch
(mmcv ops) convert numpy input to a CPU tensor and back.
"""
from typing import Union

import numpy as np
import torch

Array = Union[np.ndarray, torch.Tensor]


def is_torch(x: Array) -> bool:
    """Return True when ``x`` is a ``torch.Tensor``."""
    return isinstance(x, torch.Tensor)


def to_tensor(x: Array, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """Return ``x`` as a tensor of ``dtype`` (numpy → CPU tensor, tensor → same device)."""
    if is_torch(x):
        return x.to(dtype)
    return torch.from_numpy(np.ascontiguousarray(x)).to(dtype)


def like(result: torch.Tensor, reference: Array) -> Array:
    """Return ``result`` as the same array kind as ``reference`` (numpy or tensor)."""
    if is_torch(reference):
        return result
    return result.detach().cpu().numpy()


def copy(x: Array) -> Array:
    """Return an independent copy of ``x`` (``clone`` for tensors, ``copy`` for numpy)."""
    return x.clone() if is_torch(x) else np.array(x, copy=True)


def stack(items, reference: Array, axis: int = -1) -> Array:
    """Stack ``items`` along ``axis`` with numpy or torch, as ``reference`` is."""
    return torch.stack(items, dim=axis) if is_torch(reference) else np.stack(items, axis=axis)


def check_boxes(boxes: Array, name: str = 'boxes') -> None:
    """Raise ``ValueError`` unless ``boxes`` has shape ``(..., 7)`` (or more columns)."""
    if boxes.ndim < 1 or boxes.shape[-1] < 7:
        raise ValueError(f'{name}: expected shape (..., 7) (x, y, z, l, w, h, yaw), '
                         f'got {tuple(boxes.shape)}')
